//! Sweeps: one scenario over a grid of seeds and scenario keys, every run kept in memory and
//! reduced to one line per follower in sweep.csv, with aggregates per setting and figures.
//!
//! `grid` is the grid and the scenario of each point, `row` a run's lines in sweep.csv,
//! `journal` the sweep directory (resumable), `execute` the runs (threads, or SUMO worker
//! processes), `merge` joins shards run anywhere, `aggregate` the figures per setting
//! (aggregates.csv) and `plots` the sweep's PNGs.

pub mod aggregate;
pub mod execute;
pub mod grid;
pub mod journal;
pub mod merge;
pub mod plots;
pub mod row;

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

pub use execute::{Backend, Job};
pub use grid::{Axis, Grid, Point};
pub use journal::{Manifest, Shard};
pub use row::{FollowerRow, RunRow, Status};

use crate::error::InputError;
use crate::scenario::Scenario;

/// What the command line asks of a sweep.
#[derive(Clone, Debug)]
pub struct Request {
    pub scenario: PathBuf,
    /// `--seeds`, else the scenario's `[sweep].seeds`, else its own seed.
    pub seeds: Option<String>,
    /// `--set key=v1,v2`, added to (or replacing the same key of) the scenario's `[sweep].set`.
    pub set: Vec<String>,
    pub law: Option<String>,
    pub backend: Backend,
    pub shard: Shard,
    pub out: Option<PathBuf>,
    /// Write each run's trace, every K-th step.
    pub trace_every: Option<u64>,
    /// Which trace files, with traces.
    pub trace_format: crate::record::TraceFormat,
}

/// A sweep ready to run: every point's scenario checked.
pub struct Plan {
    pub job: Job,
    pub manifest: Manifest,
    pub dir: PathBuf,
    pub scenario: Scenario,
}

impl Plan {
    /// Reads the scenario, builds the grid and checks the scenario of every setting before
    /// anything runs; bad input names the file, the key (or flag) and the reason.
    pub fn new(req: &Request) -> Result<Self, InputError> {
        let path = &req.scenario;
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::new(path, "(file)", format!("cannot read: {e}")))?;
        let base = Scenario::parse(path, &text)?;
        let scenario = match &req.law {
            Some(l) => base.with_comparison_law(l)?,
            None => base,
        };
        let grid = grid_of(req, &scenario)?;
        if req.backend == Backend::Sumo && scenario.sections.sumo.is_none() {
            return Err(InputError::new(
                path,
                "sumo",
                "is missing: --backend sumo needs the scenario's [sumo] table",
            ));
        }
        let job = Job {
            scenario_path: path.clone(),
            scenario_text: text,
            law: req.law.clone(),
            grid: grid.clone(),
            backend: req.backend,
            traces: None,
            trace_every: req.trace_every.unwrap_or(1),
            trace_format: req.trace_format,
        };
        for settings in grid.settings() {
            let point = Point {
                run: 0,
                seed: grid.seeds[0],
                settings,
            };
            job.scenario(&point)?;
        }
        let manifest = Manifest {
            program_version: format!("{} ({})", env!("CARGO_PKG_VERSION"), env!("PLATOON_COMMIT")),
            scenario: scenario.name.clone(),
            scenario_fingerprint: scenario.fingerprint(),
            objectives: serde_json::to_value(&scenario.sections.objectives)
                .expect("objectives serialise"),
            law: req.law.clone(),
            backend: req.backend.as_str().to_string(),
            followers: scenario.follower_count(),
            grid,
            shard: req.shard,
        };
        let dir = req
            .out
            .clone()
            .unwrap_or_else(|| default_dir(&scenario, req));
        let job = Job {
            traces: req.trace_every.map(|_| execute::traces_dir(&dir)),
            ..job
        };
        Ok(Self {
            job,
            manifest,
            dir,
            scenario,
        })
    }

    /// The points of this shard.
    pub fn points(&self) -> Vec<Point> {
        let g = &self.manifest.grid;
        (0..g.len())
            .filter(|&r| self.manifest.shard.holds(r))
            .map(|r| g.point(r))
            .collect()
    }
}

