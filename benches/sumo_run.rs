//! Wall time of paper_straight (eps = 0.1) in SUMO with in-process controllers, split into libsumo,
//! the PyO3 crossing with the bridge's Python glue, and Rust. Medians over runs in one process.
//! `cargo bench --bench sumo_run` (set SUMO_BENCH_RUNS to change the number of runs, default 5).

use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

use platoon::runner::{self, RunOptions};
use platoon::scenario::Scenario;
use platoon::transport::local::LocalTransport;
use platoon::world::sumo::SumoWorld;

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

fn main() {
    if std::env::args().any(|a| a == "--list" || a == "--test") {
        return; // `cargo test --benches` probes bench binaries; this one only runs under `cargo bench`.
    }
    let runs: usize = std::env::var("SUMO_BENCH_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("sumo_scenarios/paper_straight/eps_0_1.toml");
    let scenario = Scenario::load(&path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let opts = RunOptions {
        out_dir: dir.path().to_path_buf(),
        stop: Arc::new(AtomicBool::new(false)),
        progress: false,
        plots: false,
    };
    let (mut total, mut libsumo, mut pyo3, mut rust) = (vec![], vec![], vec![], vec![]);
    for _ in 0..runs {
        let start = Instant::now();
        let mut world = SumoWorld::new(&scenario).unwrap();
        let mut transport = LocalTransport::new(scenario.controllers());
        let result = runner::run(&scenario, &mut world, &mut transport, &opts).unwrap();
        let wall = start.elapsed().as_secs_f64();
        assert!(result.summary.completed);
        let split = world.time_split().unwrap();
        total.push(wall);
        libsumo.push(split.libsumo_s);
        pyo3.push(split.pyo3_and_glue_s);
        rust.push(wall - split.libsumo_s - split.pyo3_and_glue_s);
    }
    println!(
        "paper_straight eps_0_1 in SUMO, {} steps x {} followers, median of {runs} runs:",
        scenario.steps,
        scenario.follower_count()
    );
    println!(
        "  whole run (start SUMO, insert, run, trace, summary): {:.3} s",
        median(total)
    );
    println!(
        "  libsumo calls:                                   {:.3} s",
        median(libsumo)
    );
    println!(
        "  PyO3 crossing + Python bridge glue:              {:.3} s",
        median(pyo3)
    );
    println!(
        "  Rust (plants, controllers, recorder) and start-up: {:.3} s",
        median(rust)
    );
}
