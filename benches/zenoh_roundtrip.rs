//! Zenoh transport figures: lock-step round trip per step (p50, p99), the whole paper run over
//! Zenoh, steps per second for 8, 64 and 512 followers, and a V2V signature's cost. Prints figures; asserts nothing.
//!
//! cargo bench --bench zenoh_roundtrip

use std::path::Path;
use std::time::{Duration, Instant};

use platoon::runner::{self, RunOptions};
use platoon::scenario::Scenario;
use platoon::transport::local::LocalTransport;
use platoon::transport::zenoh::{self as zt, ZenohArgs};
use platoon::transport::Transport;
use platoon::world::pure::PureWorld;
use platoon::world::World;

const PAPER: &str = "sumo_scenarios/paper_straight/eps_0_1.toml";

fn paper() -> (std::path::PathBuf, String) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(PAPER);
    let text = std::fs::read_to_string(&path).expect("paper scenario");
    (path, text)
}

/// The paper scenario with `n` followers evenly spaced at the desired gap, run for `duration_s`.
fn variant(n: usize, duration_s: f64, name: &str) -> Scenario {
    let (path, text) = paper();
    let mut v: toml::Table = toml::from_str(&text).unwrap();
    v["name"] = toml::Value::String(name.into());
    let run = v["run"].as_table_mut().unwrap();
    run["duration_s"] = toml::Value::Float(duration_s);
    let p = v["platoon"].as_table_mut().unwrap();
    p["followers"] = toml::Value::Integer(n as i64);
    let arr = |f: &dyn Fn(usize) -> f64| {
        toml::Value::Array((0..=n).map(|i| toml::Value::Float(f(i))).collect())
    };
    p["initial_position_m"] = arr(&|i| 80.0 - 8.0 * i as f64);
    p["initial_speed_mps"] = arr(&|_| 10.0);
    p["initial_accel_mps2"] = arr(&|_| 0.0);
    let o = v["objectives"].as_table_mut().unwrap();
    o["settle_window_s"] = toml::Value::Array(vec![0.0.into(), duration_s.into()]);
    o["windows_s"] = toml::Value::Array(vec![]);
    Scenario::parse(&path, &toml::to_string(&v).unwrap()).expect("variant scenario")
}

fn pct(sorted: &[Duration], p: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i].as_secs_f64() * 1e6
}

fn args(name: &str) -> ZenohArgs {
    ZenohArgs {
        platoon: Some(name.into()),
        ..ZenohArgs::default()
    }
}

/// Steps the world with `t`, timing each exchange; returns (exchange times, wall time of the loop).
fn stepped(s: &Scenario, t: &mut dyn Transport) -> (Vec<Duration>, Duration) {
    let mut world = PureWorld::new(std::slice::from_ref(s)).unwrap();
    let mut commands = vec![Vec::new()];
    let mut times = Vec::with_capacity(s.steps as usize + 1);
    let start = Instant::now();
    for _ in 0..=s.steps {
        world.observe().unwrap();
        let t0 = Instant::now();
        t.exchange(&world.observations()[0].sensed, &mut commands[0])
            .unwrap();
        times.push(t0.elapsed());
        world.apply(&mut commands).unwrap();
    }
    let wall = start.elapsed();
    t.finish(platoon::transport::RunState::Finished);
    (times, wall)
}

fn zenoh_steps(s: &Scenario, name: &str) -> (Vec<Duration>, Duration) {
    let (mut bridge, node) = zt::spawn_in_process(std::slice::from_ref(s), &args(name))
        .unwrap()
        .remove(0);
    bridge
        .wait_for_controllers(Duration::from_secs(30))
        .unwrap();
    let r = stepped(s, &mut bridge);
    drop(bridge);
    node.expect("a node").join().unwrap().unwrap();
    r
}

