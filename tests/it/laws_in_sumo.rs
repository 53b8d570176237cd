//! The comparison laws in SUMO: our ACC, PATH CACC and Ploeg against SUMO's own CC model (Plexe's
//! implementation), and a mixed platoon whose trace is the same bytes on every transport.
//! Real SUMO (libsumo) and real Zenoh sessions; each run is its own process.

use crate::zenoh_support;

use std::collections::HashMap;
use std::path::Path;
use std::time::Duration;

use platoon::record::TraceRow;
use zenoh_support::{endpoint, finish, root, run, spawn};

const LIMIT: Duration = Duration::from_secs(120);

/// Every follower row of a run's trace, by (step, vehicle).
fn rows(dir: &Path) -> HashMap<(u64, u32), TraceRow> {
    let mut r = csv::Reader::from_path(dir.join("trace.csv")).expect("trace.csv");
    r.deserialize::<TraceRow>()
        .map(|row| row.expect("row"))
        .filter(|row| row.vehicle > 0)
        .map(|row| ((row.step, row.vehicle), row))
        .collect()
}

fn run_law(scenario: &str, law: &str, out: &Path) {
    let s = root().join(scenario);
    let done = run(
        &[
            "run",
            s.to_str().unwrap(),
            "--law",
            law,
            "--transport",
            "local",
            "--out",
            out.to_str().unwrap(),
            "--no-plots",
            "--quiet",
            "--no-check",
        ],
        LIMIT,
    );
    assert_eq!(done.status.code(), Some(0), "{law}: {}", done.stderr);
}

/// The same law, once as our Rust law on our plant (configured as SUMO's first-order engine lag)
/// and once as SUMO's CC model: their spacing errors agree within 1 cm at every step.
///
/// Measured: 0.33 mm (ACC), 0.34 mm (PATH CACC), 0.41 mm (Ploeg), from SUMO's backward-Euler
/// engine step a += T/(tau + T) (u - a) against our plant's exact lag and SUMO's 6-digit
/// controller acceleration in the V2V data; 1 cm leaves room for neither to matter.
fn cross_check(law: &str) -> HashMap<(u64, u32), TraceRow> {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = "sumo_scenarios/cc_crosscheck/cc_crosscheck.toml";
    let (ours, theirs) = (tmp.path().join("ours"), tmp.path().join("sumo"));
    run_law(scenario, law, &ours);
    run_law(scenario, &format!("sumo_cc_{law}"), &theirs);
    let (a, b) = (rows(&ours), rows(&theirs));
    assert_eq!(a.len(), b.len(), "both runs record every step");
    assert_eq!(a.len(), 20_001 * 4);
    let (worst, at) = max_difference(&a, &b);
    println!("{law}: max |e - e_sumo_cc| = {worst:.3e} m at (step, follower) {at:?}");
    assert!(
        worst <= 0.01,
        "{law}: spacing errors differ by {worst} m at (step, follower) {at:?}"
    );
    // The law does work: errors of a metre or more, so 1 cm is a tight agreement.
    let largest = a
        .values()
        .map(|r| r.spacing_error_m.unwrap().abs())
        .fold(0.0, f64::max);
    assert!(largest > 1.0, "{law}: the largest |e| is only {largest} m");
    let laws: Vec<_> = b.values().filter_map(|r| r.law).collect();
    assert!(laws.iter().all(|l| l.as_str() == "sumo_cc"));
    b
}

/// The largest |difference| of two runs' spacing errors, m, and where it is.
fn max_difference(
    a: &HashMap<(u64, u32), TraceRow>,
    b: &HashMap<(u64, u32), TraceRow>,
) -> (f64, (u64, u32)) {
    let mut worst = (0.0f64, (0, 0));
    for (k, r) in a {
        let (e, e_b) = (r.spacing_error_m.unwrap(), b[k].spacing_error_m.unwrap());
        if (e - e_b).abs() > worst.0 {
            worst = ((e - e_b).abs(), *k);
        }
    }
    worst
}

/// With plexe-pyapi's ccca = 0 (`v2v_accel = "measured"`), ours still agree with SUMO's within
/// 1 cm, and SUMO's run moves away from its ccca = 1 run by more than `moved_m`: the key reaches SUMO.
///
/// Measured: 0.50 mm (PATH CACC), 0.71 mm (Ploeg); SUMO's runs move by 0.63 m and 0.90 m.
fn cross_check_measured(law: &str, moved_m: f64) {
    let measured = cross_check(&format!("{law}_measured"));
    let tmp = tempfile::tempdir().unwrap();
    let scenario = "sumo_scenarios/cc_crosscheck/cc_crosscheck.toml";
    run_law(scenario, &format!("sumo_cc_{law}"), tmp.path());
    let desired = rows(tmp.path());
    let (moved, at) = max_difference(&measured, &desired);
    println!("{law}: SUMO's ccca = 0 run differs from its ccca = 1 run by {moved:.3e} m at {at:?}");
    assert!(
        moved > moved_m,
        "{law}: ccca = 0 and 1 differ by only {moved} m"
    );
}

