//! Running a sweep's points: the pure model in this process on a thread pool, SUMO in one worker
//! process per run (libsumo allows one simulation per process). Both run `run_point`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use super::grid::{Grid, Point};
use super::journal::Journal;
use super::row::{Ended, RunRow, Status};
use crate::runner::{self, RunOptions};
use crate::scenario::Scenario;
use crate::transport::local::LocalTransport;

/// Where a sweep's runs happen.
#[derive(
    clap::ValueEnum,
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    strum::IntoStaticStr,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case")]
pub enum Backend {
    /// The pure model, in this process
    Pure,
    /// SUMO, one worker process per run
    Sumo,
}

impl Backend {
    /// The backend's serde name, as the sweep's files spell it.
    pub fn as_str(self) -> &'static str {
        self.into()
    }
}

/// Everything one run of a sweep needs; what a SUMO worker reads on its standard input.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Job {
    pub scenario_path: PathBuf,
    /// The scenario file's text, as the sweep read it.
    pub scenario_text: String,
    pub law: Option<String>,
    pub grid: Grid,
    pub backend: Backend,
    /// Write each run's trace and summary.json under `<dir>/<run>/`.
    pub traces: Option<PathBuf>,
    pub trace_every: u64,
    #[serde(default)]
    pub trace_format: crate::record::TraceFormat,
}

impl Job {
    /// The scenario of `point`, under the sweep's law.
    pub fn scenario(&self, point: &Point) -> Result<Scenario, crate::InputError> {
        let s = self
            .grid
            .scenario(&self.scenario_path, &self.scenario_text, point)?;
        match &self.law {
            Some(law) => s.with_comparison_law(law),
            None => Ok(s),
        }
    }
}

/// Runs `point` in this process; None when it was interrupted (it is then not recorded).
pub fn run_point(
    job: &Job,
    point: &Point,
    stop: Arc<AtomicBool>,
) -> anyhow::Result<Option<RunRow>> {
    let scenario = job.scenario(point)?;
    let opts = RunOptions {
        out_dir: job.traces.as_ref().map(|d| d.join(point.run.to_string())),
        trace_every: job.trace_every,
        trace_format: job.trace_format,
        ..RunOptions::in_memory(stop)
    };
    run_scenario(&scenario, point, job.backend, &opts)
}

/// Runs `scenario` as `point` on `backend` in this process; None when it was interrupted.
pub fn run_scenario(
    scenario: &Scenario,
    point: &Point,
    backend: Backend,
    opts: &RunOptions,
) -> anyhow::Result<Option<RunRow>> {
    let mut transport = LocalTransport::new(crate::assemble::onboard(scenario));
    let result = match backend {
        Backend::Pure => {
            let mut world = crate::world::pure::PureWorld::new(std::slice::from_ref(scenario))?;
            runner::run(scenario, &mut world, &mut transport, opts)?
        }
        Backend::Sumo => match crate::world::sumo::SumoWorld::new(std::slice::from_ref(scenario)) {
            Ok(mut world) => runner::run(scenario, &mut world, &mut transport, opts)?,
            Err(e) => {
                let ended = Ended::Failed(format!("{e:#}"));
                return Ok(Some(RunRow::new(point, scenario, ended)));
            }
        },
    };
    if result.summary.interrupted {
        return Ok(None);
    }
    let ended = Ended::Ran(&result.summary, &result.figures);
    Ok(Some(RunRow::new(point, scenario, ended)))
}

/// Runs `point` in a worker process (`platoon sweep-worker`): the job on its standard input,
/// the row (or null when interrupted) on its standard output.
fn run_in_worker(job: &Job, point: &Point) -> anyhow::Result<Option<RunRow>> {
    let exe = std::env::current_exe().context("finding this program to start a worker")?;
    let mut child = Command::new(exe)
        .args(["sweep-worker", "--run", &point.run.to_string()])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .context("starting a sweep worker")?;
    let input = serde_json::to_vec(job)?;
    child
        .stdin
        .take()
        .expect("piped")
        .write_all(&input)
        .context("sending a sweep worker its job")?;
    let out = child
        .wait_with_output()
        .context("waiting for a sweep worker")?;
    if !out.status.success() {
        let scenario = job.scenario(point)?;
        let err = String::from_utf8_lossy(&out.stderr);
        let reason = err
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("");
        let ended = Ended::Failed(format!("worker exited with {}: {reason}", out.status));
        return Ok(Some(RunRow::new(point, &scenario, ended)));
    }
    serde_json::from_slice(&out.stdout).with_context(|| {
        format!(
            "reading run {}'s row from its worker: {}",
            point.run,
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

/// Runs every point of `todo` on `jobs` threads, appending each finished run to the journal.
/// Ctrl-C (`stop`) starts no new run and drops the runs it interrupted. Returns how many ran.
pub fn run_all(
    job: &Job,
    todo: &[Point],
    journal: &Journal,
    jobs: usize,
    stop: Arc<AtomicBool>,
    progress: bool,
) -> anyhow::Result<u64> {
    let bar = bar(todo.len() as u64, progress);
    let (failed, violated) = (AtomicU64::new(0), AtomicU64::new(0));
    let done = AtomicU64::new(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .context("starting the sweep's threads")?;
    pool.install(|| {
        todo.par_iter().with_max_len(1).try_for_each(|point| {
            if stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            let row = match job.backend {
                Backend::Pure => run_point(job, point, stop.clone())?,
                Backend::Sumo => run_in_worker(job, point)?,
            };
            let Some(row) = row else { return Ok(()) };
            journal.append(&row)?;
            done.fetch_add(1, Ordering::Relaxed);
            match row.status {
                Status::Held => {}
                Status::Violated => _ = violated.fetch_add(1, Ordering::Relaxed),
                Status::Collided | Status::Failed => _ = failed.fetch_add(1, Ordering::Relaxed),
            }
            bar.set_message(format!(
                "{} failed or collided, {} violated",
                failed.load(Ordering::Relaxed),
                violated.load(Ordering::Relaxed)
            ));
            bar.inc(1);
            anyhow::Ok(())
        })
    })?;
    bar.finish_and_clear();
    Ok(done.load(Ordering::Relaxed))
}

fn bar(runs: u64, on: bool) -> ProgressBar {
    if !on {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(runs);
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} runs, {msg} ({eta} left)",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    bar.set_message("0 failed or collided, 0 violated");
    bar
}

/// The worker's side: reads a job on standard input, runs point `run` and prints its row.
pub fn worker(
    run: u64,
    input: &mut dyn std::io::Read,
    stop: Arc<AtomicBool>,
) -> anyhow::Result<()> {
    let mut text = String::new();
    input.read_to_string(&mut text).context("reading the job")?;
    let job: Job = serde_json::from_str(&text).context("parsing the job")?;
    anyhow::ensure!(run < job.grid.len(), "run {run} is outside the grid");
    let row = run_point(&job, &job.grid.point(run), stop)?;
    let mut out = std::io::stdout().lock();
    serde_json::to_writer(&mut out, &row)?;
    out.flush()?;
    Ok(())
}

/// Where traces of a sweep in `dir` go.
pub fn traces_dir(dir: &Path) -> PathBuf {
    dir.join("runs")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_backend_is_spelled_as_serde_spells_it() {
        for b in [Backend::Pure, Backend::Sumo] {
            let json = serde_json::to_string(&b).unwrap();
            assert_eq!(json, format!("\"{}\"", b.as_str()));
        }
    }
}
