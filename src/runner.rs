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
    /// Where trace.csv, summary.json and the figures go; None keeps the run in memory.
    pub out_dir: Option<PathBuf>,
    /// trace.csv holds every `trace_every`-th step and the last; the summary is over every step.
    pub trace_every: u64,
    /// Set by Ctrl-C: the loop stops after the current step and everything recorded is kept.
    pub stop: Arc<AtomicBool>,
    pub progress: bool,
    pub plots: bool,
    /// Windows to keep figures on beyond the scenario's (e.g. the envelope's).
    pub windows: Vec<Window>,
}

impl RunOptions {
    /// A run kept in memory: no files, no progress bar, no figures.
    pub fn in_memory(stop: Arc<AtomicBool>) -> Self {
        Self {
            out_dir: None,
            trace_every: 1,
            stop,
            progress: false,
            plots: false,
            windows: Vec::new(),
        }
    }

    /// A run writing every step into `dir`, without a progress bar or figures.
    pub fn into_dir(dir: &Path) -> Self {
        Self {
            out_dir: Some(dir.to_path_buf()),
            ..Self::in_memory(Arc::default())
        }
    }
}

/// What a run that started left behind, whether it finished, was interrupted or failed.
pub struct RunResult {
    pub summary: Summary,
    pub figures: Figures,
    /// Why the run failed; its summary says so too.
    pub error: Option<anyhow::Error>,
}

impl RunResult {
    /// The result of a run that did not fail, else its error.
    pub fn ok(mut self) -> anyhow::Result<Self> {
        match self.error.take() {
            Some(e) => Err(e),
            None => Ok(self),
        }
    }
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

/// Runs the scenario in `world` with controllers behind `transport`. With an output directory it
/// writes trace.csv (every `trace_every`-th step and the last), summary.json and the figures;
/// a run that fails still writes its summary, with `failure` set, from the steps that ran.
/// Err only when the output could not be created or the summary written; a failed run is
/// `RunResult::error`.
pub fn run(
    scenario: &Scenario,
    world: &mut dyn World,
    transport: &mut dyn Transport,
    opts: &RunOptions,
) -> anyhow::Result<RunResult> {
    if let Some(dir) = &opts.out_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let trace_path = opts.out_dir.as_ref().map(|d| d.join("trace.csv"));
    let mut recorder = Recorder::create(
        trace_path.as_deref(),
        scenario.recorded(),
        scenario.control_period_s,
        opts.trace_every,
    )?;
    let n = scenario.follower_count();
    let o = &scenario.file.objectives;
    let windows = [summary::windows(o), opts.windows.clone()].concat();
    let mut figures = Figures::new(n, &windows, o.transient_s);
    let mut series = (opts.plots && opts.out_dir.is_some()).then(|| PlotSeries::new(n));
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
            trace_sha256: digest.as_ref().ok().cloned().flatten(),
            scenario_fingerprint: scenario.fingerprint(),
            trace_every: opts.trace_every.max(1),
            realism_on: !scenario.realism.is_ideal(),
            control_period_s: scenario.control_period_s,
            v2v: radio.counts(),
        },
    );
    let error = looped.err().or(digest.err());
    if let Some(dir) = &opts.out_dir {
        write_summary(&summary, dir)?;
        if let (Some(s), None) = (&series, &error) {
            plots::write_all(s, dir, &format!("{}: spacing errors", scenario.file.name))?;
        }
    }
    Ok(RunResult {
        summary,
        figures,
        error,
    })
}

/// Writes summary.json.
pub fn write_summary(summary: &Summary, dir: &Path) -> anyhow::Result<()> {
    let path = dir.join("summary.json");
    let text = serde_json::to_string_pretty(summary)?;
    std::fs::write(&path, text + "\n").with_context(|| format!("writing {}", path.display()))
}
