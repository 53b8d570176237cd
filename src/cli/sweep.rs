//! `platoon sweep`: a scenario over a grid of seeds and keys; `platoon sweep merge`: join shards.

use std::io::IsTerminal;
use std::path::PathBuf;

use clap::{Args, Subcommand};

use crate::sweep::{self, Backend, Request, Shard};

/// `platoon sweep <scenario> ...` or `platoon sweep merge <dirs>...`.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepCommand {
    #[command(subcommand)]
    pub merge: Option<SweepSub>,
    #[command(flatten)]
    pub args: SweepArgs,
}

#[derive(Subcommand, Debug)]
pub enum SweepSub {
    /// Join the shard directories of one sweep (`--shard i/n` runs) into one
    Merge(MergeArgs),
}

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Scenario file (TOML); its optional [sweep] table gives default --seeds and --set
    #[arg(required = true)]
    pub scenario: Option<PathBuf>,
    /// Seeds: `1..1000` (inclusive) or `1,2,5` [default: the scenario's [sweep].seeds, else its seed]
    #[arg(long, value_name = "SEEDS")]
    pub seeds: Option<String>,
    /// Vary a scenario key over values, e.g. `controller.k3=100,300,1000` (scalars: a value cannot hold a comma); repeat for a grid
    #[arg(long = "set", value_name = "KEY=V1,V2,...")]
    pub set: Vec<String>,
    /// Run every follower under this `[comparison.laws]` entry
    #[arg(long, value_name = "NAME")]
    pub law: Option<String>,
    /// Where the runs happen
    #[arg(long, value_enum, default_value_t = Backend::Pure)]
    pub backend: Backend,
    /// Runs at once [default: the cores available]
    #[arg(long, short = 'j', value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub jobs: Option<u64>,
    /// Run only share i of n of the grid (runs with index % n == i - 1); join with `sweep merge`
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Output directory [default: runs/sweep_<scenario>[_<law>][_shard_i_of_n]]
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write every run's trace (trace.csv, see --trace-format) and summary.json under <out>/runs/<run>/
    #[arg(long)]
    pub traces: bool,
    /// With traces, write only every K-th step (implies --traces)
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    pub trace_every: Option<u64>,
    /// With traces, which files: trace.csv, trace.parquet or both (implies --traces) [default: csv]
    #[arg(long, value_enum, value_name = "FORMAT")]
    pub trace_format: Option<crate::record::TraceFormat>,
    /// Do not draw the PNG figures
    #[arg(long)]
    pub no_plots: bool,
    /// Do not show a progress bar, even on a terminal
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The shard directories, every shard of the sweep once
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// The merged sweep's directory
    #[arg(long)]
    pub out: PathBuf,
    /// Do not draw the PNG figures
    #[arg(long)]
    pub no_plots: bool,
}

/// The hidden worker of `--backend sumo`: one run, job on stdin, row on stdout.
#[derive(Args, Debug)]
pub struct WorkerArgs {
    #[arg(long)]
    pub run: u64,
}

/// Runs `platoon sweep`: exit 0 when every run of the shard is done (whatever the runs found),
/// 1 when interrupted or a run could not be carried out, 2 for bad input.
pub fn sweep(cmd: &SweepCommand) -> anyhow::Result<i32> {
    if let Some(SweepSub::Merge(m)) = &cmd.merge {
        return merge(m);
    }
    let a = &cmd.args;
    let scenario = a.scenario.clone().expect("clap requires it");
    let bad = |key: &str, reason: String| crate::InputError::new(&scenario, key, reason);
    let shard = match &a.shard {
        Some(t) => Shard::parse(t).map_err(|r| bad("--shard", r))?,
        None => Shard::WHOLE,
    };
    let req = Request {
        scenario: scenario.clone(),
        seeds: a.seeds.clone(),
        set: a.set.clone(),
        law: a.law.clone(),
        backend: a.backend,
        shard,
        out: a.out.clone(),
        trace_every: a
            .trace_every
            .or((a.traces || a.trace_format.is_some()).then_some(1)),
        trace_format: a.trace_format.unwrap_or_default(),
    };
    let plan = sweep::Plan::new(&req)?;
    super::out::check_out(&plan.dir, "--out")?;
    let jobs = a.jobs.map_or_else(
        || std::thread::available_parallelism().map_or(1, |n| n.get()),
        |n| n as usize,
    );
    let points = plan.points().len();
    eprintln!(
        "platoon: sweep of {} ({} runs{}, {} backend, {jobs} at once) into {}",
        plan.manifest.scenario,
        points,
        if shard == Shard::WHOLE {
            String::new()
        } else {
            format!(
                " of {} in shard {}/{}",
                plan.manifest.grid.len(),
                shard.index,
                shard.count
            )
        },
        a.backend.as_str(),
        plan.dir.display()
    );
    // The same sweep resumes; anything else in the folder is replaced.
    if !plan.manifest.claim(&plan.dir).unwrap_or(false) {
        super::out::prepare(&plan.dir)?;
    }
    let stop = super::stop_flag();
    let progress = !a.quiet && std::io::stderr().is_terminal();
    let outcome = sweep::run(&plan, jobs, stop, progress)?;
    let done = outcome.rows.len() as u64;
    sweep::report(&plan.dir, &plan.manifest, &outcome.rows, !a.no_plots)?;
    println!(
        "{done} of {} runs done ({} now); wrote {}",
        outcome.planned,
        outcome.ran,
        plan.dir.display()
    );
    if done < outcome.planned {
        println!("interrupted: run the same command again to resume");
        return Ok(1);
    }
    Ok(0)
}

fn merge(m: &MergeArgs) -> anyhow::Result<i32> {
    super::out::check_out(&m.out, "--out")?;
    let (manifest, rows) = sweep::merge::merge(&m.dirs)?;
    super::out::prepare(&m.out)?;
    sweep::merge::write(&m.out, &manifest, &rows)?;
    sweep::report(&m.out, &manifest, &rows, !m.no_plots)?;
    println!(
        "merged {} shards, {} runs; wrote {}",
        m.dirs.len(),
        rows.len(),
        m.out.display()
    );
    Ok(0)
}

/// `platoon sweep-worker --run K`.
pub fn worker(a: &WorkerArgs) -> anyhow::Result<i32> {
    sweep::execute::worker(a.run, &mut std::io::stdin().lock(), super::stop_flag())?;
    Ok(0)
}
