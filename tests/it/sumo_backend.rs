//! The SUMO backend through embedded libsumo: envelope, agreement with the pure model, the network
//! scenario and clear errors for broken SUMO inputs. Each run is its own process (libsumo allows
//! one simulation per process).

use crate::common;

use std::collections::HashMap;
use std::path::Path;

use common::{platoon, run_to, scenario, show, spacing_errors, summary};
use platoon::world::{VehicleRef, WorldEvent};

#[test]
fn paper_straight_in_sumo_holds_the_paper_envelope_and_matches_the_pure_model() {
    let sumo = tempfile::tempdir().unwrap();
    let pure = tempfile::tempdir().unwrap();
    let s = scenario("paper_straight/eps_0_1.toml");
    let out = run_to("run", &s, sumo.path());
    assert!(out.status.success(), "{}", show(&out));
    let r = summary(sumo.path());
    assert_eq!(r.backend, "sumo");
    assert!(
        r.completed && r.delta_held && r.eps_held_on_settle_window,
        "{r:?}"
    );
    assert!(r.collisions.is_empty() && r.teleports.is_empty());

    let out = run_to("sim", &s, pure.path());
    assert!(out.status.success(), "{}", show(&out));
    let pure_e: HashMap<(u64, u32), f64> = spacing_errors(pure.path())
        .into_iter()
        .map(|(k, v, e)| ((k, v), e))
        .collect();
    let sumo_e = spacing_errors(sumo.path());
    assert_eq!(sumo_e.len(), pure_e.len());
    let worst = sumo_e
        .iter()
        .map(|(k, v, e)| (e - pure_e[&(*k, *v)]).abs())
        .fold(0.0, f64::max);
    assert!(
        worst <= 0.02,
        "SUMO and pure-model spacing errors differ by {worst} m"
    );
}

#[test]
fn network_scenario_runs_over_curves_and_junction_without_collision() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_to(
        "run",
        &scenario("city_network/city_network.toml"),
        dir.path(),
    );
    assert!(out.status.success(), "{}", show(&out));
    let r = summary(dir.path());
    assert!(r.completed, "{r:?}");
    assert!(r.collisions.is_empty(), "{:?}", r.collisions);
    assert!(r.teleports.is_empty(), "{:?}", r.teleports);
    assert!(r.overall.min_gap_m > 0.0);
    // The leader drives past the junction J2 (edge e2 ends about 1.14 km along the route).
    let mut rows = csv::Reader::from_path(dir.path().join("trace.csv")).unwrap();
    let position = rows
        .deserialize::<platoon::record::TraceRow>()
        .map(|r| r.unwrap())
        .filter(|r| r.vehicle == 0)
        .last()
        .unwrap()
        .position_m;
    assert!(position > 1200.0, "leader only reached {position} m");
}

/// A scenario folder copied whole into a temp dir, to be edited.
fn copy_folder(folder: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for entry in std::fs::read_dir(scenario(folder)).unwrap() {
        let p = entry.unwrap().path();
        std::fs::copy(&p, dir.path().join(p.file_name().unwrap())).unwrap();
    }
    dir
}

/// `platoon run` in SUMO with the controllers in process, no figures and no envelope check.
fn run_local(scenario: &Path, out: &Path) -> std::process::Output {
    platoon(&[
        "run",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
        "--quiet",
        "--no-check",
        "--transport",
        "local",
    ])
}