fn main() {
    println!(
        "ZENOH_RUNTIME = {:?} (unset: platoon's single-worker default)",
        std::env::var("ZENOH_RUNTIME").ok()
    );

    // 1. Round trip per step, paper scenario (8 followers, 15 001 steps).
    let s = variant(8, 15.0, "bench_rt");
    let (mut times, wall) = zenoh_steps(&s, "bench_rt");
    times.sort();
    println!(
        "round trip per step, 8 followers, {} steps: p50 {:.0} us, p99 {:.0} us, max {:.0} us; loop {:.2} s",
        times.len(),
        pct(&times, 0.5),
        pct(&times, 0.99),
        pct(&times, 1.0),
        wall.as_secs_f64()
    );

    // 2. The whole paper run over Zenoh through the runner (sessions, trace, summary; no plots).
    let (path, _) = paper();
    let paper = Scenario::load(&path).unwrap();
    let tmp = std::env::temp_dir().join(format!("platoon-bench-{}", std::process::id()));
    let opts = RunOptions::into_dir(&tmp);
    let t0 = Instant::now();
    let (mut bridge, node) =
        zt::spawn_in_process(std::slice::from_ref(&paper), &args("bench_paper"))
            .unwrap()
            .remove(0);
    bridge
        .wait_for_controllers(Duration::from_secs(30))
        .unwrap();
    let mut world = PureWorld::new(std::slice::from_ref(&paper)).unwrap();
    runner::run(&paper, &mut world, &mut bridge, &opts).unwrap();
    drop(bridge);
    node.expect("a node").join().unwrap().unwrap();
    let zenoh_wall = t0.elapsed();
    let t0 = Instant::now();
    let mut world = PureWorld::new(std::slice::from_ref(&paper)).unwrap();
    let mut local = LocalTransport::new(platoon::assemble::onboard(&paper));
    runner::run(&paper, &mut world, &mut local, &opts).unwrap();
    let local_wall = t0.elapsed();
    let _ = std::fs::remove_dir_all(&tmp);
    println!(
        "whole paper_straight run ({} steps, 8 followers): zenoh {:.2} s, local {:.2} s",
        paper.steps + 1,
        zenoh_wall.as_secs_f64(),
        local_wall.as_secs_f64()
    );

    // 3. Steps per second by platoon size (world + exchange), Zenoh against local.
    for (n, duration) in [(8usize, 3.0), (64, 3.0), (512, 0.5)] {
        let s = variant(n, duration, &format!("bench_n{n}"));
        let (mut times, wall) = zenoh_steps(&s, &format!("bench_n{n}"));
        times.sort();
        let (_, local) = stepped(&s, &mut LocalTransport::new(platoon::assemble::onboard(&s)));
        let steps = (s.steps + 1) as f64;
        println!(
            "{n:>4} followers: zenoh {:>7.0} steps/s (exchange p50 {:.0} us, p99 {:.0} us), local {:>8.0} steps/s",
            steps / wall.as_secs_f64(),
            pct(&times, 0.5),
            pct(&times, 0.99),
            steps / local.as_secs_f64()
        );
    }

    // 4. What a signed broadcast costs: one signature and one check of a broadcast's payload.
    let signer = zt::signing::Signer::new();
    let key = zt::signing::verifying_key(&signer.public_hex()).unwrap();
    let mut payload = Vec::new();
    zt::wire::encode(
        &platoon::core::V2v {
            vehicle: 4,
            seq: 12_345,
            speed_mps: 13.000137385346266,
            accel_mps2: -0.0006669519986735819,
            desired_accel_mps2: 0.00001276995635,
        },
        &mut payload,
    );
    let (mut signs, mut checks) = (Vec::new(), Vec::new());
    for _ in 0..10_000 {
        let t0 = Instant::now();
        let signature = std::hint::black_box(signer.sign(&payload))
            .to_bytes()
            .to_vec();
        signs.push(t0.elapsed());
        let t0 = Instant::now();
        assert!(std::hint::black_box(zt::signing::verifies(
            &key, &payload, &signature
        )));
        checks.push(t0.elapsed());
    }
    signs.sort();
    checks.sort();
    println!(
        "V2V signature of a {} B broadcast: sign p50 {:.1} us, verify p50 {:.1} us (p99 {:.1} and {:.1} us)",
        payload.len(),
        pct(&signs, 0.5),
        pct(&checks, 0.5),
        pct(&signs, 0.99),
        pct(&checks, 0.99)
    );
}
