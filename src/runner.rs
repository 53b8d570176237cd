//! The one loop: measure, send, collect, record, apply, advance. The same for every world and transport.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use crate::onboard::radio::RadioMonitor;
use crate::record::animation::{self, Frames};
use crate::record::figures::{Figures, Window};
use crate::record::gains::GainBook;
use crate::record::live::LiveFeed;
use crate::record::manoeuvres::ManoeuvreLog;
use crate::record::series::PlotSeries;
use crate::record::summary::{self, RealTime, RunFacts};
use crate::record::{plots, Recorder, Summary, TraceFormat};
use crate::scenario::tuning::GainEditRecord;
use crate::scenario::Scenario;
use crate::transport::{RunState, Transport};
use crate::world::{EventRecord, Observation, World};

/// How a run is carried out.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Where trace.csv, summary.json and the figures go; None keeps the run in memory.
    pub out_dir: Option<PathBuf>,
    /// trace.csv holds every `trace_every`-th step and the last; the summary is over every step.
    pub trace_every: u64,
    /// Which trace files go into `out_dir`.
    pub trace_format: TraceFormat,
    /// Set by Ctrl-C: the loop stops after the current step and everything recorded is kept.
    pub stop: Arc<AtomicBool>,
    pub progress: bool,
    pub plots: bool,
    /// Also write the spacing-error GIF into each platoon's folder (regardless of `plots`).
    pub animate: bool,
    /// Windows to keep figures on beyond the scenario's (e.g. the envelope's).
    pub windows: Vec<Window>,
    /// Pace the steps at wall-clock speed and count the overruns.
    pub real_time: bool,
}

