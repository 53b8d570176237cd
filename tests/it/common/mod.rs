//! Helpers shared by the integration tests: the built binary, scenario paths and run outputs.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use platoon::record::Summary;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A scenario file under sumo_scenarios/.
pub fn scenario(rel: &str) -> PathBuf {
    root().join("sumo_scenarios").join(rel)
}

/// Runs the platoon binary with `args`, without a progress bar.
pub fn platoon(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("spawn platoon")
}

/// Runs `platoon <verb> <scenario> --out <dir> --no-plots` and returns the output.
pub fn run_to(verb: &str, scenario: &Path, out: &Path) -> Output {
    platoon(&[
        verb,
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
        "--quiet",
    ])
}

/// Reads a run's summary.json.
pub fn summary(dir: &Path) -> Summary {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary parses")
}

/// Stdout and stderr for assertion messages.
pub fn show(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Every follower's spacing error by (step, vehicle), from trace.csv.
pub fn spacing_errors(dir: &Path) -> Vec<(u64, u32, f64)> {
    let mut r = csv::Reader::from_path(dir.join("trace.csv")).expect("trace.csv");
    r.deserialize::<platoon::record::TraceRow>()
        .map(|row| row.expect("row"))
        .filter_map(|row| row.spacing_error_m.map(|e| (row.step, row.vehicle, e)))
        .collect()
}

/// Asserts exit 2 and that stderr names every one of `names`.
pub fn expect_bad_input(out: &Output, names: &[&str]) {
    assert_eq!(out.status.code(), Some(2), "{}", show(out));
    let err = String::from_utf8_lossy(&out.stderr);
    for n in names {
        assert!(err.contains(n), "message lacks {n:?}: {err}");
    }
}

/// A copy of the scenario `src` in `dir` as `<stem>.toml`, with whole lines replaced.
pub fn edited_copy(src: &Path, dir: &Path, stem: &str, replace: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(src).unwrap();
    for (from, to) in replace {
        assert!(text.contains(from), "fixture lacks {from:?}");
        text = text.replacen(from, to, 1);
    }
    let path = dir.join(format!("{stem}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// Every record batch of a trace.parquet, read with the parquet crate's own Arrow reader.
pub fn parquet_batches(path: &Path) -> Vec<arrow_array::RecordBatch> {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .and_then(|b| b.build())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .map(|b| b.expect("a record batch"))
        .collect()
}

/// The venv's python, or None when it is missing and PLATOON_REQUIRE_PYTHON is unset.
pub fn venv_python() -> Option<PathBuf> {
    let python = root().join(".venv/bin/python");
    if python.exists() {
        return Some(python);
    }
    assert!(
        std::env::var_os("PLATOON_REQUIRE_PYTHON").is_none(),
        "{} missing: run `make venv` (bash python_bridge/setup_venv.sh)",
        python.display()
    );
    eprintln!("skipped: {} missing (run `make venv`)", python.display());
    None
}

/// A scenario's text cut to `duration_s`: its `[run]` duration, and its objectives inside the
/// shorter run (a scenario refuses windows outside its run): the settle window the whole run, no
/// other window.
pub fn cut_to(text: &str, duration_s: f64) -> String {
    let mut out = String::with_capacity(text.len());
    let mut run_cut = false;
    for line in text.lines() {
        let l = if !run_cut && line.starts_with("duration_s = ") {
            run_cut = true;
            format!("duration_s = {duration_s:?}")
        } else if line.starts_with("settle_window_s = ") {
            format!("settle_window_s = [0.0, {duration_s:?}]")
        } else if line.starts_with("windows_s = ") {
            "windows_s = []".to_string()
        } else {
            line.to_string()
        };
        out.push_str(&l);
        out.push('\n');
    }
    assert!(run_cut, "the scenario has no duration_s");
    out
}

/// Runs `platoon <args>` (a `--real-time` run into `out`, so it lasts its simulated time) and,
/// once the run has claimed `out` (its `.platoon-out` marker is there, the folder emptied), puts
/// a folder at `out/<in_the_way>`: an end-of-run write there must then fail.
pub fn run_with_folder_in_the_way(args: &[&str], out: &Path, in_the_way: &str) -> Output {
    let child = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(args)
        .current_dir(root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn platoon");
    let marker = out.join(".platoon-out");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while !marker.exists() {
        assert!(
            std::time::Instant::now() < deadline,
            "the run never claimed {}",
            out.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    std::fs::create_dir_all(out.join(in_the_way).join("in_the_way")).unwrap();
    child.wait_with_output().expect("wait for platoon")
}
