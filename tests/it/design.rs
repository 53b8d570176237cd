//! `platoon design`: the paper's conditions printed with a verdict each, the exit-code contract
//! and the JSON form, on the real binary.

use crate::common;

use common::{expect_bad_input, platoon, scenario, show};

/// Every condition `platoon design` evaluates, by name.
const CONDITIONS: &[&str] = &[
    "Lemma 1: b_hat range",
    "Lemma 1: l bound",
    "Lemma 1: M bound",
    "Lemma 1: inter-event time",
    "Theorem 1: delta, eps",
    "C1",
    "C1 with e_i(0)",
    "C2: k1",
    "C2: k2",
    "C2: k3",
    "C3: kappa1",
    "C3: kappa2",
    "C2-C3: one xi",
    "Discrete loop: worst corner",
    "Discrete loop: delay margin",
];

/// The verdict printed in front of condition `name`, if its line is there.
fn verdict<'a>(stdout: &'a str, name: &str) -> Option<&'a str> {
    stdout.lines().find_map(|l| {
        let (verdict, rest) = l.trim_start().split_once(' ')?;
        let named = rest.trim_start().strip_prefix(name)?;
        (named.starts_with("  ") && ["holds", "FAILS"].contains(&verdict)).then_some(verdict)
    })
}

#[test]
fn paper_gains_fail_lemma_1_and_c2_c3_but_the_discrete_loop_is_stable_at_1_ms() {
    let path = scenario("paper_straight/eps_0_1.toml");
    let out = platoon(&["design", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", show(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    for name in CONDITIONS {
        assert!(
            verdict(&text, name).is_some(),
            "no verdict for {name}:\n{text}"
        );
    }
    for fails in [
        "Lemma 1: M bound",
        "Lemma 1: l bound",
        "C2: k3",
        "C2-C3: one xi",
    ] {
        assert_eq!(verdict(&text, fails), Some("FAILS"), "{fails}:\n{text}");
    }
    for holds in ["Lemma 1: b_hat range", "C1", "Discrete loop: worst corner"] {
        assert_eq!(verdict(&text, holds), Some("holds"), "{holds}:\n{text}");
    }
    let corners = text
        .lines()
        .filter(|l| l.contains("Discrete loop: m = "))
        .count();
    assert_eq!(corners, 16, "one line per corner of the box:\n{text}");
    assert!(text.contains("verdict: "), "{text}");
}

#[test]
fn json_has_one_object_per_condition_with_the_text_verdicts() {
    let path = scenario("paper_straight/eps_0_01.toml");
    let text = platoon(&["design", path.to_str().unwrap()]);
    let json = platoon(&["design", path.to_str().unwrap(), "--json"]);
    assert_eq!(json.status.code(), Some(1), "{}", show(&json));
    let report: serde_json::Value = serde_json::from_slice(&json.stdout).expect("JSON on stdout");
    let conditions = report["conditions"].as_array().expect("conditions");
    let stdout = String::from_utf8_lossy(&text.stdout);
    for name in CONDITIONS {
        let c = conditions
            .iter()
            .find(|c| c["name"] == *name)
            .unwrap_or_else(|| panic!("no {name} in the JSON"));
        let holds = c["holds"].as_bool().expect("holds is a bool");
        let printed = verdict(&stdout, name).expect("printed");
        assert_eq!(printed == "holds", holds, "{name}");
    }
    assert_eq!(report["bounds"].as_array().map(Vec::len), Some(8));
}

#[test]
fn the_lemma_1_study_meets_the_lemma() {
    let path = scenario("paper_straight/lemma_1.toml");
    let out = platoon(&["design", path.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    for holds in [
        "Lemma 1: l bound",
        "Lemma 1: M bound",
        "Lemma 1: inter-event time",
    ] {
        assert_eq!(verdict(&text, holds), Some("holds"), "{holds}:\n{text}");
    }
}

#[test]
fn a_missing_file_is_bad_input_naming_it() {
    let out = platoon(&["design", "sumo_scenarios/no_such_scenario.toml"]);
    expect_bad_input(&out, &["no_such_scenario.toml"]);
    assert!(out.stdout.is_empty());
}

#[test]
fn a_law_other_than_et_eso_dsc_is_bad_input_naming_the_key() {
    let path = scenario("paper_straight/linear.toml");
    let out = platoon(&["design", path.to_str().unwrap()]);
    expect_bad_input(&out, &["linear.toml", "controller.kind", "et_eso_dsc"]);
}

/// The paper scenario with every follower at the parameter box's corner m = 1500 kg, tau = 0.2 s
/// (the worst for the sampled loop), at control period `period_s` and a 20 us plant step.
fn corner_scenario(dir: &std::path::Path, period_s: &str) -> std::path::PathBuf {
    let paper = scenario("paper_straight/eps_0_1.toml");
    let text = std::fs::read_to_string(&paper).unwrap();
    let mut doc: toml::Table = text.parse().unwrap();
    doc["run"]["control_period_s"] = period_s.parse::<f64>().unwrap().into();
    doc["run"]["plant_step_s"] = 2e-5.into();
    doc["vehicles"]["mass_kg"] = toml::Value::Array(vec![1500.0.into(), 1500.0.into()]);
    doc["vehicles"]["inertial_delay_s"] = toml::Value::Array(vec![0.2.into(), 0.2.into()]);
    doc.remove("sumo");
    let path = dir.join(format!("corner_{period_s}.toml"));
    std::fs::write(&path, toml::to_string(&doc).unwrap()).unwrap();
    path
}

/// Asserts the design's worst-corner verdict on `path` (`stable`: holds), then runs it in the
/// pure model and returns its summary and output.
fn design_then_run(
    path: &std::path::Path,
    stable: bool,
    what: &str,
) -> (platoon::record::Summary, std::process::Output) {
    let design = platoon(&["design", path.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&design.stdout);
    let want = if stable { "holds" } else { "FAILS" };
    assert_eq!(
        verdict(&text, "Discrete loop: worst corner"),
        Some(want),
        "{what}: {text}"
    );
    let out = tempfile::tempdir().unwrap();
    let run = platoon(&[
        "sim",
        path.to_str().unwrap(),
        "--out",
        out.path().to_str().unwrap(),
        "--no-plots",
        "--no-check",
        "--quiet",
    ]);
    (common::summary(out.path()), run)
}

#[test]
fn the_largest_stable_period_separates_runs_that_hold_from_runs_that_diverge() {
    // `platoon design` puts the edge at 1.45 ms for the paper's gains (README); the pure model
    // at the worst corner must hold just below it and diverge just above it.
    let tmp = tempfile::tempdir().unwrap();
    for (period, stable) in [("0.00144", true), ("0.00148", false)] {
        let path = corner_scenario(tmp.path(), period);
        let (summary, run) = design_then_run(&path, stable, &format!("{period} s"));
        if stable {
            assert!(
                summary.completed && summary.ok,
                "{period} s: {}",
                show(&run)
            );
        } else {
            let failure = summary.failure.unwrap_or_default();
            assert!(failure.contains("diverged"), "{period} s: {failure}");
        }
    }
}

/// `corner_scenario` at 1 ms with lower bandwidths (k3 30, l 60, kappa2 0.05), exact updates, a
/// law that feeds its observer the command of 10 ms ago, and a plant input delay of `plant_ms`.
fn delayed_corner_scenario(dir: &std::path::Path, plant_ms: u32) -> std::path::PathBuf {
    let base = corner_scenario(dir, "0.001");
    let mut doc: toml::Table = std::fs::read_to_string(&base).unwrap().parse().unwrap();
    doc["run"]["plant_step_s"] = 1e-4.into();
    let law = doc["controller"].as_table_mut().unwrap();
    law.insert("k3".into(), 30.0.into());
    law.insert("l".into(), 60.0.into());
    law.insert("kappa2".into(), 0.05.into());
    law.insert("discretisation".into(), "zero_order_hold".into());
    let mut actuator = toml::Table::new();
    actuator.insert("input_delay_s".into(), 0.01.into());
    law.insert("actuator".into(), actuator.clone().into());
    actuator.insert("input_delay_s".into(), (plant_ms as f64 * 1e-3).into());
    doc.insert("actuator".into(), actuator.into());
    let path = dir.join(format!("delayed_corner_{plant_ms}ms.toml"));
    std::fs::write(&path, toml::to_string(&doc).unwrap()).unwrap();
    path
}

#[test]
fn the_delay_margin_separates_runs_that_hold_from_runs_that_do_not() {
    // The design's worst-corner delay margin for these gains is 21 ms; the pure model at that
    // corner settles within eps at 21 ms of plant delay, and at 22 ms its error grows instead.
    let tmp = tempfile::tempdir().unwrap();
    let json = platoon(&[
        "design",
        delayed_corner_scenario(tmp.path(), 10).to_str().unwrap(),
        "--json",
    ]);
    let report: serde_json::Value = serde_json::from_slice(&json.stdout).expect("design JSON");
    let margins: Vec<u64> = report["discrete"]["corners"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["delay_margin"]["periods"].as_u64().expect("a margin"))
        .collect();
    let edge = *margins.iter().min().unwrap() as u32;
    assert_eq!(
        edge, 21,
        "worst-corner delay margin in periods: {margins:?}"
    );
    let mut settle = Vec::new();
    for (plant_ms, stable) in [(edge, true), (edge + 1, false)] {
        let path = delayed_corner_scenario(tmp.path(), plant_ms);
        let (s, run) = design_then_run(&path, stable, &format!("{plant_ms} ms"));
        assert!(s.completed, "{plant_ms} ms: {}", show(&run));
        let held = s.eps_held_on_settle_window;
        assert_eq!(
            held,
            stable,
            "{plant_ms} ms: eps held = {held}: {}",
            show(&run)
        );
        let on_settle = s
            .overall
            .windows
            .iter()
            .find(|w| w.from_s == 12.0 && w.to_s == 15.0);
        settle.push(
            on_settle
                .and_then(|w| w.max_abs_error_m)
                .expect("the settle window"),
        );
    }
    assert!(
        settle[1] > 5.0 * settle[0],
        "settle-window errors at the edge and one period past it: {settle:?}"
    );
}
