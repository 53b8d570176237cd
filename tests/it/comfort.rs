//! Comfort and actuator figures through the real binary: summary.json's figures agree with a
//! recomputation from trace.csv, the paper's law on the real car's noisy sensors is seen on its
//! force limits while Ploeg is not, and `[[comfort]]` envelope rules hold or fail accordingly.

use crate::common;

use std::path::Path;

use common::{expect_bad_input, platoon, scenario, show, summary};
use platoon::record::TraceRow;

const REAL_CAR: &str = "real_car/delay_050ms.toml";

fn sim(law: &str, out: &Path) {
    let o = platoon(&[
        "sim",
        scenario(REAL_CAR).to_str().unwrap(),
        "--law",
        law,
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
        "--quiet",
        "--no-check",
    ]);
    // The run completes; its objectives may fail (exit 1), which is not what is tested here.
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", show(&o));
}

/// (RMS jerk, force reversals per s, share on the limits [-braking, traction]) of follower `i`
/// after `from_s`, from trace.csv's rows.
fn from_trace(dir: &Path, i: u32, from_s: f64, limits_n: [f64; 2]) -> (f64, f64, f64) {
    let mut r = csv::Reader::from_path(dir.join("trace.csv")).unwrap();
    let rows: Vec<TraceRow> = r
        .deserialize::<TraceRow>()
        .map(|x| x.unwrap())
        .filter(|x| x.vehicle == i && x.time_s >= from_s - 1e-9 && x.force_n.is_some())
        .collect();
    let jerks: Vec<f64> = rows
        .windows(2)
        .map(|w| (w[1].accel_mps2 - w[0].accel_mps2) / (w[1].time_s - w[0].time_s))
        .collect();
    let rms = (jerks.iter().map(|j| j * j).sum::<f64>() / jerks.len() as f64).sqrt();
    let forces: Vec<f64> = rows.iter().filter_map(|x| x.force_n).collect();
    let nonzero: Vec<f64> = forces.iter().copied().filter(|u| *u != 0.0).collect();
    let flips = nonzero
        .windows(2)
        .filter(|w| w[0].signum() != w[1].signum())
        .count();
    let span = rows.last().unwrap().time_s - rows[0].time_s;
    let on = forces
        .iter()
        .filter(|u| **u >= limits_n[1] - 1.0 || **u <= -limits_n[0] + 1.0)
        .count();
    (rms, flips as f64 / span, on as f64 / forces.len() as f64)
}

#[test]
fn the_paper_law_on_noisy_sensors_sits_on_its_limits_and_ploeg_does_not() {
    let dir = tempfile::tempdir().unwrap();
    let (aware, ploeg) = (dir.path().join("aware"), dir.path().join("ploeg"));
    sim("et_eso_dsc_aware", &aware);
    sim("ploeg", &ploeg);
    let s = summary(&aware);
    for f in &s.followers {
        let limits = f.law_force_limits.expect("the aware law limits its force");
        let want = [limits.max_braking_n, limits.max_traction_n];
        let (rms, flips, on) =
            from_trace(&aware, f.vehicle.expect("a follower"), s.transient_s, want);
        let c = &f.comfort;
        assert!((c.rms_jerk_mps3.unwrap() - rms).abs() < 1e-9 * rms.max(1.0));
        assert!((c.force_reversals_per_s.unwrap() - flips).abs() < 1e-9 * flips.max(1.0));
        assert!((c.on_law_limits_share.unwrap() - on).abs() < 1e-12);
        // The chattering the figures exist to show: on the limits, reversing many times a second.
        assert!(
            on > 0.5 && flips > 50.0,
            "follower {}: {on} {flips}",
            f.vehicle.expect("a follower")
        );
    }
    let p = summary(&ploeg);
    for f in &p.followers {
        let c = &f.comfort;
        assert_eq!(
            c.on_law_limits_share, None,
            "Ploeg has no force limits of its own"
        );
        assert!(c.force_reversals_per_s.unwrap() < 5.0, "{c:?}");
        assert!(c.rms_jerk_mps3.unwrap() < 2.5, "{c:?}");
        assert_eq!(c.on_actuator_limits_share.map(|x| x < 0.01), Some(true));
    }
    let o = &p.overall.comfort;
    let worst = p.followers.iter().map(|f| f.comfort.rms_jerk_mps3.unwrap());
    assert_eq!(o.rms_jerk_mps3, worst.reduce(f64::max));

    // A [[comfort]] rule holds on Ploeg and fails on the chattering law.
    let env = dir.path().join("comfort.envelope.toml");
    std::fs::write(
        &env,
        "[[comfort]]\nmax_on_law_limits_share = 0.02\nmax_force_reversals_per_s = 5.0\nmax_rms_jerk_mps3 = 2.5\n",
    )
    .unwrap();
    let check = |run: &Path| {
        platoon(&[
            "check",
            run.to_str().unwrap(),
            "--envelope",
            env.to_str().unwrap(),
        ])
    };
    let held = check(&ploeg);
    assert_eq!(held.status.code(), Some(0), "{}", show(&held));
    let failed = check(&aware);
    assert_eq!(failed.status.code(), Some(1), "{}", show(&failed));
    let text = String::from_utf8_lossy(&failed.stdout);
    assert!(
        text.contains("on law limits") && text.contains("comfort[1]"),
        "{text}"
    );

    std::fs::write(&env, "[[comfort]]\nwindow_s = [2.0, 4.0]\n").unwrap();
    expect_bad_input(&check(&ploeg), &["comfort[1]", "states no bound"]);
}
