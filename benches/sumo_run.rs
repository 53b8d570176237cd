//! Wall time of paper_straight (eps = 0.1) in SUMO, split into libsumo, the PyO3 crossing with the
//! bridge's Python glue, the transport exchange and the rest of Rust; with the controllers called in
//! process and over Zenoh (two sessions in one process). Medians over runs in one process.
//! `cargo bench --bench sumo_run` (SUMO_BENCH_RUNS sets the number of runs per transport, default 5).

use std::path::Path;
use std::time::{Duration, Instant};

use platoon::core::Command;
use platoon::runner::{self, RunOptions};
use platoon::scenario::Scenario;
use platoon::transport::local::LocalTransport;
use platoon::transport::zenoh::{spawn_in_process, ZenohArgs};
use platoon::transport::{RunState, Transport, TransportStats};
use platoon::world::sumo::SumoWorld;
use platoon::world::Sensed;

/// Delegates to a transport and keeps every exchange's duration.
struct Timed<'a> {
    inner: &'a mut dyn Transport,
    steps: Vec<Duration>,
    started: Option<Instant>,
}

impl Transport for Timed<'_> {
    fn send(&mut self, sensed: &Sensed) -> anyhow::Result<()> {
        self.started = Some(Instant::now());
        self.inner.send(sensed)
    }
    fn receive(&mut self, sensed: &Sensed, commands: &mut Vec<Command>) -> anyhow::Result<()> {
        let r = self.inner.receive(sensed, commands);
        if let Some(start) = self.started.take() {
            self.steps.push(start.elapsed());
        }
        r
    }
    fn stats(&self) -> TransportStats {
        self.inner.stats()
    }
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn finish(&mut self, status: RunState) {
        self.inner.finish(status)
    }
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

fn quantile_us(xs: &mut [Duration], q: f64) -> f64 {
    xs.sort();
    xs[((xs.len() - 1) as f64 * q) as usize].as_secs_f64() * 1e6
}

/// One run; returns (wall, libsumo, pyo3 + glue, exchange, exchange p50 us, exchange p99 us).
fn one(scenario: &Scenario, opts: &RunOptions, zenoh: bool) -> [f64; 6] {
    let start = Instant::now();
    let mut world = SumoWorld::new(std::slice::from_ref(scenario)).unwrap();
    let mut local = None;
    let mut bridge = None;
    let mut node = None;
    let inner: &mut dyn Transport = if zenoh {
        let (mut b, n) = spawn_in_process(std::slice::from_ref(scenario), &ZenohArgs::default())
            .unwrap()
            .remove(0);
        b.wait_for_controllers(Duration::from_secs(20)).unwrap();
        node = n;
        bridge.insert(b)
    } else {
        local.insert(LocalTransport::new(platoon::assemble::onboard(scenario)))
    };
    let mut timed = Timed {
        inner,
        steps: Vec::with_capacity(scenario.steps as usize + 1),
        started: None,
    };
    let result = runner::run(scenario, &mut world, &mut timed, opts).unwrap();
    let wall = start.elapsed().as_secs_f64();
    assert!(result.summary.completed);
    let mut steps = std::mem::take(&mut timed.steps);
    drop(timed);
    drop(bridge);
    if let Some(node) = node {
        node.join().unwrap().unwrap();
    }
    let split = world.time_split().unwrap();
    let exchange: f64 = steps.iter().map(Duration::as_secs_f64).sum();
    [
        wall,
        split.libsumo_s,
        split.pyo3_and_glue_s,
        exchange,
        quantile_us(&mut steps, 0.5),
        quantile_us(&mut steps, 0.99),
    ]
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
    let opts = RunOptions::into_dir(dir.path());
    println!(
        "paper_straight eps_0_1 in SUMO, {} steps x {} followers, medians of {runs} runs each:",
        scenario.steps,
        scenario.follower_count()
    );
    // Interleaved, so that both transports see the same machine load.
    let mut rows: [Vec<[f64; 6]>; 2] = [vec![], vec![]];
    for _ in 0..runs {
        for (i, zenoh) in [false, true].into_iter().enumerate() {
            rows[i].push(one(&scenario, &opts, zenoh));
        }
    }
    for (name, r) in ["local", "zenoh"].iter().zip(rows) {
        let col = |j: usize| median(r.iter().map(|x| x[j]).collect());
        let (wall, libsumo, pyo3, exchange) = (col(0), col(1), col(2), col(3));
        println!(
            "  {name:>5}: whole run {wall:.3} s = libsumo {libsumo:.3} s + PyO3/glue {pyo3:.3} s + exchange {exchange:.3} s (p50 {:.0} us, p99 {:.0} us per step) + other Rust and start-up {:.3} s",
            col(4),
            col(5),
            wall - libsumo - pyo3 - exchange
        );
    }
}
