//! trace.parquet through the binary: the same run gives the same bytes, it holds every row and
//! value of trace.csv (read with the parquet crate's own Arrow reader), the program reads it back
//! (`envelope record`, `compare`), `compare --trace-every` reaches each law's run, and pandas and
//! polars read it with no code of ours.

use crate::common;

use std::path::{Path, PathBuf};

use arrow_array::{Array, BooleanArray, Float64Array, StringArray, UInt32Array, UInt64Array};
use sha2::{Digest, Sha256};

use common::{edited_copy, parquet_batches, platoon, scenario, show, summary, venv_python};

/// Scenario `rel` (the paper's 15 s, 8 followers) cut to 2 s, 2001 steps of 9 vehicles, with
/// objectives it holds, in `dir`.
fn short(rel: &str, dir: &Path) -> PathBuf {
    edited_copy(
        &scenario(rel),
        dir,
        "short",
        &[
            ("duration_s = 15.0", "duration_s = 2.0"),
            ("eps_m = 0.1", "eps_m = 2.0"),
            (
                "settle_window_s = [12.0, 15.0]",
                "settle_window_s = [1.0, 2.0]",
            ),
            (
                "windows_s = [[0.0, 15.0], [4.0, 6.0], [6.0, 12.0], [12.0, 15.0]]",
                "windows_s = [[0.0, 2.0]]",
            ),
        ],
    )
}

fn short_paper(dir: &Path) -> PathBuf {
    short("paper_straight/eps_0_1.toml", dir)
}

/// `platoon sim <scenario> --out <out> --no-plots --quiet` plus `extra`; asserts exit 0.
fn sim(scenario: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "sim",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = platoon(&args);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
}

fn sha256(path: &Path) -> String {
    hex::encode(Sha256::digest(std::fs::read(path).unwrap()))
}

/// One cell of column `c` at row `i` as trace.csv writes it (empty for null).
fn cell(c: &dyn Array, i: usize) -> String {
    if c.is_null(i) {
        return String::new();
    }
    let any = c.as_any();
    if let Some(a) = any.downcast_ref::<Float64Array>() {
        // The shortest round trip, as trace.csv prints it.
        return ryu::Buffer::new().format(a.value(i)).to_string();
    }
    if let Some(a) = any.downcast_ref::<UInt64Array>() {
        return a.value(i).to_string();
    }
    if let Some(a) = any.downcast_ref::<UInt32Array>() {
        return a.value(i).to_string();
    }
    if let Some(a) = any.downcast_ref::<BooleanArray>() {
        return a.value(i).to_string();
    }
    let a = any.downcast_ref::<StringArray>().expect("a string column");
    a.value(i).to_string()
}

/// trace.parquet as trace.csv's text: its header and its rows, cells as trace.csv writes them.
fn parquet_as_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let batches = parquet_batches(path);
    let schema = batches[0].schema();
    let header = schema.fields().iter().map(|f| f.name().clone()).collect();
    let mut rows = Vec::new();
    for b in &batches {
        for i in 0..b.num_rows() {
            rows.push(b.columns().iter().map(|c| cell(c.as_ref(), i)).collect());
        }
    }
    (header, rows)
}

/// trace.csv's header and rows, cells as text.
fn csv_cells(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| rec.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

/// The names of the trace files (and any temporary ones) in `dir`, sorted.
fn traces_in(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("trace"))
        .collect();
    n.sort();
    n
}

