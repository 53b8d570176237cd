//! `platoon compare`: the table's figures are the laws' own summaries, the figures are written,
//! bad input is refused before anything is written, a SUMO-backend comparison runs each law
//! in its own process (real SUMO), and a comparison across scenarios tabulates every (law,
//! scenario) pair's own summary.

use crate::common;

use std::collections::HashMap;
use std::path::Path;
use std::process::Output;

use common::{platoon, scenario, show, summary};

const PAPER: &str = "comparison/paper.toml";

/// `platoon compare <scenario> --laws <laws> --out <out>` plus `extra`.
fn compare(scenario: &Path, laws: &str, out: &Path, extra: &[&str]) -> Output {
    compare_across(&[scenario], laws, out, extra)
}

/// `platoon compare <scenarios>... --laws <laws> --out <out>` plus `extra`.
fn compare_across(scenarios: &[&Path], laws: &str, out: &Path, extra: &[&str]) -> Output {
    let mut args: Vec<&str> = vec!["compare"];
    args.extend(scenarios.iter().map(|s| s.to_str().unwrap()));
    args.extend(["--laws", laws, "--out", out.to_str().unwrap(), "--quiet"]);
    args.extend_from_slice(extra);
    platoon(&args)
}

/// table.csv as one map per row, column name to cell.
fn table(out: &Path) -> Vec<HashMap<String, String>> {
    let mut r = csv::Reader::from_path(out.join("table.csv")).expect("table.csv");
    r.deserialize().map(|row| row.expect("table row")).collect()
}

fn number(row: &HashMap<String, String>, column: &str) -> f64 {
    row[column]
        .parse()
        .unwrap_or_else(|e| panic!("{column} = {:?}: {e}", row[column]))
}

/// A comparison's exit code is 1 exactly when some law's row failed.
fn assert_exit_matches_rows(out: &Output, rows: &[HashMap<String, String>]) {
    let any_failed = rows.iter().any(|r| r["status"] != "ok");
    assert_eq!(
        out.status.code(),
        Some(i32::from(any_failed)),
        "{}",
        show(out)
    );
}

/// Every row's figures are the ones its own run directory's summary.json holds.
fn assert_rows_match_summaries(out: &Path, rows: &[HashMap<String, String>], laws: &[&str]) {
    let names: Vec<&str> = rows.iter().map(|r| r["law"].as_str()).collect();
    assert_eq!(names, laws);
    for row in rows {
        let s = summary(&out.join(&row["law"]));
        assert_eq!(s.law.as_deref(), Some(row["law"].as_str()));
        assert_eq!(row["backend"], s.backend);
        assert_eq!(number(row, "max_abs_error_m"), s.overall.max_abs_error_m);
        assert_eq!(number(row, "min_gap_m"), s.overall.min_gap_m);
        assert_eq!(number(row, "max_abs_force_n"), s.overall.max_abs_force_n);
        for w in &s.overall.windows {
            let cell = &row[&format!("max_abs_error_m_{}_{}_s", w.from_s, w.to_s)];
            assert_eq!(cell.parse::<f64>().ok(), w.max_abs_error_m, "window {w:?}");
        }
        let peaks: Vec<f64> = s.followers.iter().map(|f| f.max_abs_error_m).collect();
        let floor = platoon::record::compare::STRING_GAIN_FLOOR_M;
        let gain = peaks
            .windows(2)
            .filter(|p| p[0] >= floor)
            .map(|p| p[1] / p[0])
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(number(row, "string_gain_linf"), gain);
        let envelope_held = envelope_held(&out.join(&row["law"]));
        assert_eq!(
            row["envelope"],
            envelope_held.map_or("none", |h| if h { "held" } else { "violated" })
        );
        assert_eq!(
            row["status"] == "ok",
            s.ok && envelope_held != Some(false),
            "{row:?}"
        );
    }
}

