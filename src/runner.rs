//! The one loop: measure, send, collect, record, apply, advance. The same for every world and transport.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use crate::onboard::radio::RadioMonitor;
use crate::record::figures::{Figures, Window};
use crate::record::series::PlotSeries;
use crate::record::summary::{self, RunFacts};
use crate::record::{plots, Recorder, Summary};
use crate::scenario::Scenario;
use crate::transport::Transport;
use crate::world::{EventRecord, World};

/// How a run is carried out.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub out_dir: PathBuf,
    /// Set by Ctrl-C: the loop stops after the current step and everything recorded is kept.
    pub stop: Arc<AtomicBool>,
    pub progress: bool,
    pub plots: bool,
    /// Windows to keep figures on beyond the scenario's (e.g. the envelope's).
    pub windows: Vec<Window>,
}

/// What a finished (or interrupted) run left behind.
pub struct RunResult {
    pub summary: Summary,
    /// The figures the summary was made from, on the scenario's windows and `RunOptions::windows`.
    pub figures: Figures,
}

fn progress_bar(steps: u64, on: bool) -> ProgressBar {
    if !on {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(steps);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} steps ({eta})")
            .expect("static template")
            .progress_chars("=> "),
    );
    bar
}

/// Runs the scenario in `world` with controllers behind `transport`, writing every step to the
/// run directory's trace.
pub fn run(
    scenario: &Scenario,
    world: &mut dyn World,
    transport: &mut dyn Transport,
    opts: &RunOptions,
) -> anyhow::Result<RunResult> {
    run_tracing_every(scenario, world, transport, opts, 1)
}

/// Runs the scenario in `world` with controllers behind `transport`, writing the run directory;
/// trace.csv holds every `trace_every`-th step and the last, the summary every step.
/// A run that fails still writes summary.json, with `failure` set, from the steps that ran.
pub fn run_tracing_every(
    scenario: &Scenario,
    world: &mut dyn World,
    transport: &mut dyn Transport,
    opts: &RunOptions,
    trace_every: u64,
) -> anyhow::Result<RunResult> {
    std::fs::create_dir_all(&opts.out_dir)
        .with_context(|| format!("creating {}", opts.out_dir.display()))?;
    let mut recorder = Recorder::create(
        &opts.out_dir.join("trace.csv"),
        scenario.recorded(),
        scenario.control_period_s,
        trace_every,
    )?;
    let n = scenario.follower_count();
    let o = &scenario.file.objectives;
    let windows = [summary::windows(o), opts.windows.clone()].concat();
    let mut figures = Figures::new(n, &windows, o.transient_s);
    let mut series = opts.plots.then(|| PlotSeries::new(n));
    let mut events: Vec<EventRecord> = Vec::new();
    let bar = progress_bar(scenario.steps + 1, opts.progress);
    let mut commands = Vec::with_capacity(n);
    let mut radio = RadioMonitor::new(scenario);
    let mut interrupted = false;
    let looped: anyhow::Result<()> = (|| {
        for k in 0..=scenario.steps {
            if opts.stop.load(Ordering::Relaxed) {
                interrupted = true;
                break;
            }
            world.observe()?;
            let obs = world.observation();
            events.extend(obs.events.iter().map(|e| EventRecord {
                step: obs.step(),
                time_s: obs.time_s(),
                event: e.clone(),
            }));
            if obs.finished {
                break;
            }
            transport.exchange(&obs.sensed, &mut commands)?;
            radio.step(obs.step(), &commands)?;
            // Applied before it is recorded: a law inside the world reports its command then.
            world.apply(&mut commands)?;
            for r in recorder.record(world.observation(), &commands)? {
                figures.push(r);
                if let Some(s) = &mut series {
                    s.push(r);
                }
            }
            if k % 256 == 0 {
                bar.set_position(k);
            }
        }
        Ok(())
    })();
    bar.finish_and_clear();
    world.close();
    transport.finish(if looped.is_ok() { "finished" } else { "failed" });
    let digest = recorder.finish();
    let failure = match (&looped, &digest) {
        (Err(e), _) | (Ok(()), Err(e)) => Some(format!("{e:#}")),
        _ => None,
    };
    let stats = transport.stats();
    let summary = Summary::compute(
        &figures,
        o,
        RunFacts {
            scenario: &scenario.file.name,
            law: scenario.law_name.as_deref(),
            backend: world.backend(),
            transport: transport.name(),
            steps_planned: scenario.steps,
            interrupted,
            events,
            late_commands: stats.late_commands,
            rejected_messages: stats.rejected_messages,
            failure,
            trace_sha256: digest.as_ref().ok().cloned(),
            scenario_fingerprint: scenario.fingerprint(),
            trace_every: trace_every.max(1),
            realism_on: !scenario.realism.is_ideal(),
            control_period_s: scenario.control_period_s,
            v2v: radio.counts(),
        },
    );
    write_summary(&summary, &opts.out_dir)?;
    looped?;
    digest?;
    if let Some(s) = &series {
        plots::write_all(
            s,
            &opts.out_dir,
            &format!("{}: spacing errors", scenario.file.name),
        )?;
    }
    Ok(RunResult { summary, figures })
}

/// Writes summary.json.
pub fn write_summary(summary: &Summary, dir: &Path) -> anyhow::Result<()> {
    let path = dir.join("summary.json");
    let text = serde_json::to_string_pretty(summary)?;
    std::fs::write(&path, text + "\n").with_context(|| format!("writing {}", path.display()))
}