impl RunOptions {
    /// A run kept in memory: no files, no progress bar, no figures.
    pub fn in_memory(stop: Arc<AtomicBool>) -> Self {
        Self {
            out_dir: None,
            trace_every: 1,
            trace_format: TraceFormat::Csv,
            stop,
            progress: false,
            plots: false,
            animate: false,
            windows: Vec::new(),
            real_time: false,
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

/// Runs the scenario in `world` with controllers behind `transport`: a fleet of one platoon
/// (`run_fleet`), writing into the output directory itself.
pub fn run(
    scenario: &Scenario,
    world: &mut dyn World,
    transport: &mut dyn Transport,
    opts: &RunOptions,
) -> anyhow::Result<RunResult> {
    let mut results = run_fleet(
        std::slice::from_ref(scenario),
        world,
        &mut [transport],
        opts,
    )?;
    Ok(results.remove(0))
}

/// Where platoon `s`'s files go: the output directory, or its folder there in a fleet.
pub fn platoon_dir(out_dir: &Path, s: &Scenario) -> PathBuf {
    match &s.platoon {
        Some(p) => out_dir.join(p),
        None => out_dir.to_path_buf(),
    }
}

/// One platoon's side of the loop: what it records and counts.
struct Member<'a> {
    scenario: &'a Scenario,
    dir: Option<PathBuf>,
    recorder: Recorder,
    figures: Figures,
    series: Option<PlotSeries>,
    frames: Option<Frames>,
    events: Vec<EventRecord>,
    radio: RadioMonitor,
    gains: GainBook,
    gain_edits: Vec<GainEditRecord>,
    /// Follower i's gain requests refused for a full queue (index i - 1).
    gain_requests_overflowed: Vec<u64>,
    /// Frames for watchers, when the transport carries them.
    live: Option<LiveFeed>,
    manoeuvres: ManoeuvreLog,
}

/// How the loop ended, the same for every platoon.
struct Ended {
    /// The loop's error, as text.
    failure: Option<String>,
    interrupted: bool,
    real_time: Option<RealTime>,
}

/// Wall-clock pacing for `--real-time`: each step starts at its instant, and late steps are counted.
struct Pacer {
    start: Instant,
    period: Duration,
    stats: RealTime,
}

impl Pacer {
    fn new(period_s: f64) -> Self {
        Self {
            start: Instant::now(),
            period: Duration::from_secs_f64(period_s),
            stats: RealTime {
                control_period_s: period_s,
                ..RealTime::default()
            },
        }
    }

    /// Waits for step k's instant; returns when step k's work starts.
    fn start_step(&mut self, k: u64) -> Instant {
        let due = self.start + self.period * k as u32;
        let now = Instant::now();
        if now < due {
            // Sleep to within 0.2 ms of the instant, then spin: a sleep overshoots by ~0.1 ms.
            let slack = Duration::from_micros(200);
            if due - now > slack {
                std::thread::sleep(due - now - slack);
            }
            while Instant::now() < due {
                std::hint::spin_loop();
            }
        } else {
            let lag_ms = (now - due).as_secs_f64() * 1e3;
            self.stats.worst_lag_ms = self.stats.worst_lag_ms.max(lag_ms);
        }
        Instant::now()
    }

    fn end_step(&mut self, started: Instant) {
        let took = started.elapsed();
        if took > self.period {
            self.stats.overruns += 1;
        }
        let ms = took.as_secs_f64() * 1e3;
        self.stats.worst_step_ms = self.stats.worst_step_ms.max(ms);
    }
}

/// Runs every platoon in `world` (which holds them, in this order), platoon p's controllers
/// behind `transports[p]`, in lock-step: each step measures every platoon, sends every
/// platoon's data, collects every platoon's commands, applies them and records.
///
/// With an output directory each platoon writes trace.csv (every `trace_every`-th step and the
/// last), summary.json and the figures into `platoon_dir`; a run that fails still writes its
/// summaries, with `failure` set, from the steps that ran. Err only when an output could not be
/// created or a summary written; a failed run is each `RunResult::error`.
pub fn run_fleet(
    platoons: &[Scenario],
    world: &mut dyn World,
    transports: &mut [&mut dyn Transport],
    opts: &RunOptions,
) -> anyhow::Result<Vec<RunResult>> {
    anyhow::ensure!(
        platoons.len() == transports.len() && !platoons.is_empty(),
        "{} platoons for {} transports",
        platoons.len(),
        transports.len()
    );
    let mut members = platoons
        .iter()
        .zip(transports.iter())
        .map(|(s, t)| Member::new(s, opts, t.carries_live()))
        .collect::<anyhow::Result<Vec<_>>>()?;
    // Platoon p's commands of the step at index p, kept across steps.
    let mut commands: Vec<Vec<crate::core::Command>> = platoons
        .iter()
        .map(|s| Vec::with_capacity(s.follower_count()))
        .collect();
    let first = &platoons[0];
    let bar = progress_bar(first.steps + 1, opts.progress);
    let mut pacer = opts.real_time.then(|| Pacer::new(first.control_period_s));
    let mut interrupted = false;
    let looped: anyhow::Result<()> = (|| {
        for k in 0..=first.steps {
            if opts.stop.load(Ordering::Relaxed) {
                interrupted = true;
                break;
            }
            let started = pacer.as_mut().map(|p| p.start_step(k));
            // One platoon that cannot go on ends the run of all: they share the world's clock.
            if !step(world, &mut members, transports, &mut commands)? {
                break;
            }
            if let (Some(p), Some(s)) = (pacer.as_mut(), started) {
                p.end_step(s);
            }
            if k % 256 == 0 {
                bar.set_position(k);
            }
        }
        Ok(())
    })();
    bar.finish_and_clear();
    world.close();
    let state = if looped.is_ok() {
        RunState::Finished
    } else {
        RunState::Failed
    };
    for t in transports.iter_mut() {
        t.finish(state);
    }
    // Every platoon's summary says why the loop failed; the first keeps the error itself.
    let failure = looped.as_ref().err().map(|e| format!("{e:#}"));
    let mut error = looped.err();
    let real_time = pacer.map(|p| p.stats);
    let ended = Ended {
        failure,
        interrupted,
        real_time,
    };
    members
        .into_iter()
        .zip(transports.iter())
        .map(|(m, t)| {
            let error = ended
                .failure
                .as_ref()
                .map(|f| error.take().unwrap_or_else(|| anyhow::anyhow!("{f}")));
            m.finish(&ended, error, world.backend(), &**t, opts)
        })
        .collect()
}

/// One lock-step of every platoon: measure, send, collect the commands, apply them, record.
/// False, before anything is sent, when a platoon has finished.
fn step(
    world: &mut dyn World,
    members: &mut [Member],
    transports: &mut [&mut dyn Transport],
    commands: &mut [Vec<crate::core::Command>],
) -> anyhow::Result<bool> {
    world.observe()?;
    let observations = world.observations();
    let mut finished = false;
    for (m, obs) in members.iter_mut().zip(observations) {
        m.events.extend(obs.events.iter().map(|e| EventRecord {
            step: obs.step(),
            time_s: obs.time_s(),
            event: e.clone(),
        }));
        finished |= obs.finished;
    }
    if finished {
        return Ok(false);
    }
    for ((m, t), obs) in members
        .iter()
        .zip(transports.iter_mut())
        .zip(observations)
        .filter(moving)
    {
        t.send(&obs.sensed).map_err(|e| named(m, e))?;
    }
    for (((m, t), c), obs) in members
        .iter_mut()
        .zip(transports.iter_mut())
        .zip(commands.iter_mut())
        .zip(observations)
        .filter(moving)
    {
        t.receive(&obs.sensed, c).map_err(|e| named(m, e))?;
        m.radio.step(obs.step(), c)?;
    }
    // Applied before it is recorded: a law inside the world reports its command then.
    world.apply(commands)?;
    for (((m, c), t), obs) in members
        .iter_mut()
        .zip(commands.iter())
        .zip(transports.iter_mut())
        .zip(world.observations())
        .filter(moving)
    {
        m.record(obs, c, &mut **t).map_err(|e| named(m, e))?;
    }
    Ok(true)
}

/// `e` with the platoon of `m` named, in a fleet.
fn named(m: &Member, e: anyhow::Error) -> anyhow::Error {
    match &m.scenario.platoon {
        Some(p) => e.context(format!("platoon {p}")),
        None => e,
    }
}

/// For the loop's filters: a platoon that has not departed yet exchanges and records nothing.
fn moving<T>((_, obs): &(T, &Observation)) -> bool {
    !obs.waiting
}

impl<'a> Member<'a> {
    fn new(scenario: &'a Scenario, opts: &RunOptions, live: bool) -> anyhow::Result<Self> {
        let dir = opts.out_dir.as_ref().map(|d| platoon_dir(d, scenario));
        if let Some(dir) = &dir {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let recorded = crate::assemble::recorded(scenario);
        let law_limits = recorded.iter().map(|f| f.law_limits).collect();
        let recorder = Recorder::create(
            dir.as_deref(),
            opts.trace_format,
            recorded,
            scenario.control_period_s,
            opts.trace_every,
        )?;
        let n = scenario.follower_count();
        let o = &scenario.sections.objectives;
        let windows = [summary::windows(o), opts.windows.clone()].concat();
        Ok(Self {
            scenario,
            figures: Figures::new(n, &windows, o.transient_s).with_law_limits(law_limits),
            series: (opts.plots && dir.is_some()).then(|| PlotSeries::new(n)),
            frames: (opts.animate && dir.is_some()).then(|| Frames::new(n, scenario.steps)),
            dir,
            recorder,
            events: Vec::new(),
            radio: crate::assemble::radio_monitor(scenario),
            gains: GainBook::new(scenario),
            gain_edits: Vec::new(),
            gain_requests_overflowed: vec![0; n],
            live: live.then(|| LiveFeed::new(scenario.control_period_s, scenario.steps, n)),
            manoeuvres: ManoeuvreLog::new(&scenario.sections.manoeuvres, n),
        })
    }

    fn record(
        &mut self,
        obs: &Observation,
        commands: &[crate::core::Command],
        transport: &mut dyn Transport,
    ) -> anyhow::Result<()> {
        let rows = self.recorder.record(obs, commands)?;
        self.manoeuvres
            .push(obs.step(), obs.time_s(), &obs.events, rows);
        let log = &self.manoeuvres;
        self.figures.exempt_from_delta(|i| log.exempt(i));
        for r in rows {
            self.figures.push(r);
            if let Some(s) = &mut self.series {
                s.push(r);
            }
        }
        if let Some(f) = &mut self.frames {
            f.push(rows);
        }
        if commands.iter().any(|c| c.gain_edit.is_some()) {
            let edits = self.gains.take(obs.step(), obs.time_s(), commands);
            self.gain_edits.extend(edits);
        }
        for (count, c) in self.gain_requests_overflowed.iter_mut().zip(commands) {
            *count += u64::from(c.gain_requests_overflowed);
        }
        if let Some(feed) = &mut self.live {
            if let Some(frame) = feed.push(rows, &self.gains) {
                transport.publish_live(frame)?;
                feed.sent();
            }
        }
        Ok(())
    }

    /// The platoon's summary (written with its figures when it has a folder); `looped` is the
    /// loop's error when it failed.
    fn finish(
        mut self,
        ended: &Ended,
        looped: Option<anyhow::Error>,
        backend: &str,
        transport: &dyn Transport,
        opts: &RunOptions,
    ) -> anyhow::Result<RunResult> {
        let scenario = self.scenario;
        let digest = self.recorder.finish();
        let digests = digest.as_ref().cloned().unwrap_or_default();
        let failure = match (&ended.failure, &digest) {
            (Some(f), _) => Some(f.clone()),
            (None, Err(e)) => Some(format!("{e:#}")),
            _ => None,
        };
        let stats = transport.stats();
        let o = &scenario.sections.objectives;
        let summary = Summary::compute(
            &self.figures,
            o,
            RunFacts {
                scenario: &scenario.name,
                fleet: scenario.fleet.as_deref(),
                law: scenario.law_name.as_deref(),
                backend,
                transport: transport.name(),
                departure: (scenario.depart_step > 0).then_some(summary::Departure {
                    step: scenario.depart_step,
                    time_s: scenario.depart_step as f64 * scenario.control_period_s,
                }),
                steps_planned: scenario.steps + 1,
                interrupted: ended.interrupted,
                events: self.events,
                late_commands: stats.late_commands,
                rejected_messages: stats.rejected_messages,
                foreign_commands: stats.foreign_commands,
                failure,
                trace_sha256: digests.csv,
                trace_parquet_sha256: digests.parquet,
                scenario_fingerprint: scenario.fingerprint(),
                trace_every: opts.trace_every.max(1),
                realism_on: !scenario.realism.is_ideal(),
                supervisor_on: scenario.realism.supervisor.is_some(),
                control_period_s: scenario.control_period_s,
                v2v: self.radio.counts(),
                real_time: ended.real_time,
                lock_step: transport.waits(),
                gain_edits: self.gain_edits,
                gain_requests_overflowed: self.gain_requests_overflowed,
                manoeuvres: self.manoeuvres.finish(),
            },
        );
        let error = looped.or(digest.err());
        if let Some(dir) = &self.dir {
            write_summary(&summary, dir)?;
            if let (Some(s), None) = (&self.series, &error) {
                plots::write_all(s, dir, &format!("{}: spacing errors", scenario.name))?;
            }
            if let (Some(f), None) = (&self.frames, &error) {
                let from_s = scenario.sections.objectives.transient_s;
                animation::write(f, &dir.join(animation::FILE), &scenario.name, from_s)?;
            }
        }
        Ok(RunResult {
            summary,
            figures: self.figures,
            error,
        })
    }
}

/// Writes summary.json.
pub fn write_summary(summary: &Summary, dir: &Path) -> anyhow::Result<()> {
    let path = dir.join("summary.json");
    let text = serde_json::to_string_pretty(summary)?;
    std::fs::write(&path, text + "\n").with_context(|| format!("writing {}", path.display()))
}
