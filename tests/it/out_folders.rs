//! One run per output folder, on the real binary: a reused `--out` cannot give a false verdict,
//! `check` refuses an envelope copy of another run, `design --tune`'s bounds, and refusals
//! (exit 2) leave nothing behind.

use crate::common;

use std::path::{Path, PathBuf};

use common::{expect_bad_input, platoon, scenario, show};

const PAPER: &str = "paper_straight/eps_0_1.toml";

/// The paper scenario renamed `short`, 5 s long (its settle window the last second) and without
/// `[sumo]`, written into `dir`.
fn short_scenario(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(scenario(PAPER)).unwrap();
    let mut doc: toml::Table = text.parse().unwrap();
    doc["name"] = "short".into();
    doc["run"]["duration_s"] = 5.0.into();
    let o = doc["objectives"].as_table_mut().unwrap();
    o["settle_window_s"] = toml::Value::Array(vec![4.0.into(), 5.0.into()]);
    o.remove("windows_s");
    doc.remove("sumo");
    let path = dir.join("short.toml");
    std::fs::write(&path, toml::to_string(&doc).unwrap()).unwrap();
    path
}

fn sim(scenario: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["sim", scenario.to_str().unwrap(), "--out"];
    args.extend([out.to_str().unwrap(), "--no-plots", "--quiet"]);
    args.extend_from_slice(extra);
    platoon(&args)
}

fn check(dir: &Path) -> std::process::Output {
    platoon(&["check", dir.to_str().unwrap()])
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    n.sort();
    n
}

#[test]
fn a_reused_out_cannot_give_a_false_verdict() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let a = sim(&scenario(PAPER), &out, &[]);
    assert_eq!(a.status.code(), Some(0), "{}", show(&a));
    assert_eq!(check(&out).status.code(), Some(0));
    // Scenario B has no envelope: the end-of-run check leaves none, and A's copy is gone.
    let b = sim(&short_scenario(tmp.path()), &out, &[]);
    assert_eq!(b.status.code(), Some(0), "{}", show(&b));
    assert_eq!(
        names(&out),
        [".platoon-out", "summary.json", "trace.csv"],
        "A's files are left"
    );
    let verdict = check(&out);
    let said = show(&verdict);
    assert!(!said.contains("NaN"), "{said}");
    expect_bad_input(&verdict, &["no envelope found", "short"]);
}

#[test]
fn check_refuses_an_envelope_copy_made_for_another_run() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    assert_eq!(sim(&scenario(PAPER), &a, &[]).status.code(), Some(0));
    let o = sim(&short_scenario(tmp.path()), &b, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    let copy = b.join("envelope.toml");
    std::fs::copy(a.join("envelope.toml"), &copy).unwrap();
    let fingerprint = |dir: &Path| common::summary(dir).scenario_fingerprint;
    let (fa, fb) = (fingerprint(&a), fingerprint(&b));
    assert_ne!(fa, fb);
    let refused = check(&b);
    let summary = b.join("summary.json");
    expect_bad_input(
        &refused,
        &[
            copy.to_str().unwrap(),
            summary.to_str().unwrap(),
            &fa,
            &fb,
            "scenario_fingerprint",
        ],
    );
}

#[test]
fn design_tune_bad_flags_are_exit_2_with_nothing_written() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("t");
    let paper = scenario(PAPER);
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["--mc-draws", "100000000000"],
            &["--mc-draws", "100000000000", "0..=10000"],
        ),
        (&["--max-iters", "0"], &["--max-iters", "0", "1..=1000"]),
        (
            &["--max-iters", "1001"],
            &["--max-iters", "1001", "1..=1000"],
        ),
        (&["--jobs", "257"], &["--jobs", "257", "1..=256"]),
        (
            &["--max-iters", "1000", "--mc-draws", "10000"],
            &["--max-iters", "--mc-draws", "10000000"],
        ),
        (&["--resume"], &["--resume", "journal.jsonl"]),
    ];
    for (flags, names) in cases {
        let mut args = vec!["design", "--tune", paper.to_str().unwrap()];
        args.extend(["--out", out.to_str().unwrap(), "--quiet"]);
        args.extend_from_slice(flags);
        let o = platoon(&args);
        expect_bad_input(&o, names);
        assert!(!out.exists(), "{flags:?} left {}", out.display());
    }
    // A manoeuvre that needs SUMO is refused before the search writes its journal.
    let cut_in = scenario("manoeuvres/cut_in.toml");
    let o = platoon(&[
        "design",
        "--tune",
        cut_in.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    expect_bad_input(&o, &["cut_in.toml", "manoeuvres[1]"]);
    assert!(
        !out.exists(),
        "the manoeuvre scenario left {}",
        out.display()
    );
}

#[test]
fn refusals_leave_nothing_behind() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let paper = scenario(PAPER).display().to_string();
    let linear = scenario("paper_straight/linear.toml").display().to_string();
    let compare = scenario("comparison/paper.toml").display().to_string();
    let missing = tmp.path().join("missing.toml").display().to_string();
    let cases: &[&[&str]] = &[
        &["sim", &missing, "--out", o],
        &["run", &paper, "--law", "no_such_law", "--out", o],
        &["sim", &paper, "--max-trace-gb", "0", "--out", o],
        &["compare", &compare, "--laws", "no_such_law", "--out", o],
        &["sweep", &paper, "--seeds", "5..1", "--out", o],
        &["sweep", "merge", &missing, "--out", o],
        &["design", "--tune", &linear, "--out", o],
        &["envelope", "record", &missing, "--out", o],
        &["check", &missing],
    ];
    for args in cases {
        let r = platoon(args);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", show(&r));
        assert!(
            names(tmp.path()).is_empty(),
            "{args:?} left {:?}",
            names(tmp.path())
        );
    }
    // A folder holding files no platoon command wrote is refused and left as it was.
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let r = platoon(&["sim", &paper, "--out", o, "--no-plots", "--quiet"]);
    expect_bad_input(&r, &["--out", o, "notes.txt", ".platoon-out"]);
    assert_eq!(names(&out), ["notes.txt"]);
}
