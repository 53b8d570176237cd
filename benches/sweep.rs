//! The shipped Monte Carlo (sumo_scenarios/studies/monte_carlo_eps_0_1.toml, 1000 seeds) on the
//! pure model, summaries only, on every core: wall time, runs per second per core and the peak
//! memory of the process. `cargo bench --bench sweep` (SWEEP_BENCH_RUNS sets the number of
//! seeds, default 1000; SWEEP_BENCH_JOBS the threads, default every core).

use std::path::Path;
use std::time::Instant;

use platoon::sweep::{self, Backend, Plan, Request, Shard};

fn env(name: &str) -> Option<u64> {
    std::env::var(name).ok().and_then(|s| s.parse().ok())
}

/// Peak resident memory of this process so far (VmHWM, which unlike getrusage's maxrss does not
/// carry over the peak of the cargo process that exec'd it), MB.
fn peak_rss_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() {
    let runs = env("SWEEP_BENCH_RUNS").unwrap_or(1000);
    let jobs = env("SWEEP_BENCH_JOBS")
        .map(|n| n as usize)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let out = tempfile::tempdir().unwrap();
    let req = Request {
        scenario: Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("sumo_scenarios/studies/monte_carlo_eps_0_1.toml"),
        seeds: Some(format!("1..{runs}")),
        set: vec![],
        law: None,
        backend: Backend::Pure,
        shard: Shard::WHOLE,
        out: Some(out.path().to_path_buf()),
        trace_every: None,
        trace_format: Default::default(),
    };
    let plan = Plan::new(&req).unwrap();
    let rss_before = peak_rss_mb();
    let start = Instant::now();
    let outcome = sweep::run(&plan, jobs, Default::default(), false).unwrap();
    let wall = start.elapsed().as_secs_f64();
    assert_eq!(outcome.rows.len() as u64, runs, "every run done");
    let held = outcome
        .rows
        .iter()
        .filter(|r| r.status == sweep::Status::Held)
        .count();
    println!(
        "monte_carlo_eps_0_1, pure, summaries only: {runs} runs on {jobs} threads in {wall:.1} s = {:.2} runs/s = {:.2} runs/s/core; peak RSS {:.1} MB (before the sweep {:.1} MB); {held} runs held",
        runs as f64 / wall,
        runs as f64 / wall / jobs as f64,
        peak_rss_mb(),
        rss_before
    );
}
