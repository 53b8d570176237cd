//! Cost per vehicle-step of a fleet in SUMO: sumo_scenarios/freeway_many cut to its first 8
//! platoons (64 controlled vehicles) and to all 64 (512), among its background traffic, with the
//! controllers in process and over Zenoh (one bridge and one controller session for every
//! platoon, in this process). The loop
//! alone is timed (start-up, i.e. SUMO loading and inserting, is printed apart), runs kept in
//! memory (no trace files); medians of the runs, interleaved.
//! `cargo bench --bench fleet` (FLEET_BENCH_S: simulated seconds, default 2; FLEET_BENCH_RUNS: runs, default 3).

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use platoon::runner::{self, RunOptions};
use platoon::scenario::Fleet;
use platoon::transport::local::LocalTransport;
use platoon::transport::zenoh::{spawn_in_process, NodeThread, ZenohArgs, ZenohBridge};
use platoon::transport::Transport;
use platoon::world::sumo::SumoWorld;

fn env(key: &str, default: f64) -> f64 {
    std::env::var(key)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// A copy of freeway_many in `dir`, `duration_s` long, with its first `platoons` platoons.
fn fleet(dir: &Path, platoons: usize, duration_s: f64) -> Fleet {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("sumo_scenarios/freeway_many");
    for e in std::fs::read_dir(&src).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
    }
    let base = dir.join("platoon.toml");
    let mut t: toml::Table = std::fs::read_to_string(&base).unwrap().parse().unwrap();
    t["run"]["duration_s"] = duration_s.into();
    t["objectives"]["settle_window_s"] = toml::Value::Array(vec![0.0.into(), duration_s.into()]);
    t["objectives"]["windows_s"] = toml::Value::Array(vec![]);
    std::fs::write(&base, toml::to_string(&t).unwrap()).unwrap();
    let path = dir.join("freeway_many.toml");
    let mut f: toml::Table = std::fs::read_to_string(&path).unwrap().parse().unwrap();
    f["platoons"].as_array_mut().unwrap().truncate(platoons);
    let cut = dir.join(format!("fleet_{platoons}.toml"));
    std::fs::write(&cut, toml::to_string(&f).unwrap()).unwrap();
    Fleet::load(&cut).unwrap()
}

/// One run: (start-up s, loop s, libsumo s, PyO3 + glue s).
fn one(fleet: &Fleet, zenoh: bool) -> [f64; 4] {
    let start = Instant::now();
    let mut world = SumoWorld::new(&fleet.platoons).unwrap();
    let mut locals: Vec<LocalTransport> = Vec::new();
    let mut bridges: Vec<(ZenohBridge, Option<NodeThread>)> = Vec::new();
    if zenoh {
        for (mut b, n) in spawn_in_process(&fleet.platoons, &ZenohArgs::default()).unwrap() {
            b.wait_for_controllers(Duration::from_secs(60)).unwrap();
            bridges.push((b, n));
        }
    } else {
        locals = fleet
            .platoons
            .iter()
            .map(|s| LocalTransport::new(platoon::assemble::onboard(s)))
            .collect();
    }
    let mut transports: Vec<&mut dyn Transport> = if zenoh {
        bridges
            .iter_mut()
            .map(|(b, _)| b as &mut dyn Transport)
            .collect()
    } else {
        locals.iter_mut().map(|t| t as &mut dyn Transport).collect()
    };
    let startup = start.elapsed().as_secs_f64();
    let opts = RunOptions::in_memory(Arc::default());
    let looped = Instant::now();
    let results = runner::run_fleet(&fleet.platoons, &mut world, &mut transports, &opts).unwrap();
    let loop_s = looped.elapsed().as_secs_f64();
    for r in results {
        assert!(r.ok().unwrap().summary.completed);
    }
    drop(transports);
    for (b, n) in bridges {
        drop(b);
        if let Some(n) = n {
            n.join().unwrap().unwrap();
        }
    }
    let split = world.time_split().unwrap();
    [startup, loop_s, split.libsumo_s, split.pyo3_and_glue_s]
}

fn main() {
    if std::env::args().any(|a| a == "--list" || a == "--test") {
        return; // `cargo test --benches` probes bench binaries; this one only runs under `cargo bench`.
    }
    let duration_s = env("FLEET_BENCH_S", 2.0);
    let runs = env("FLEET_BENCH_RUNS", 3.0) as usize;
    let dirs: Vec<_> = (0..2).map(|_| tempfile::tempdir().unwrap()).collect();
    let fleets = [
        fleet(dirs[0].path(), 8, duration_s),
        fleet(dirs[1].path(), 64, duration_s),
    ];
    println!(
        "freeway_many in SUMO, {duration_s} s simulated ({} steps), medians of {runs} interleaved runs:",
        fleets[0].first().steps + 1
    );
    let mut rows: Vec<Vec<[f64; 4]>> = vec![Vec::new(); 4];
    for _ in 0..runs {
        for (f, fleet) in fleets.iter().enumerate() {
            for (z, zenoh) in [false, true].into_iter().enumerate() {
                rows[f * 2 + z].push(one(fleet, zenoh));
            }
        }
    }
    for (f, fleet) in fleets.iter().enumerate() {
        for (z, name) in ["local", "zenoh"].iter().enumerate() {
            let r = &rows[f * 2 + z];
            let col = |j: usize| median(r.iter().map(|x| x[j]).collect());
            let vehicle_steps = (fleet.follower_count() as u64 * (fleet.first().steps + 1)) as f64;
            println!(
                "  {:>3} vehicles ({} platoons), {name:>5}: {:.2} us per vehicle-step ({:.2}x real time): libsumo {:.2} us, PyO3 + glue {:.2} us, the rest {:.2} us; start-up {:.2} s",
                fleet.follower_count(),
                fleet.platoons.len(),
                col(1) / vehicle_steps * 1e6,
                duration_s / col(1),
                col(2) / vehicle_steps * 1e6,
                col(3) / vehicle_steps * 1e6,
                (col(1) - col(2) - col(3)) / vehicle_steps * 1e6,
                col(0)
            );
        }
    }
}