/// Whether the run's end-of-run envelope check (check.json) passed; None without a check.
fn envelope_held(run: &Path) -> Option<bool> {
    let text = std::fs::read_to_string(run.join("check.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).expect("check.json parses");
    Some(v["passed"].as_bool().expect("check.json has passed"))
}

/// Control energy from trace.csv: the sum over followers and steps of u^2 T.
fn energy_from_trace(run: &Path, period_s: f64) -> f64 {
    let mut r = csv::Reader::from_path(run.join("trace.csv")).expect("trace.csv");
    r.deserialize::<platoon::record::TraceRow>()
        .map(|row| row.expect("trace row"))
        .filter(|row| row.present)
        .filter_map(|row| row.force_n)
        .map(|u| u * u * period_s)
        .sum()
}

fn assert_figures_written(out: &Path) {
    for f in [
        "peak_error_by_follower.png",
        "last_follower_error.png",
        "control_input.png",
    ] {
        let bytes = std::fs::read(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(
            bytes.len() > 1000 && bytes.starts_with(b"\x89PNG"),
            "{f} is not a PNG"
        );
    }
}

#[test]
fn pure_compare_tabulates_each_laws_own_summary_and_draws_the_figures() {
    let dir = tempfile::tempdir().unwrap();
    let laws = ["et_eso_dsc", "acc", "ploeg"];
    let out = compare(
        &scenario(PAPER),
        &laws.join(","),
        dir.path(),
        &["--backend", "pure"],
    );
    let rows = table(dir.path());
    assert_eq!(rows.len(), 3, "{}", show(&out));
    assert_exit_matches_rows(&out, &rows);
    assert_rows_match_summaries(dir.path(), &rows, &laws);
    let kinds: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r["kind"].as_str(), r["v2v"].as_str()))
        .collect();
    assert_eq!(
        kinds,
        [
            ("et_eso_dsc", "none"),
            ("acc", "none"),
            ("ploeg", "predecessor")
        ]
    );
    let energy = energy_from_trace(&dir.path().join("ploeg"), 0.001);
    let tabled = number(&rows[2], "control_energy_n2s");
    assert!(
        (tabled - energy).abs() <= 1e-9 * energy,
        "{tabled} vs {energy}"
    );
    let md = std::fs::read_to_string(dir.path().join("table.md")).unwrap();
    assert!(
        String::from_utf8_lossy(&out.stdout).contains(&md),
        "stdout lacks table.md"
    );
    assert_figures_written(dir.path());
}

fn expect_bad_input_and_nothing_written(out: &Output, dir: &Path, names: &[&str]) {
    assert_eq!(out.status.code(), Some(2), "{}", show(out));
    let err = String::from_utf8_lossy(&out.stderr);
    for n in names {
        assert!(err.contains(n), "message lacks {n:?}: {err}");
    }
    assert!(!dir.exists(), "{} was written", dir.display());
}

#[test]
fn an_unknown_law_is_bad_input_naming_its_key_and_nothing_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("out");
    let out = compare(&scenario(PAPER), "acc,no_such_law", &dir, &[]);
    expect_bad_input_and_nothing_written(
        &out,
        &dir,
        &["comparison.laws.no_such_law", "paper.toml"],
    );
}

#[test]
fn sumo_cc_on_the_pure_backend_is_bad_input_saying_it_runs_only_in_sumo() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("out");
    let out = compare(
        &scenario(PAPER),
        "ploeg,sumo_cc",
        &dir,
        &["--backend", "pure"],
    );
    expect_bad_input_and_nothing_written(
        &out,
        &dir,
        &["comparison.laws.sumo_cc.kind", "only in SUMO"],
    );
}

#[test]
fn a_law_named_twice_is_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("out");
    let out = compare(&scenario(PAPER), "acc,ploeg,acc", &dir, &[]);
    expect_bad_input_and_nothing_written(&out, &dir, &["--laws", "acc"]);
}

#[test]
fn sumo_compare_runs_ploeg_and_sumos_own_cc_model_each_in_its_own_process() {
    let dir = tempfile::tempdir().unwrap();
    let laws = ["ploeg", "sumo_cc"];
    // No --backend: the scenario has a [sumo] section, so the laws run in SUMO.
    let out = compare(
        &scenario(PAPER),
        &laws.join(","),
        dir.path(),
        &["--jobs", "2"],
    );
    let rows = table(dir.path());
    assert_eq!(rows.len(), 2, "{}", show(&out));
    assert_exit_matches_rows(&out, &rows);
    assert_rows_match_summaries(dir.path(), &rows, &laws);
    assert!(rows.iter().all(|r| r["backend"] == "sumo"), "{rows:?}");
    assert_eq!(rows[1]["kind"], "sumo_cc (ploeg)");
    assert_eq!(rows[1]["v2v"], "predecessor");
    assert_figures_written(dir.path());
}