#[test]
fn acc_agrees_with_sumo_cc_within_1_cm() {
    cross_check("acc");
}

#[test]
fn path_cacc_agrees_with_sumo_cc_within_1_cm() {
    cross_check("path_cacc");
}

#[test]
fn ploeg_agrees_with_sumo_cc_within_1_cm() {
    cross_check("ploeg");
}

#[test]
fn path_cacc_measured_agrees_with_sumo_cc_within_1_cm() {
    cross_check_measured("path_cacc", 0.1);
}

#[test]
fn ploeg_measured_agrees_with_sumo_cc_within_1_cm() {
    cross_check_measured("ploeg", 0.1);
}

fn trace_bytes(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join("trace.csv")).expect("trace.csv")
}

/// A platoon of five laws (follower 5 driven by SUMO's CC model, whose broadcast the bridge sends
/// on its behalf to follower 6's process), run with the controllers in process, over in-process
/// Zenoh, and in two controller processes: one trace, byte for byte.
#[test]
fn mixed_platoon_in_sumo_is_byte_identical_on_every_transport() {
    let tmp = tempfile::tempdir().unwrap();
    let s = root().join("sumo_scenarios/comparison/mixed.toml");
    let s = s.to_str().unwrap();
    let out = |d: &str| tmp.path().join(d).to_str().unwrap().to_string();
    let common = ["--no-plots", "--quiet", "--no-check"];
    for (dir, transport) in [("local", "local"), ("inproc", "zenoh")] {
        let (o, name) = (out(dir), format!("mixed_{dir}"));
        let args = [
            &["run", s, "--out", &o, "--transport", transport][..],
            &["--platoon", &name],
            &common,
        ]
        .concat();
        let done = run(&args, LIMIT);
        assert_eq!(done.status.code(), Some(0), "{transport}: {}", done.stderr);
    }
    let ep = endpoint();
    let o = out("procs");
    let named = ["--platoon", "mixed_procs", "--startup-timeout-s", "30"];
    let bridge = spawn(
        &[
            &["bridge", s, "--out", &o, "--listen", &ep][..],
            &named,
            &common,
        ]
        .concat(),
    );
    // Follower 5 is SUMO's: no process hosts it.
    let c1 = spawn(
        &[
            &["control", s, "--connect", &ep, "--vehicles", "1,2,3"][..],
            &named,
        ]
        .concat(),
    );
    let c2 = spawn(
        &[
            &["control", s, "--connect", &ep, "--vehicles", "4,6,7"][..],
            &named,
        ]
        .concat(),
    );
    let b = finish(bridge, LIMIT, "bridge");
    let r1 = finish(c1, LIMIT, "control 1-3");
    let r2 = finish(c2, LIMIT, "control 4,6,7");
    assert_eq!(b.status.code(), Some(0), "bridge: {}", b.stderr);
    assert!(r1.status.success(), "control 1-3: {}", r1.stderr);
    assert!(r2.status.success(), "control 4,6,7: {}", r2.stderr);

    let reference = trace_bytes(&tmp.path().join("local"));
    let rows = rows(&tmp.path().join("local"));
    assert_eq!(rows.len(), 20_001 * 7);
    let kinds: std::collections::HashSet<_> = rows.values().filter_map(|r| r.law).collect();
    assert_eq!(kinds.len(), 5, "{kinds:?}");
    assert!(
        reference == trace_bytes(&tmp.path().join("inproc")),
        "in-process Zenoh trace differs from the local one"
    );
    assert!(
        reference == trace_bytes(&tmp.path().join("procs")),
        "three-process Zenoh trace differs from the local one"
    );
}

#[test]
fn hosting_a_sumo_cc_follower_is_refused_by_name() {
    let s = root().join("sumo_scenarios/comparison/mixed.toml");
    let done = run(
        &["control", s.to_str().unwrap(), "--vehicles", "4,5"],
        LIMIT,
    );
    assert_eq!(done.status.code(), Some(2), "{}", done.stderr);
    assert!(
        done.stderr.contains("--vehicles") && done.stderr.contains("follower 5's law is sumo_cc"),
        "{}",
        done.stderr
    );
}