#[test]
fn the_same_run_gives_the_same_parquet_bytes_holding_every_row_and_value_of_trace_csv() {
    let dir = tempfile::tempdir().unwrap();
    let sc = short_paper(dir.path());
    let (both, only) = (dir.path().join("both"), dir.path().join("only"));
    sim(&sc, &both, &["--trace-format", "both"]);
    sim(&sc, &only, &["--trace-format", "parquet"]);
    assert_eq!(traces_in(&both), ["trace.csv", "trace.parquet"]);
    assert_eq!(traces_in(&only), ["trace.parquet"]);
    let (a, b) = (both.join("trace.parquet"), only.join("trace.parquet"));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // Its digest in the summary; trace.csv's only where it was written.
    let (sa, sb) = (summary(&both), summary(&only));
    assert_eq!(sa.trace_parquet_sha256, Some(sha256(&a)));
    assert_eq!(sa.trace_sha256, Some(sha256(&both.join("trace.csv"))));
    assert_eq!(
        (sb.trace_sha256, sb.trace_parquet_sha256),
        (None, Some(sha256(&b)))
    );
    // Every row of every vehicle, every value as trace.csv has it.
    let (csv_header, csv_rows) = csv_cells(&both.join("trace.csv"));
    let (header, rows) = parquet_as_csv(&a);
    assert_eq!(header, csv_header);
    assert_eq!(rows.len(), 2001 * 9);
    assert_eq!(rows.len(), csv_rows.len());
    for (k, (p, c)) in rows.iter().zip(&csv_rows).enumerate() {
        assert_eq!(p, c, "row {}", k + 1);
    }
    // Compressed: under half the CSV's size (the floats are full precision, the rest compresses).
    let size = |p: &Path| std::fs::metadata(p).unwrap().len();
    assert!(
        size(&a) * 2 < size(&both.join("trace.csv")),
        "{} vs {} bytes",
        size(&a),
        size(&both.join("trace.csv"))
    );
}

