//! Property tests: bounded random and non-finite inputs never panic and never give a non-finite force.

use platoon::core::{AnyController, Controller, Inbox, Measurement, V2v};
use platoon::scenario::Scenario;
use proptest::prelude::*;

fn scenario(rel: &str) -> Scenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("sumo_scenarios")
        .join(rel);
    Scenario::load(&path).unwrap()
}

/// Follower 2's controller under every law the comparison scenario names that runs in Rust, and
/// the paper's gain sets.
fn every_law() -> Vec<(String, AnyController)> {
    let cmp = scenario("comparison/paper.toml");
    let mut all: Vec<(String, AnyController)> = cmp
        .sections
        .comparison
        .as_ref()
        .unwrap()
        .laws
        .iter()
        .filter(|(_, law)| !law.in_world())
        .map(|(name, law)| {
            (
                name.clone(),
                platoon::assemble::controllers(&cmp.with_law(*law).unwrap())
                    .swap_remove(1)
                    .unwrap(),
            )
        })
        .collect();
    for name in ["eps_0_01.toml", "linear.toml"] {
        let c = platoon::assemble::controllers(&scenario(&format!("paper_straight/{name}")))
            .swap_remove(1)
            .unwrap();
        all.push((name.into(), c));
    }
    all
}

fn broadcast(seq: u64, x: f64) -> V2v {
    V2v {
        vehicle: 1,
        seq,
        speed_mps: x,
        accel_mps2: x,
        desired_accel_mps2: x,
    }
}

fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -100.0..100.0f64,
        1 => prop::num::f64::ANY,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(-1e300),
    ]
}

fn measurement() -> impl Strategy<Value = Measurement> {
    (value(), value(), value(), value(), value()).prop_map(|(t, v, a, vp, gap)| Measurement {
        seq: 0,
        time_s: t,
        speed_mps: v,
        accel_mps2: a,
        preceding_speed_mps: vp,
        gap_m: gap,
        missing: platoon::core::Missing::NONE,
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn commands_stay_finite(inputs in prop::collection::vec((measurement(), value()), 1..60)) {
        for (name, mut c) in every_law() {
            for (k, (mut m, x)) in inputs.iter().copied().enumerate() {
                m.seq = k as u64;
                let held = k.checked_sub(1).map(|p| broadcast(p as u64, x));
                let cmd = c.step(&m, &Inbox { predecessor: held, leader: held });
                prop_assert!(cmd.force_n.is_finite(), "{name}: u = {} at {m:?}", cmd.force_n);
                prop_assert!(cmd.desired_accel_mps2.is_finite(), "{name}: a_des at {m:?}");
                prop_assert_eq!(cmd.seq, m.seq);
                if !m.is_finite() || !x.is_finite() && c.v2v_use() != platoon::core::V2vUse::None {
                    prop_assert_ne!(cmd.status, platoon::core::CommandStatus::Ok, "{}", name);
                }
            }
        }
    }
}
