//! The world's plausibility rule on commands: a forged or absurd force is never applied, in the
//! pure model and in SUMO alike, and the trace says so (rejected_implausible) on every transport.

use crate::common;

use std::path::Path;

use common::{platoon, scenario, show};
use platoon::core::CommandStatus;
use platoon::record::TraceRow;
use platoon::scenario::Scenario;
use platoon::transport::local::LocalTransport;
use platoon::transport::Transport;
use platoon::world::pure::PureWorld;
use platoon::world::sumo::SumoWorld;
use platoon::world::World;

/// Follower 3 gets a forged 1e12 N command on these steps.
const FORGED: std::ops::Range<u64> = 500..700;

/// Runs 2 s of the scenario with follower 3's commands forged and checks the rule at each step
/// for every follower: a command within its bound passes unchanged, any other is replaced by the
/// previous applied one. Returns the largest true speed of any follower.
fn run_forged(world: &mut dyn World, s: &Scenario) -> f64 {
    let mut transport = LocalTransport::new(platoon::assemble::onboard(s));
    let mut commands = vec![Vec::new()];
    let bound_n: Vec<f64> = s
        .followers
        .iter()
        .map(|f| f.params.m * s.vehicles.max_accel_mps2)
        .collect();
    let mut applied_n = vec![0.0; s.follower_count()];
    let (mut forged_rejected, mut top_mps) = (0, 0.0f64);
    for k in 0..=2000u64 {
        world.observe().unwrap();
        let obs = &world.observations()[0];
        assert!(!obs.finished, "stopped at step {k}: {:?}", obs.events);
        let followers = &obs.truth.vehicles[1..];
        top_mps = followers
            .iter()
            .map(|v| v.speed_mps)
            .fold(top_mps, f64::max);
        transport.exchange(&obs.sensed, &mut commands[0]).unwrap();
        if FORGED.contains(&k) {
            commands[0][2].force_n = 1e12;
        }
        let sent = commands[0].clone();
        world.apply(&mut commands).unwrap();
        for (i, (c, was)) in commands[0].iter().zip(&sent).enumerate() {
            if was.force_n.abs() <= bound_n[i] {
                assert_eq!(c, was, "step {k}: follower {}'s command was changed", i + 1);
            } else {
                assert_eq!((c.seq, c.status), (k, CommandStatus::RejectedImplausible));
                assert_eq!(
                    c.force_n, applied_n[i],
                    "step {k}: not the previous applied force"
                );
                forged_rejected += usize::from(i == 2 && FORGED.contains(&k));
            }
            applied_n[i] = c.force_n;
        }
    }
    assert_eq!(forged_rejected as u64, FORGED.end - FORGED.start);
    top_mps
}

#[test]
fn a_forged_force_is_never_applied_in_the_pure_world() {
    let s = Scenario::load(&scenario("paper_straight/eps_0_1.toml")).unwrap();
    let mut world = PureWorld::new(std::slice::from_ref(&s)).unwrap();
    let top = run_forged(&mut world, &s);
    // The leader cruises at 10 m/s for the first 6 s; 1e12 N for 0.2 s would have meant km/s.
    assert!(top < 15.0, "a follower reached {top} m/s");
}

#[test]
fn a_forged_force_is_never_applied_in_sumo() {
    let s = Scenario::load(&scenario("paper_straight/eps_0_1.toml")).unwrap();
    let mut world = SumoWorld::new(std::slice::from_ref(&s)).unwrap();
    let top = run_forged(&mut world, &s);
    world.close();
    assert!(top < 15.0, "a follower reached {top} m/s");
}

/// A 2 s copy of the eps = 0.1 scenario whose bound its own start-up commands exceed.
fn tight_bound(dir: &Path) -> std::path::PathBuf {
    let src = scenario("paper_straight");
    for entry in std::fs::read_dir(&src).unwrap() {
        let p = entry.unwrap().path();
        std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
    }
    let file = dir.join("tight.toml");
    let text = std::fs::read_to_string(dir.join("eps_0_1.toml")).unwrap();
    let text = crate::common::cut_to(&text, 2.0).replacen(
        "[vehicles]",
        "[vehicles]\nmax_accel_mps2 = 300.0",
        1,
    );
    std::fs::write(&file, text).unwrap();
    file
}

fn rows(dir: &Path) -> Vec<TraceRow> {
    let mut r = csv::Reader::from_path(dir.join("trace.csv")).unwrap();
    r.deserialize().map(|row| row.unwrap()).collect()
}

/// Every applied force is within its follower's bound, and some were rejected.
fn assert_bounded(s: &Scenario, rows: &[TraceRow]) {
    let mut rejected = 0;
    for r in rows.iter().filter(|r| r.vehicle > 0) {
        let m = s.followers[r.vehicle as usize - 1].params.m;
        let f = r.force_n.unwrap();
        assert!(f.abs() <= m * 300.0, "{r:?}");
        rejected += usize::from(r.command_status == Some(CommandStatus::RejectedImplausible));
    }
    assert!(rejected > 0, "no command was rejected");
}

#[test]
fn commands_beyond_the_scenario_bound_are_rejected_alike_on_every_transport() {
    let dir = tempfile::tempdir().unwrap();
    let file = tight_bound(dir.path());
    let s = Scenario::load(&file).unwrap();
    let mut traces = Vec::new();
    for (verb, transport) in [("sim", "local"), ("sim", "zenoh"), ("run", "local")] {
        let out_dir = dir.path().join(format!("{verb}_{transport}"));
        let out = platoon(&[
            verb,
            file.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
            "--no-plots",
            "--quiet",
            "--no-check",
            "--transport",
            transport,
        ]);
        assert!(out.status.code().is_some(), "{}", show(&out));
        let text = std::fs::read_to_string(out_dir.join("trace.csv")).unwrap();
        assert!(text.contains(",rejected_implausible"), "{verb} {transport}");
        assert_bounded(&s, &rows(&out_dir));
        traces.push(text);
    }
    assert!(traces[0] == traces[1], "local and zenoh traces differ");
}