#[test]
fn a_run_with_only_trace_parquet_is_read_back_as_its_trace_csv_twin_is() {
    let dir = tempfile::tempdir().unwrap();
    let sc = short_paper(dir.path());
    let (csv, parquet) = (dir.path().join("csv"), dir.path().join("parquet"));
    sim(&sc, &csv, &[]);
    sim(&sc, &parquet, &["--trace-format", "parquet"]);
    let record = |run: &Path| {
        let o = platoon(&["envelope", "record", run.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}", show(&o));
        // The rules, without the comments that name the run and the date.
        let text = String::from_utf8(o.stdout).unwrap();
        let rules: Vec<String> = text
            .lines()
            .filter(|l| !l.starts_with('#'))
            .map(String::from)
            .collect();
        rules.join("\n")
    };
    let (from_csv, from_parquet) = (record(&csv), record(&parquet));
    assert!(from_csv.contains("[[spacing_error]]"), "{from_csv}");
    assert_eq!(from_parquet, from_csv);
    // Another seed's trace.parquet, of the same shape, is refused: it is not the summary's.
    let reseeded = edited_copy(&sc, dir.path(), "reseeded", &[("seed = 2024", "seed = 7")]);
    let other = dir.path().join("other");
    sim(&reseeded, &other, &["--trace-format", "parquet"]);
    std::fs::copy(other.join("trace.parquet"), parquet.join("trace.parquet")).unwrap();
    let o = platoon(&["envelope", "record", parquet.to_str().unwrap()]);
    common::expect_bad_input(
        &o,
        &[
            "summary.json",
            "trace_parquet_sha256",
            "trace.parquet beside it",
        ],
    );
}

/// Steps in a trace.parquet, in order, one per row.
fn parquet_steps(path: &Path) -> Vec<(u64, Option<f64>, bool)> {
    let mut out = Vec::new();
    for b in parquet_batches(path) {
        let col = |name: &str| b.column_by_name(name).unwrap().clone();
        let (step, force, present) = (col("step"), col("force_n"), col("present"));
        let step = step.as_any().downcast_ref::<UInt64Array>().unwrap();
        let force = force.as_any().downcast_ref::<Float64Array>().unwrap();
        let present = present.as_any().downcast_ref::<BooleanArray>().unwrap();
        for i in 0..b.num_rows() {
            let u = (!force.is_null(i)).then(|| force.value(i));
            out.push((step.value(i), u, present.value(i)));
        }
    }
    out
}

#[test]
fn compare_passes_trace_every_and_trace_format_to_each_laws_run() {
    let dir = tempfile::tempdir().unwrap();
    let sc = short("comparison/paper.toml", dir.path());
    let out = dir.path().join("compare");
    let o = platoon(&[
        "compare",
        sc.to_str().unwrap(),
        "--laws",
        "et_eso_dsc,ploeg",
        "--backend",
        "pure",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--trace-every",
        "10",
        "--trace-format",
        "parquet",
    ]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", show(&o));
    let mut r = csv::Reader::from_path(out.join("table.csv")).expect("table.csv");
    let rows: Vec<std::collections::HashMap<String, String>> =
        r.deserialize().map(|row| row.unwrap()).collect();
    assert_eq!(rows.len(), 2, "{}", show(&o));
    for row in rows {
        let run = out.join(&row["law"]);
        assert_eq!(traces_in(&run), ["trace.parquet"], "{}", row["law"]);
        assert_eq!(summary(&run).trace_every, 10);
        let steps = parquet_steps(&run.join("trace.parquet"));
        let want: Vec<u64> = (0..=200).map(|k| k * 10).flat_map(|k| [k; 9]).collect();
        assert_eq!(steps.iter().map(|s| s.0).collect::<Vec<_>>(), want);
        // The table's control energy is over the trace's samples, 10 ms apart.
        let energy: f64 = steps
            .iter()
            .filter(|s| s.2)
            .filter_map(|s| s.1)
            .map(|u| u * u * 0.01)
            .sum();
        let tabled: f64 = row["control_energy_n2s"].parse().unwrap();
        assert!(
            (tabled - energy).abs() <= 1e-9 * energy,
            "{}: {tabled} vs {energy}",
            row["law"]
        );
    }
}

/// Reads trace.parquet with pandas and with polars and prints, for each, the rows, the columns
/// and the last row's gap_m and spacing_error_m, and the leader's empty gaps.
const READ_BOTH: &str = r#"
import json, sys
import pandas as pd
import polars as pl
path = sys.argv[1]
d = pd.read_parquet(path)
p = pl.read_parquet(path)
print(json.dumps({
    "pandas": [len(d), list(d.columns), float(d["gap_m"].iloc[-1]),
               float(d["spacing_error_m"].iloc[-1]), int(d["gap_m"].isna().sum())],
    "polars": [p.height, p.columns, p["gap_m"][-1], p["spacing_error_m"][-1],
               p["gap_m"].null_count()],
}))
"#;

#[test]
fn pandas_and_polars_read_trace_parquet_as_trace_csv_holds_it() {
    let Some(python) = venv_python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let sc = short_paper(dir.path());
    let run = dir.path().join("run");
    sim(&sc, &run, &["--trace-format", "both"]);
    let o = std::process::Command::new(&python)
        .args(["-c", READ_BOTH, run.join("trace.parquet").to_str().unwrap()])
        .env_remove("PYTHONPATH")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    let got: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (header, rows) = csv_cells(&run.join("trace.csv"));
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let last = rows.last().unwrap();
    let number = |name: &str| last[col(name)].parse::<f64>().unwrap();
    let leaders = rows.iter().filter(|r| r[col("gap_m")].is_empty()).count();
    let want = serde_json::json!([
        rows.len(),
        header,
        number("gap_m"),
        number("spacing_error_m"),
        leaders
    ]);
    assert_eq!(leaders, 2001, "one leader row a step");
    assert_eq!(got["pandas"], want, "{}", show(&o));
    assert_eq!(got["polars"], want, "{}", show(&o));
}

#[test]
fn a_trace_parquet_that_cannot_be_written_fails_the_run_naming_it_and_leaves_no_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    let sc = short_paper(dir.path());
    let run = dir.path().join("run");
    // A folder where the finished file must go, put there while the run is on (2 s of wall
    // time): the rename onto it fails.
    let args = [
        "sim",
        sc.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--no-plots",
        "--quiet",
        "--trace-format",
        "parquet",
        "--real-time",
    ];
    let o = crate::common::run_with_folder_in_the_way(&args, &run, "trace.parquet");
    assert_eq!(o.status.code(), Some(1), "{}", show(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(run.join("trace.parquet").to_str().unwrap()),
        "{err}"
    );
    let s = summary(&run);
    assert!(!s.ok && s.trace_parquet_sha256.is_none(), "{:?}", s.failure);
    assert!(s.failure.unwrap().contains("trace.parquet"));
    assert_eq!(traces_in(&run), ["trace.parquet"], "no temporary file left");
    assert!(run.join("trace.parquet").is_dir());
}