#[test]
fn a_law_whose_run_refuses_its_input_is_an_error_naming_the_law_with_its_stderr() {
    let tmp = tempfile::tempdir().unwrap();
    for f in ["paper.toml", "comparison.sumocfg", "comparison.rou.xml"] {
        std::fs::copy(scenario("comparison").join(f), tmp.path().join(f)).unwrap();
    }
    std::fs::write(tmp.path().join("comparison.net.xml"), "not a network").unwrap();
    let out = compare(
        &tmp.path().join("paper.toml"),
        "ploeg",
        &tmp.path().join("out"),
        &[],
    );
    assert_eq!(out.status.code(), Some(1), "{}", show(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("law ploeg") && err.contains("net-file"),
        "{err}"
    );
    assert!(!tmp.path().join("out/table.csv").exists());
}

/// across.csv as one map per row, column name to cell.
fn across(out: &Path) -> Vec<HashMap<String, String>> {
    let mut r = csv::Reader::from_path(out.join("across.csv")).expect("across.csv");
    r.deserialize()
        .map(|row| row.expect("across row"))
        .collect()
}

/// A PNG's width and height, from its IHDR chunk; panics unless `bytes` start a PNG.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert!(
        bytes.len() > 1000 && bytes.starts_with(b"\x89PNG\r\n\x1a\n") && &bytes[12..16] == b"IHDR",
        "not a PNG ({} bytes)",
        bytes.len()
    );
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn compare_across_scenarios_tabulates_every_pairs_own_summary_in_order_and_draws_the_figure() {
    let dir = tempfile::tempdir().unwrap();
    let stems = ["v2v_loss_0", "v2v_loss_30", "v2v_blackout_2s"];
    let laws = ["degraded_cacc", "et_eso_dsc"];
    let paths: Vec<_> = stems
        .iter()
        .map(|s| scenario(&format!("realism/{s}.toml")))
        .collect();
    let paths: Vec<&Path> = paths.iter().map(|p| p.as_path()).collect();
    let out = compare_across(&paths, &laws.join(","), dir.path(), &["--backend", "pure"]);

    // Exit 1 exactly when some pair's row failed, as for one scenario.
    let per_scenario: Vec<HashMap<String, String>> = stems
        .iter()
        .flat_map(|s| {
            let rows = table(&dir.path().join(s));
            let names: Vec<&str> = rows.iter().map(|r| r["law"].as_str()).collect();
            assert_eq!(names, laws, "{s}/table.csv");
            rows
        })
        .collect();
    assert_exit_matches_rows(&out, &per_scenario);

    let rows = across(dir.path());
    let pairs: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r["law"].as_str(), r["scenario"].as_str()))
        .collect();
    let expected: Vec<(&str, &str)> = laws
        .iter()
        .flat_map(|l| stems.iter().map(move |s| (*l, *s)))
        .collect();
    assert_eq!(pairs, expected, "{}", show(&out));
    for row in &rows {
        let s = summary(&dir.path().join(&row["scenario"]).join(&row["law"]));
        assert_eq!(s.law.as_deref(), Some(row["law"].as_str()));
        assert_eq!(number(row, "max_abs_error_m"), s.overall.max_abs_error_m);
        assert_eq!(number(row, "min_gap_m"), s.overall.min_gap_m);
        assert_eq!(row["collisions"], s.collisions.len().to_string());
        assert_eq!(row["completed"], s.completed.to_string());
        let realism = s
            .realism
            .expect("a realism scenario's summary counts realism");
        assert_eq!(row["v2v_lost"], realism.v2v_lost.to_string());
        assert_eq!(row["saturated_steps"], realism.saturated_steps.to_string());
    }
    let paper: Vec<f64> = rows
        .iter()
        .filter(|r| r["law"] == "et_eso_dsc")
        .map(|r| number(r, "max_abs_error_m"))
        .collect();
    assert!(
        paper.iter().all(|e| *e == paper[0]),
        "the paper's law reads no V2V, yet max|e| moves with V2V loss: {paper:?}"
    );

    let png = std::fs::read(dir.path().join("across_max_error.png")).expect("across_max_error.png");
    assert_eq!(png_size(&png), (1000, 600));
    let md = std::fs::read_to_string(dir.path().join("across.md")).unwrap();
    assert_eq!(
        md.lines().filter(|l| l.starts_with("| ")).count(),
        1 + rows.len()
    );
}

#[test]
fn compare_across_a_scenario_lacking_a_law_is_bad_input_naming_the_file_and_nothing_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenario("realism/v2v_loss_10.toml")).unwrap();
    let renamed = text.replace("[comparison.laws.et_eso_dsc]", "[comparison.laws.eso]");
    assert_ne!(renamed, text);
    let lacking = tmp.path().join("lacks_et_eso_dsc.toml");
    std::fs::write(&lacking, renamed).unwrap();
    let dir = tmp.path().join("out");
    let out = compare_across(
        &[&scenario("realism/v2v_loss_0.toml"), &lacking],
        "degraded_cacc,et_eso_dsc",
        &dir,
        &["--backend", "pure"],
    );
    expect_bad_input_and_nothing_written(
        &out,
        &dir,
        &["lacks_et_eso_dsc.toml", "comparison.laws.et_eso_dsc"],
    );
}

#[test]
fn compare_across_platoons_of_different_sizes_is_bad_input_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenario("realism/v2v_loss_10.toml")).unwrap();
    // Seven followers: the last entry of each initial-state list goes.
    let seven: String = text
        .lines()
        .map(|l| match l.split_once(" = [") {
            Some((key, list)) if key.starts_with("initial_") => {
                format!("{key} = [{}]", list.rsplit_once(", ").unwrap().0)
            }
            _ if l.starts_with("followers = 8") => "followers = 7".to_string(),
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    let smaller = tmp.path().join("seven_followers.toml");
    std::fs::write(&smaller, seven).unwrap();
    let dir = tmp.path().join("out");
    let out = compare_across(
        &[&scenario("realism/v2v_loss_0.toml"), &smaller],
        "degraded_cacc",
        &dir,
        &["--backend", "pure"],
    );
    expect_bad_input_and_nothing_written(
        &out,
        &dir,
        &[
            "seven_followers.toml",
            "platoon.followers",
            "same number of followers",
        ],
    );
}