/// runs/sweep_<scenario>[_<law>][_shard_i_of_n].
fn default_dir(s: &Scenario, req: &Request) -> PathBuf {
    let mut name = format!("sweep_{}", s.name);
    if let Some(l) = &req.law {
        name += &format!("_{l}");
    }
    if req.shard != Shard::WHOLE {
        name += &format!("_shard_{}_of_{}", req.shard.index, req.shard.count);
    }
    Path::new("runs").join(name)
}

/// The grid: seeds from the flag, the file's `[sweep]` or the scenario; axes from the file's
/// `[sweep].set` and then the flags.
fn grid_of(req: &Request, s: &Scenario) -> Result<Grid, InputError> {
    let file = s.sections.sweep.clone();
    let seeds = match (&req.seeds, &file.seeds) {
        (Some(t), _) => {
            grid::parse_seeds(t).map_err(|r| InputError::new(&req.scenario, "--seeds", r))?
        }
        (None, Some(t)) => {
            grid::parse_seeds(t).map_err(|r| InputError::new(&req.scenario, "sweep.seeds", r))?
        }
        (None, None) => vec![s.run.seed],
    };
    let mut axes: Vec<Axis> = Vec::new();
    let from_file = file.set.iter().map(|t| (t, "sweep.set"));
    for (text, key) in from_file.chain(req.set.iter().map(|t| (t, "--set"))) {
        let axis = grid::parse_axis(text).map_err(|r| InputError::new(&req.scenario, key, r))?;
        match axes.iter_mut().find(|a| a.key == axis.key) {
            Some(a) => *a = axis,
            None => axes.push(axis),
        }
    }
    Ok(Grid { seeds, axes })
}

/// What a sweep command did.
pub struct Outcome {
    /// Every run of the shard in run order, done before or now.
    pub rows: Vec<RunRow>,
    /// Runs of the shard.
    pub planned: u64,
    /// Runs done by this invocation.
    pub ran: u64,
}

/// Runs the plan's shard on `jobs` threads into its directory, skipping runs already there.
pub fn run(
    plan: &Plan,
    jobs: usize,
    stop: Arc<AtomicBool>,
    progress: bool,
) -> anyhow::Result<Outcome> {
    let (journal, done) = journal::Journal::open(&plan.dir, plan.manifest.clone())?;
    let done: std::collections::BTreeSet<u64> = done.iter().map(|r| r.run).collect();
    let points = plan.points();
    let todo: Vec<Point> = points
        .iter()
        .filter(|p| !done.contains(&p.run))
        .cloned()
        .collect();
    let ran = execute::run_all(&plan.job, &todo, &journal, jobs, stop, progress);
    // The table is put in run order even when a run errored or Ctrl-C stopped the sweep.
    let rows = journal.finish()?;
    Ok(Outcome {
        rows,
        planned: points.len() as u64,
        ran: ran?,
    })
}

/// Writes what a sweep's runs add up to into `dir` (aggregates.csv and, with `plots`, the
/// figures), and prints the aggregates table.
pub fn report(dir: &Path, manifest: &Manifest, rows: &[RunRow], plots: bool) -> anyhow::Result<()> {
    let keys: Vec<String> = manifest.grid.axes.iter().map(|a| a.key.clone()).collect();
    let aggs = aggregate::aggregate(&manifest.grid, rows);
    aggregate::write_csv(&dir.join("aggregates.csv"), &keys, &aggs)?;
    print!("{}", aggregate::table(&keys, &aggs));
    if plots {
        let o = &manifest.objectives;
        let bound = |k: &str| o[k].as_f64().unwrap_or(f64::NAN);
        plots::write_all(dir, &manifest.grid, rows, bound("eps_m"), bound("delta_m"))?;
    }
    Ok(())
}
