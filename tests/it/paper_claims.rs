//! The paper's Section-5 claims on the pure-model backend.

use crate::common;

use common::{run_to, scenario, show, summary};

fn run(name: &str) -> (platoon::record::Summary, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let out = run_to(
        "sim",
        &scenario(&format!("paper_straight/{name}.toml")),
        dir.path(),
    );
    let s = summary(dir.path());
    if name != "linear" {
        assert!(out.status.success(), "{}", show(&out));
    }
    (s, dir)
}

#[test]
fn eso_laws_keep_delta_and_eps() {
    for name in ["eps_0_1", "eps_0_01"] {
        let (s, _dir) = run(name);
        assert!(s.completed, "{name}: run incomplete");
        assert_eq!(s.steps_recorded, 15_001);
        assert!(
            s.overall.max_abs_error_m <= 7.0,
            "{name}: max|e| = {}",
            s.overall.max_abs_error_m
        );
        assert!(s.delta_held && s.eps_held_on_settle_window, "{name}: {s:?}");
        let settle = s.overall.windows.iter().find(|w| w.from_s == 12.0).unwrap();
        assert!(
            settle.max_abs_error_m.unwrap() <= s.eps_m,
            "{name}: {settle:?}"
        );
        assert!(s.collisions.is_empty());
    }
}

#[test]
fn linear_controller_is_clearly_worse() {
    let (eso, _a) = run("eps_0_1");
    let (lin, _b) = run("linear");
    let manoeuvre = |s: &platoon::record::Summary| {
        s.overall
            .windows
            .iter()
            .find(|w| w.from_s == 6.0)
            .unwrap()
            .max_abs_error_m
            .unwrap()
    };
    assert!(
        manoeuvre(&lin) > 10.0 * manoeuvre(&eso),
        "linear {} vs ESO {} on [6, 12] s",
        manoeuvre(&lin),
        manoeuvre(&eso)
    );
    assert!(!lin.ok, "the linear run should fail its objectives");
}

#[test]
fn eso_triggers_on_far_fewer_steps_than_time_triggered() {
    for name in ["eps_0_1", "eps_0_01"] {
        let (s, _dir) = run(name);
        let all = s.overall.triggers.unwrap();
        let updates = s.steps_recorded * s.followers.len() as u64;
        assert!(
            all * 5 < updates,
            "{name}: {all} triggers for {updates} updates"
        );
        for f in &s.followers {
            let triggers = f.triggers.expect("ESO reports triggers");
            assert!(
                triggers * 3 < s.steps_recorded,
                "{name} follower {}: {triggers} triggers in {} steps",
                f.vehicle.expect("a follower"),
                s.steps_recorded
            );
        }
    }
}

/// The proof of Theorem 1 bounds every inter-event time below by M/(l M + B) once Lemma 1 holds.
/// lemma_1.toml's gains meet the lemma (the paper's do not) and put that bound above two control
/// periods, so a trigger firing on consecutive samples would fail this.
#[test]
fn inter_event_times_respect_the_bound_of_lemma_1() {
    let (s, _dir) = run("lemma_1");
    let path = scenario("paper_straight/lemma_1.toml");
    let loaded = platoon::scenario::Scenario::load(&path).unwrap();
    let input = platoon::design::DesignInput::from_scenario(&loaded).unwrap();
    let bounds = platoon::design::bounds::per_follower(&input);
    for ((case, b), f) in input.followers.iter().zip(&bounds).zip(&s.followers) {
        let bound = platoon::design::lemma::min_inter_event_s(case, b)
            .unwrap_or_else(|| panic!("follower {}: Lemma 1 does not hold", case.index));
        assert!(
            bound > 2.0 * loaded.control_period_s,
            "follower {}: bound {bound} s is not above 2 T",
            case.index
        );
        let gap = f
            .min_inter_event_s_after_transient
            .expect("more than one trigger after the transient");
        assert!(
            gap >= bound,
            "follower {}: inter-event time {gap} s below Lemma 1's bound {bound} s",
            f.vehicle.expect("a follower")
        );
    }
}

#[test]
fn same_scenario_and_seed_give_the_same_trace_bytes() {
    let (_, a) = run("eps_0_1");
    let (_, b) = run("eps_0_1");
    let read = |d: &tempfile::TempDir| std::fs::read(d.path().join("trace.csv")).unwrap();
    assert!(read(&a) == read(&b), "traces differ between identical runs");
}