/// Copies a scenario folder to a temp dir, lets `edit` break it, runs it and expects exit 2.
fn broken(folder: &str, file: &str, edit: impl Fn(&Path), expect: &[&str]) {
    let dir = copy_folder(folder);
    edit(dir.path());
    let out_dir = dir.path().join("out");
    let out = platoon(&[
        "run",
        dir.path().join(file).to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", show(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    for e in expect {
        assert!(err.contains(e), "message lacks {e:?}: {err}");
    }
    assert!(!out_dir.exists(), "output written despite bad input");
}

#[test]
fn malformed_sumocfg_is_a_clear_error() {
    broken(
        "paper_straight",
        "eps_0_1.toml",
        |d| std::fs::write(d.join("paper_straight.sumocfg"), "<configuration><input>").unwrap(),
        &["paper_straight.sumocfg", "malformed"],
    );
}

#[test]
fn missing_network_is_a_clear_error() {
    broken(
        "paper_straight",
        "eps_0_1.toml",
        |d| std::fs::remove_file(d.join("paper_straight.net.xml")).unwrap(),
        &["net-file", "paper_straight.net.xml", "not found"],
    );
}

#[test]
fn an_unknown_cc_vehicle_type_names_its_key() {
    broken(
        "comparison",
        "mixed.toml",
        |d| {
            let f = d.join("mixed.toml");
            let t = std::fs::read_to_string(&f).unwrap();
            std::fs::write(
                f,
                t.replace(
                    "cc_vehicle_type = \"cc_car\"",
                    "cc_vehicle_type = \"cc_cat\"",
                ),
            )
            .unwrap();
        },
        &[
            "mixed.toml",
            "sumo.cc_vehicle_type",
            "no vType \"cc_cat\"",
            "cc_car",
        ],
    );
}

#[test]
fn a_cc_vtype_whose_lambda_differs_from_acc_lambda_is_refused() {
    broken(
        "comparison",
        "mixed.toml",
        |d| {
            let f = d.join("comparison.rou.xml");
            let t = std::fs::read_to_string(&f).unwrap();
            std::fs::write(f, t.replace("lambda=\"0.1\"", "lambda=\"0.3\"")).unwrap();
            let f = d.join("mixed.toml");
            let t = std::fs::read_to_string(&f).unwrap();
            let t = t.replace(
                "model = \"ploeg\", time_gap_s = 0.5, kp = 0.2, kd = 0.7",
                "model = \"acc\", time_gap_s = 1.2, lambda_per_s = 0.1",
            );
            std::fs::write(f, t).unwrap();
        },
        &[
            "controller_override[3].law",
            "lambda_per_s",
            "vType 'cc_car'",
        ],
    );
}

#[test]
fn vehicles_that_do_not_fit_on_the_road_are_a_clear_error() {
    broken(
        "paper_straight",
        "eps_0_1.toml",
        |d| {
            let f = d.join("eps_0_1.toml");
            let t = std::fs::read_to_string(&f).unwrap();
            std::fs::write(
                f,
                t.replace("position_offset_m = 20.0", "position_offset_m = 4950.0"),
            )
            .unwrap();
        },
        &[
            "eps_0_1.toml",
            "platoon.initial_position_m",
            "does not fit",
            "sumo.position_offset_m = 4950",
            "lane length 5000 m",
        ],
    );
}

/// Replaces `from` by `to` in the copied folder's `file`, which must contain it.
fn edit(dir: &Path, file: &str, from: &str, to: &str) {
    let f = dir.join(file);
    let t = std::fs::read_to_string(&f).unwrap();
    assert!(t.contains(from), "{file} lacks {from:?}");
    std::fs::write(f, t.replacen(from, to, 1)).unwrap();
}

#[test]
fn a_vehicle_length_that_differs_from_the_vtype_is_refused_before_the_run() {
    broken(
        "paper_straight",
        "eps_0_1.toml",
        |d| {
            edit(
                d,
                "eps_0_1.toml",
                "vehicle_length_m = 4.0",
                "vehicle_length_m = 5.0",
            )
        },
        &[
            "eps_0_1.toml",
            "platoon.vehicle_length_m: is 5 m",
            "vType \"platoon_car\"",
            "paper_straight.rou.xml",
            "is 4 m long",
        ],
    );
}

#[test]
fn a_sumo_leader_whose_vtype_length_differs_is_refused_before_the_run() {
    broken(
        "city_network",
        "city_network.toml",
        |d| {
            edit(
                d,
                "city_network.rou.xml",
                r#"<vType id="leader_car" vClass="passenger" length="4.0""#,
                r#"<vType id="leader_car" vClass="passenger" length="4.5""#,
            )
        },
        &[
            "platoon.vehicle_length_m",
            "vType \"leader_car\"",
            "leader.vehicle_id",
            "is 4.5 m long",
        ],
    );
}

#[test]
fn a_cc_vtype_with_another_length_or_a_min_gap_is_refused_before_the_run() {
    let cc = r#"<vType id="cc_car" vClass="passenger" length="4.0" minGap="0.0""#;
    broken(
        "comparison",
        "mixed.toml",
        |d| edit(d, "comparison.rou.xml", cc, &cc.replace("4.0", "4.2")),
        &[
            "platoon.vehicle_length_m",
            "vType \"cc_car\"",
            "sumo.cc_vehicle_type",
            "is 4.2 m long",
        ],
    );
    broken(
        "comparison",
        "mixed.toml",
        |d| edit(d, "comparison.rou.xml", cc, &cc.replace("0.0", "1.0")),
        &["sumo.cc_vehicle_type", "vType \"cc_car\"", "minGap 1 m"],
    );
}

#[test]
fn an_unknown_route_names_sumo_route_and_the_known_routes() {
    broken(
        "paper_straight",
        "eps_0_1.toml",
        |d| {
            edit(
                d,
                "eps_0_1.toml",
                "route = \"platoon_route\"",
                "route = \"r9\"",
            )
        },
        &[
            "eps_0_1.toml",
            "sumo.route",
            "no route \"r9\"",
            "\"platoon_route\"",
        ],
    );
}

#[test]
fn an_unknown_vehicle_type_names_sumo_vehicle_type_and_the_known_types() {
    broken(
        "paper_straight",
        "eps_0_1.toml",
        |d| {
            edit(
                d,
                "eps_0_1.toml",
                "vehicle_type = \"platoon_car\"",
                "vehicle_type = \"truck\"",
            )
        },
        &[
            "eps_0_1.toml",
            "sumo.vehicle_type",
            "no vType \"truck\"",
            "\"platoon_car\"",
        ],
    );
}

#[test]
fn a_missing_lane_names_sumo_lane_and_the_lanes_there_are() {
    broken(
        "paper_straight",
        "eps_0_1.toml",
        |d| edit(d, "eps_0_1.toml", "\nlane = 0", "\nlane = 2"),
        &[
            "eps_0_1.toml",
            "sumo.lane",
            "lane 2 does not exist",
            "has 1 lane(s)",
        ],
    );
}

#[test]
fn missing_venv_names_the_command_that_fixes_it() {
    let empty = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args([
            "run",
            scenario("paper_straight/eps_0_1.toml").to_str().unwrap(),
            "--quiet",
        ])
        .env("PLATOON_HOME", empty.path())
        .output()
        .unwrap();
    assert!(!out.status.success(), "{}", show(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("venv") && err.contains("make venv"), "{err}");
}

#[test]
fn collisions_in_sumo_are_recorded_and_fail_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_local(&scenario("paper_straight/linear.toml"), dir.path());
    assert_eq!(out.status.code(), Some(1), "{}", show(&out));
    let r = summary(dir.path());
    assert!(!r.ok && !r.completed);
    assert!(
        r.collisions.iter().any(|c| matches!(
            (&c.event, c.event.follower()),
            (WorldEvent::Collision { victim: VehicleRef::Platoon(v), .. }, Some(f)) if f == v + 1
        )),
        "{:?}",
        r.collisions
    );
    assert!(
        r.other_events.iter().any(
            |e| matches!(&e.event, WorldEvent::Aborted { reason } if reason.contains("backwards"))
        ),
        "{:?}",
        r.other_events
    );
    // Every step that ran is in the trace: a whole number of 9-vehicle steps.
    let trace = platoon::record::Trace::from_csv(&dir.path().join("trace.csv")).unwrap();
    assert_eq!(trace.steps, r.steps_recorded);
}

#[test]
fn ctrl_c_closes_sumo_and_keeps_a_complete_trace() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args([
            "run",
            scenario("city_network/city_network.toml").to_str().unwrap(),
            "--out",
        ])
        .arg(dir.path())
        .args([
            "--no-plots",
            "--quiet",
            "--no-check",
            "--transport",
            "local",
        ])
        .spawn()
        .unwrap();
    let trace_path = dir.path().join("trace.csv");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while std::fs::metadata(&trace_path).map_or(0, |m| m.len()) < 1_000_000 {
        assert!(std::time::Instant::now() < deadline, "run did not start");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let pid = child.id().to_string();
    assert!(std::process::Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap()
        .success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(1), "an interrupted run is not ok");
    let r = summary(dir.path());
    assert!(r.interrupted && !r.completed, "{r:?}");
    let trace = platoon::record::Trace::from_csv(&trace_path).unwrap();
    assert_eq!(trace.steps, r.steps_recorded);
    assert!(trace.steps > 100 && trace.steps < 100_001);
}

#[test]
fn a_leader_that_arrives_ends_the_run_cleanly_with_a_complete_trace() {
    let dir = copy_folder("city_network");
    // The leader's route ends with the first edge: it arrives after about 25 s of a 100 s run.
    let routes = dir.path().join("city_network.rou.xml");
    let text = std::fs::read_to_string(&routes).unwrap();
    let short = text.replace(
        r#"<route id="platoon_route" edges="e0 e1 e2 e3 e4"/>"#,
        r#"<route id="platoon_route" edges="e0"/>"#,
    );
    assert_ne!(text, short, "fixture route not found");
    std::fs::write(&routes, short).unwrap();
    let out_dir = dir.path().join("out");
    let out = run_local(&dir.path().join("city_network.toml"), &out_dir);
    assert_eq!(out.status.code(), Some(1), "{}", show(&out));
    let r = summary(&out_dir);
    assert!(!r.completed && !r.ok);
    assert!(
        r.other_events.iter().any(|e| e.event
            == WorldEvent::Arrived {
                vehicle: VehicleRef::Platoon(0)
            }),
        "{:?}",
        r.other_events
    );
    let trace = platoon::record::Trace::from_csv(&out_dir.join("trace.csv")).unwrap();
    assert_eq!(trace.steps, r.steps_recorded);
    assert!(trace.steps > 10_000, "stopped after {} steps", trace.steps);
}

/// The HWFET's (time, speed) in s and m/s, from the shipped CSV.
fn hwfet() -> (Vec<f64>, Vec<f64>) {
    let mut r = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(scenario("drive_cycles/hwfet.csv"))
        .unwrap();
    r.records()
        .map(|row| {
            let row = row.unwrap();
            let x = |i: usize| row[i].parse::<f64>().unwrap();
            (x(0), x(1) * 0.44704)
        })
        .unzip()
}

/// Checks a recorded-leader run against the HWFET from 42 s: the leader's speed is the
/// recording's PCHIP within 1e-6 m/s at every step, and the summary's largest leader
/// acceleration and jerk are the trace's.
fn check_follows_hwfet(dir: &Path, steps: u64) {
    let r = summary(dir);
    assert!(r.completed && r.ok, "{r:?}");
    assert_eq!(r.steps_recorded, steps + 1);
    let (t, v) = hwfet();
    let profile = platoon::core::leader::SpeedProfile::pchip(t, v);
    let mut rows = csv::Reader::from_path(dir.join("trace.csv")).unwrap();
    let (mut worst, mut max_a, mut max_j) = (0.0f64, 0.0f64, 0.0f64);
    let mut last: Option<(f64, f64)> = None;
    for row in rows.deserialize::<platoon::record::TraceRow>() {
        let row = row.unwrap();
        if row.vehicle != 0 {
            continue;
        }
        worst = worst.max((row.speed_mps - profile.speed(42.0 + row.time_s)).abs());
        max_a = max_a.max(row.accel_mps2.abs());
        if let Some((t0, a0)) = last {
            max_j = max_j.max(((row.accel_mps2 - a0) / (row.time_s - t0)).abs());
        }
        last = Some((row.time_s, row.accel_mps2));
    }
    assert!(worst < 1e-6, "the leader is {worst} m/s off the recording");
    let l = r.leader;
    assert_eq!(l.max_abs_accel_mps2, Some(max_a));
    let j = l.max_abs_jerk_mps3.unwrap();
    assert!((j - max_j).abs() < 1e-9 * max_j, "{j} vs {max_j}");
    // The HWFET's steepest 1 s step is 3.3 mph (1.48 m/s^2); PCHIP peaks a little above.
    assert!(
        (1.3..2.0).contains(&max_a) && (0.5..5.0).contains(&j),
        "{l:?}"
    );
}

#[test]
fn a_recorded_leader_drives_the_hwfet_in_the_pure_model() {
    let out_dir = tempfile::tempdir().unwrap();
    let out = run_to("sim", &scenario("drive_cycles/hwfet.toml"), out_dir.path());
    assert!(out.status.success(), "{}", show(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("leader: max|a| = 1.63"), "{text}");
    check_follows_hwfet(out_dir.path(), 72_300);
}

#[test]
fn a_recorded_leader_drives_a_section_of_the_hwfet_in_sumo() {
    // 100 s of the cycle, from 42 s, to keep the test short.
    let dir = copy_folder("drive_cycles");
    edit(
        dir.path(),
        "hwfet.toml",
        "duration_s = 723.0",
        "duration_s = 100.0",
    );
    edit(dir.path(), "hwfet.toml", "[718.0, 723.0]", "[95.0, 100.0]");
    edit(dir.path(), "hwfet.toml", "[[0.0, 723.0]]", "[[0.0, 100.0]]");
    let out_dir = tempfile::tempdir().unwrap();
    let out = run_local(&dir.path().join("hwfet.toml"), out_dir.path());
    assert!(out.status.success(), "{}", show(&out));
    assert_eq!(summary(out_dir.path()).backend, "sumo");
    check_follows_hwfet(out_dir.path(), 10_000);
}
