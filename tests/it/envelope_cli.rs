//! `platoon check` and `platoon envelope record` through the binary: exit codes 0 / 1 / 2, the
//! violation table, JSON and JUnit output, and bad input named by file, key and reason.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn platoon(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("spawn platoon")
}

fn show(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

const ESO_ENVELOPE: &str = "sumo_scenarios/paper_straight/eps_0_1.envelope.toml";

/// Runs a paper scenario once per test binary into the target's scratch directory.
fn run_once(stem: &'static str, cell: &'static OnceLock<PathBuf>) -> &'static Path {
    cell.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join("envelope_cli")
            .join(stem);
        let _ = std::fs::remove_dir_all(&dir);
        let scenario = format!("sumo_scenarios/paper_straight/{stem}.toml");
        let out = platoon(&[
            "sim",
            &scenario,
            "--out",
            s(&dir),
            "--no-plots",
            "--quiet",
            "--no-check",
        ]);
        assert!(
            matches!(out.status.code(), Some(0 | 1)),
            "{scenario}: {}",
            show(&out)
        );
        dir
    })
}

fn eso_run() -> &'static Path {
    static CELL: OnceLock<PathBuf> = OnceLock::new();
    run_once("eps_0_1", &CELL)
}

fn linear_run() -> &'static Path {
    static CELL: OnceLock<PathBuf> = OnceLock::new();
    run_once("linear", &CELL)
}

/// A copy of the ESO run's trace.csv and summary.json in a fresh directory.
fn copy_of_eso_run() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for f in ["trace.csv", "summary.json"] {
        std::fs::copy(eso_run().join(f), dir.path().join(f)).unwrap();
    }
    dir
}

fn expect_bad_input(out: &Output, names: &[&str]) {
    assert_eq!(out.status.code(), Some(2), "{}", show(out));
    let err = String::from_utf8_lossy(&out.stderr);
    for n in names {
        assert!(err.contains(n), "message lacks {n:?}: {err}");
    }
}

#[test]
fn the_eso_run_holds_its_envelope() {
    let out = platoon(&["check", s(eso_run()), "--envelope", ESO_ENVELOPE]);
    assert_eq!(out.status.code(), Some(0), "{}", show(&out));
    assert!(String::from_utf8_lossy(&out.stdout).contains(": held ("));
}

