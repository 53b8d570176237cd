//! `platoon design --tune` on the real binary: the snippet is usable as-is, the same seed gives
//! the same gains, a resumed run equals an uninterrupted one, and bad input is exit 2.

use crate::common;

use std::path::{Path, PathBuf};

use common::{expect_bad_input, platoon, scenario, show};

/// The 50 ms real-car scenario shortened to 3 s and 2 followers, its manoeuvre at 0.5-1.5 s and
/// its settle window on [2, 3] s.
fn short_scenario(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(scenario("real_car/delay_050ms.toml")).unwrap();
    let mut doc: toml::Table = text.parse().unwrap();
    doc["run"]["duration_s"] = 3.0.into();
    let p = doc["platoon"].as_table_mut().unwrap();
    p["followers"] = 2.into();
    for key in [
        "initial_position_m",
        "initial_speed_mps",
        "initial_accel_mps2",
    ] {
        let a = p[key].as_array().unwrap()[..3].to_vec();
        p[key] = toml::Value::Array(a);
    }
    doc["leader"]["manoeuvres"] = toml::Value::Array(vec![toml::Value::Table(
        [
            ("start_s".to_string(), 0.5.into()),
            ("duration_s".to_string(), 1.0.into()),
            ("peak_accel_mps2".to_string(), 2.0.into()),
        ]
        .into_iter()
        .collect(),
    )]);
    doc["objectives"]["settle_window_s"] = toml::Value::Array(vec![2.0.into(), 3.0.into()]);
    doc["objectives"]["windows_s"] =
        toml::Value::Array(vec![toml::Value::Array(vec![0.0.into(), 3.0.into()])]);
    doc.remove("sumo");
    let path = dir.join("short.toml");
    std::fs::write(&path, toml::to_string(&doc).unwrap()).unwrap();
    path
}

/// Runs a small tune of `path` into `out`.
fn tune(path: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "design",
        "--tune",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--mc-draws",
        "1",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = platoon(&args);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", show(&o));
    o
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn same_seed_same_snippet_and_a_resumed_run_equals_an_uninterrupted_one() {
    let tmp = tempfile::tempdir().unwrap();
    let path = short_scenario(tmp.path());
    let (a, b, c) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("c"),
    );
    let out = tune(&path, &a, &["--max-iters", "3", "--seed", "7"]);
    let text = String::from_utf8_lossy(&out.stdout);
    for want in [
        "k3",
        "kappa2",
        "delay margin",
        "settle max|e|",
        "corner m=",
        "Monte Carlo",
        "verdict:",
    ] {
        assert!(text.contains(want), "no {want}:\n{text}");
    }
    tune(&path, &b, &["--max-iters", "3", "--seed", "7"]);
    assert_eq!(read(&a, "tune.toml"), read(&b, "tune.toml"));
    // c: 1 iteration, then resumed to 3: the same as a.
    tune(&path, &c, &["--max-iters", "1", "--seed", "7"]);
    let resumed = tune(&path, &c, &["--max-iters", "3", "--seed", "7", "--resume"]);
    assert!(
        String::from_utf8_lossy(&resumed.stdout).contains("from the journal"),
        "{}",
        show(&resumed)
    );
    assert_eq!(read(&a, "tune.toml"), read(&c, "tune.toml"));
    let report: serde_json::Value = serde_json::from_str(&read(&c, "tune.json")).unwrap();
    assert!(report["replayed"].as_u64().unwrap() > 0, "{report}");
    assert_eq!(report["best"]["corners"].as_array().map(Vec::len), Some(16));

    // The snippet replaces the scenario's [controller] and the scenario still loads and runs.
    let snippet: toml::Table = read(&a, "tune.toml").parse().expect("tune.toml parses");
    let mut doc: toml::Table = std::fs::read_to_string(&path).unwrap().parse().unwrap();
    doc["controller"] = snippet["controller"].clone();
    assert_eq!(
        doc["controller"]["actuator"]["input_delay_s"].as_float(),
        Some(0.05),
        "the scenario's actuator options are kept"
    );
    let tuned = tmp.path().join("tuned.toml");
    std::fs::write(&tuned, toml::to_string(&doc).unwrap()).unwrap();
    let run_dir = tmp.path().join("run");
    let run = common::run_to("sim", &tuned, &run_dir);
    assert!(common::summary(&run_dir).completed, "{}", show(&run));
}

#[test]
fn a_resume_of_another_seed_is_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let path = short_scenario(tmp.path());
    let out = tmp.path().join("t");
    let none = platoon(&[
        "design",
        "--tune",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
    ]);
    expect_bad_input(&none, &["journal.jsonl", "--resume"]);
    tune(&path, &out, &["--max-iters", "1", "--seed", "1"]);
    let other = platoon(&[
        "design",
        "--tune",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--mc-draws",
        "1",
        "--seed",
        "2",
        "--resume",
    ]);
    expect_bad_input(&other, &["journal.jsonl", "--resume", "seed"]);
}

#[test]
fn bad_input_is_exit_2_naming_the_file_or_flag() {
    let missing = platoon(&["design", "--tune", "sumo_scenarios/no_such_scenario.toml"]);
    expect_bad_input(&missing, &["no_such_scenario.toml"]);
    let linear = scenario("paper_straight/linear.toml");
    let out = platoon(&["design", "--tune", linear.to_str().unwrap()]);
    expect_bad_input(&out, &["linear.toml", "controller.kind", "et_eso_dsc"]);
    let path = scenario("real_car/delay_050ms.toml");
    let zero = platoon(&[
        "design",
        "--tune",
        path.to_str().unwrap(),
        "--max-iters",
        "0",
    ]);
    expect_bad_input(&zero, &["--max-iters"]);
    let no_tune = platoon(&["design", path.to_str().unwrap(), "--out", "x"]);
    expect_bad_input(&no_tune, &["--out", "--tune"]);
}
