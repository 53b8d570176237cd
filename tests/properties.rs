//! Property tests: bounded random and non-finite inputs never panic and never give a non-finite force.

use platoon::core::{Controller, Measurement, V2v};
use platoon::scenario::Scenario;
use proptest::prelude::*;

fn controllers(name: &str) -> Vec<platoon::core::AnyController> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("sumo_scenarios/paper_straight")
        .join(name);
    Scenario::load(&path).unwrap().controllers()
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
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn forces_stay_finite(inputs in prop::collection::vec((measurement(), value()), 1..60)) {
        for name in ["eps_0_1.toml", "eps_0_01.toml", "linear.toml"] {
            let mut c = controllers(name)[0];
            for (k, (mut m, a_prev)) in inputs.iter().copied().enumerate() {
                m.seq = k as u64;
                let cmd = c.step(&m, Some(&V2v { seq: m.seq, accel_mps2: a_prev }));
                prop_assert!(cmd.force_n.is_finite(), "{name}: u = {} at {m:?}", cmd.force_n);
                prop_assert_eq!(cmd.seq, m.seq);
                if !m.is_finite() {
                    prop_assert_ne!(cmd.status, platoon::core::CommandStatus::Ok);
                }
            }
        }
    }
}