#[test]
fn the_linear_run_violates_the_eso_envelope_and_the_table_says_where() {
    let junit = tempfile::tempdir().unwrap();
    let junit_file = junit.path().join("check.xml");
    let out = platoon(&[
        "check",
        s(linear_run()),
        "--envelope",
        ESO_ENVELOPE,
        "--junit",
        s(&junit_file),
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", show(&out));
    let table = String::from_utf8_lossy(&out.stdout);
    // Follower 8 leaves the [6, 12] s spacing-error bound: the row names follower, window, bound and time.
    let row = table
        .lines()
        .find(|l| {
            l.starts_with("8 ")
                && l.contains("[6, 12]")
                && l.contains("|e| m <=")
                && l.contains("spacing_error")
        })
        .unwrap_or_else(|| panic!("no row for follower 8 on [6, 12]:\n{table}"));
    assert!(row.contains("FAIL"), "{row}");
    assert!(table.contains("collisions <= 0"), "{table}");
    assert!(table.contains("VIOLATED"), "{table}");
    assert!(table.contains("note: the envelope was recorded for scenario"));

    let xml = std::fs::read_to_string(&junit_file).unwrap();
    assert!(xml.starts_with("<?xml"));
    assert!(xml.contains("<failure ") && xml.contains("type=\"envelope violation\""));
    assert_eq!(
        xml.matches("<testcase ").count(),
        xml.matches("classname=").count()
    );
    assert!(
        !xml.contains("<=") && !xml.contains("<6"),
        "unescaped markup"
    );
}

#[test]
fn json_output_gives_follower_window_worst_value_and_time() {
    let out = platoon(&[
        "check",
        s(linear_run()),
        "--envelope",
        ESO_ENVELOPE,
        "--format",
        "json",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", show(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json on stdout");
    assert_eq!(v["passed"], false);
    assert!(v["violations"].as_u64().unwrap() > 0);
    let bad = v["outcomes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| {
            o["follower"] == 8
                && o["window_s"] == serde_json::json!([6.0, 12.0])
                && o["quantity"] == "|e| m"
        })
        .expect("follower 8 on [6, 12]");
    assert_eq!(bad["held"], false);
    let (worst, limit) = (
        bad["worst"].as_f64().unwrap(),
        bad["limit"].as_f64().unwrap(),
    );
    assert!(worst > limit && (bad["excess"].as_f64().unwrap() - (worst - limit)).abs() < 1e-12);
    let t = bad["at_time_s"].as_f64().unwrap();
    assert!((6.0..=12.0).contains(&t), "{t}");
}

#[test]
fn a_corrupted_trace_is_bad_input() {
    let dir = copy_of_eso_run();
    let trace = dir.path().join("trace.csv");
    let text = std::fs::read_to_string(&trace).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[100] = lines[100].replacen(",true,", ",maybe,", 1);
    std::fs::write(&trace, lines.join("\n") + "\n").unwrap();
    let out = platoon(&["check", s(dir.path()), "--envelope", ESO_ENVELOPE]);
    expect_bad_input(&out, &["trace.csv", "row 101", "malformed"]);
}

#[test]
fn a_truncated_trace_is_bad_input() {
    let dir = copy_of_eso_run();
    let trace = dir.path().join("trace.csv");
    let text = std::fs::read_to_string(&trace).unwrap();
    // Cut mid-row, as a crash would.
    std::fs::write(&trace, &text[..text.len() / 2]).unwrap();
    let out = platoon(&["check", s(dir.path()), "--envelope", ESO_ENVELOPE]);
    expect_bad_input(&out, &["trace.csv"]);

    // Cut at a whole step: the trace reads, but it no longer matches summary.json.
    let rows: Vec<&str> = text.lines().collect();
    let keep = 1 + 9 * 5000;
    std::fs::write(&trace, rows[..keep].join("\n") + "\n").unwrap();
    let out = platoon(&["check", s(dir.path()), "--envelope", ESO_ENVELOPE]);
    expect_bad_input(&out, &["summary.json", "does not match trace.csv"]);
}

#[test]
fn a_missing_trace_or_run_dir_is_bad_input() {
    let dir = copy_of_eso_run();
    std::fs::remove_file(dir.path().join("trace.csv")).unwrap();
    let out = platoon(&["check", s(dir.path()), "--envelope", ESO_ENVELOPE]);
    expect_bad_input(&out, &["trace.csv", "cannot read"]);
    let out = platoon(&["check", "/nonexistent/run", "--envelope", ESO_ENVELOPE]);
    expect_bad_input(&out, &["summary.json", "a run directory"]);
}

/// Writes a variant of the ESO envelope and checks the ESO run against it.
fn check_with_envelope(from: &str, to: &str) -> Output {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join(ESO_ENVELOPE)).unwrap();
    assert!(text.contains(from), "fixture lacks {from:?}");
    let file = dir.path().join("bad.envelope.toml");
    std::fs::write(&file, text.replacen(from, to, 1)).unwrap();
    platoon(&["check", s(eso_run()), "--envelope", s(&file)])
}

#[test]
fn an_envelope_with_an_unknown_key_is_bad_input() {
    let out = check_with_envelope("no_teleport = true", "no_teleport = true\nno_meteor = true");
    expect_bad_input(
        &out,
        &["bad.envelope.toml", "[safety]", "unknown field `no_meteor`"],
    );
    let out = check_with_envelope(
        "[[string_stability]]",
        "[[string_stability]]\ntolerance = 1.0",
    );
    expect_bad_input(&out, &["[[string_stability]]", "unknown field `tolerance`"]);
}

#[test]
fn an_envelope_with_a_bad_value_names_its_key() {
    let out = check_with_envelope("window_s = [12.0, 15.0]", "window_s = [15.0, 12.0]");
    expect_bad_input(
        &out,
        &[
            "bad.envelope.toml",
            "spacing_error[2].window_s",
            "after its end",
        ],
    );
    let out = check_with_envelope("followers = 8", "followers = 9");
    expect_bad_input(&out, &["bad.envelope.toml", "max_abs_m", "expected 9"]);
    let out = check_with_envelope("max_abs_m = 7.0", "max_abs_m = \"seven\"");
    expect_bad_input(&out, &["[[spacing_error]]", "a number, or an array"]);
    let out = check_with_envelope("max_abs_m = 7.0", "max_abs_m = [7.0, 7.0]");
    expect_bad_input(&out, &["spacing_error[1].max_abs_m", "has 2 entries"]);
}

#[test]
fn bad_input_still_writes_junit_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let junit = dir.path().join("j.xml");
    let out = platoon(&[
        "check",
        "/nonexistent/run",
        "--envelope",
        ESO_ENVELOPE,
        "--format",
        "json",
        "--junit",
        s(&junit),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", show(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["passed"], false);
    assert!(v["error"]["file"]
        .as_str()
        .unwrap()
        .ends_with("summary.json"));
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert!(xml.contains("errors=\"1\"") && xml.contains("<error "));
    assert!(xml.contains("type=\"bad input\""), "{xml}");
}

#[test]
fn without_envelope_the_check_finds_it_or_says_how() {
    // The run's scenario is found by name under ./sumo_scenarios.
    let out = platoon(&["check", s(eso_run())]);
    assert_eq!(out.status.code(), Some(0), "{}", show(&out));
    assert!(String::from_utf8_lossy(&out.stdout).contains("eps_0_1.envelope.toml"));

    // A scenario no envelope belongs to.
    let dir = copy_of_eso_run();
    let summary = dir.path().join("summary.json");
    let text = std::fs::read_to_string(&summary).unwrap();
    std::fs::write(
        &summary,
        text.replace("\"paper_straight_eps_0_1\"", "\"nowhere\""),
    )
    .unwrap();
    let out = platoon(&["check", s(dir.path())]);
    expect_bad_input(&out, &["no envelope found", "--envelope FILE"]);

    // A copy left in the run directory by the end-of-run check is used first.
    std::fs::copy(root().join(ESO_ENVELOPE), dir.path().join("envelope.toml")).unwrap();
    let out = platoon(&["check", s(dir.path())]);
    assert_eq!(out.status.code(), Some(0), "{}", show(&out));
}

#[test]
fn a_recorded_envelope_reads_back_states_its_origin_and_holds() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("new.envelope.toml");
    let out = platoon(&[
        "envelope",
        "record",
        s(eso_run()),
        "--margin",
        "0.1",
        "--floor-m",
        "0.002",
        "--window",
        "6,12",
        "--out",
        s(&file),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", show(&out));
    let text = std::fs::read_to_string(&file).unwrap();
    for h in [
        "# Made by:  platoon envelope record",
        "--margin 0.1",
        "# Date:",
        "# Backend:  pure",
        "# Margin:",
        "0.1 * |measured|",
        "floors 0.002 m",
    ] {
        assert!(text.contains(h), "header lacks {h:?}:\n{text}");
    }
    assert!(text.contains("window_s = [6.0, 12.0]"));
    assert!(!text.contains("window_s = [4.0, 6.0]"));
    let out = platoon(&["check", s(eso_run()), "--envelope", s(&file)]);
    assert_eq!(out.status.code(), Some(0), "{}", show(&out));
    // The linear baseline leaves it.
    let out = platoon(&["check", s(linear_run()), "--envelope", s(&file)]);
    assert_eq!(out.status.code(), Some(1), "{}", show(&out));

    let out = platoon(&["envelope", "record", s(eso_run()), "--margin=-1"]);
    expect_bad_input(&out, &["--margin", "non-negative"]);
}
