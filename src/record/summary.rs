//! summary.json: envelope figures per follower and overall, trigger statistics and safety events.

use serde::{Deserialize, Serialize};

use std::collections::BTreeMap;

use super::comfort::Comfort;
use super::figures::{max_nan, min_nan, Figures, RealismTally, Window};
use super::supervisor::Interventions;
use crate::core::anti_windup::ForceLimits;
use crate::core::law::LawName;
use crate::onboard::radio::LinkCounts;
use crate::scenario::file::ObjectivesSection;
use crate::scenario::tuning::GainEditRecord;
use crate::world::{EventRecord, WorldEvent};

/// max|e| over a time window; null when the run recorded no sample in it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindowFigure {
    pub from_s: f64,
    pub to_s: f64,
    pub max_abs_error_m: Option<f64>,
}

/// serde_json writes a non-finite figure as null: it reads back as NaN, which holds no bound.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// One follower's figures (or the overall worst, with `vehicle` = 0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FollowerFigures {
    /// The follower's number; absent for the platoon's overall figures.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicle: Option<u32>,
    /// The follower's law (null for the overall figures).
    pub law: Option<LawName>,
    /// Over the law's own spacing error.
    #[serde(deserialize_with = "nan_if_null")]
    pub max_abs_error_m: f64,
    /// max|e| where |e| <= δ is judged: outside the manoeuvres that move this follower's gap
    /// (`delta_exempt`); max_abs_error_m without manoeuvres.
    #[serde(default, deserialize_with = "nan_if_null")]
    pub judged_max_abs_error_m: f64,
    pub windows: Vec<WindowFigure>,
    #[serde(deserialize_with = "nan_if_null")]
    pub min_gap_m: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub max_abs_force_n: f64,
    /// ESO triggering instants; null for laws without an event-triggered observer.
    pub triggers: Option<u64>,
    /// 1 - triggers/steps: the share of time-triggered ESO updates saved.
    pub updates_saved_share: Option<f64>,
    /// Smallest time between triggers after the transient; null when fewer than two triggers.
    pub min_inter_event_s_after_transient: Option<f64>,
    pub held_commands: u64,
    /// Commands by status (its name in trace.csv), e.g. {"ok": 15001}.
    #[serde(default)]
    pub commands_by_status: BTreeMap<String, u64>,
    /// Samples saturated, missing, degraded or with the controller down.
    #[serde(default)]
    pub realism: RealismTally,
    /// The follower's V2V receptions, over the links its law reads.
    #[serde(default)]
    pub v2v: LinkCounts,
    /// What the law asks of the car after the transient (the worst follower's, overall).
    #[serde(default)]
    pub comfort: Comfort,
    /// The law's own bounds on its force, if it limits it (null overall).
    #[serde(default)]
    pub law_force_limits: Option<ForceLimits>,
    /// What the safety supervisor did to its commands; absent without `[supervisor]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub supervisor: Option<Interventions>,
}

/// What the leader did, from its samples: the largest |acceleration| and |jerk| (the jerk
/// between successive samples); null when no leader sample was recorded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LeaderFigures {
    pub max_abs_accel_mps2: Option<f64>,
    pub max_abs_jerk_mps3: Option<f64>,
}

/// What realism did over the run, summed over the followers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RealismSummary {
    pub saturated_steps: u64,
    pub missing_sensor_samples: u64,
    /// Time spent in degraded CACC's degraded mode, s (summed over followers).
    pub degraded_s: f64,
    /// Time with a controller down, on its fallback, s (summed over followers).
    pub controller_down_s: f64,
    pub v2v_beacons: u64,
    pub v2v_lost: u64,
    pub v2v_late: u64,
    pub v2v_delivered: u64,
}

/// The run as a whole.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub scenario: String,
    /// The fleet the platoon ran in (its scenario is the platoon's name there); absent for a lone platoon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fleet: Option<String>,
    /// The `[comparison.laws]` entry the run used (`--law`), if any.
    pub law: Option<String>,
    pub backend: String,
    pub transport: String,
    /// When a fleet's platoon entered the world, if later than its start: its steps and times
    /// (trace, windows, events) count from there.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub departure: Option<Departure>,
    /// Steps recorded and planned, each counting step 0: a run of `steps` steps plans steps + 1.
    pub steps_recorded: u64,
    pub steps_planned: u64,
    pub completed: bool,
    pub interrupted: bool,
    pub delta_m: f64,
    pub eps_m: f64,
    pub settle_window_s: [f64; 2],
    /// `[objectives] transient_s`: the comfort figures and inter-event times start there.
    #[serde(default)]
    pub transient_s: f64,
    pub delta_held: bool,
    pub eps_held_on_settle_window: bool,
    pub collisions: Vec<EventRecord>,
    /// Of the collisions, those an ideal brake avoids (`avoidable_by_ideal_brake`): the law's.
    #[serde(default)]
    pub collisions_avoidable: usize,
    pub teleports: Vec<EventRecord>,
    pub other_events: Vec<EventRecord>,
    pub late_commands: u64,
    pub rejected_messages: u64,
    /// Of the rejected messages, commands not from the session that claims their follower.
    #[serde(default)]
    pub foreign_commands: u64,
    pub followers: Vec<FollowerFigures>,
    pub overall: FollowerFigures,
    #[serde(default)]
    pub leader: LeaderFigures,
    /// Where |e| <= δ is not judged: a manoeuvre's followers while it runs.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub delta_exempt: Vec<DeltaExemption>,
    /// No collision, no teleport, run completed, every manoeuvre completed, delta and eps held.
    pub ok: bool,
    /// Why `ok` is false, one line per criterion that failed; empty when ok.
    #[serde(default)]
    pub reasons: Vec<String>,
    /// Why the run failed (its error); null when it ran to its end or was interrupted.
    pub failure: Option<String>,
    /// SHA-256 of trace.csv's bytes, hex; null when trace.csv could not be finished or was
    /// not written (`--trace-format parquet`).
    pub trace_sha256: Option<String>,
    /// SHA-256 of trace.parquet's bytes, hex; absent when it was not written (or could not be
    /// finished).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trace_parquet_sha256: Option<String>,
    /// `Scenario::fingerprint` of the scenario (under its comparison law) that made the run.
    pub scenario_fingerprint: String,
    /// trace.csv holds every `trace_every`-th step and the last; the figures are over every step.
    pub trace_every: u64,
    /// Null when the scenario keeps the paper's assumptions (no realism table).
    #[serde(default)]
    pub realism: Option<RealismSummary>,
    /// Each `[[manoeuvres]]` entry's states, outcome and figures; absent without manoeuvres.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub manoeuvres: Vec<super::manoeuvres::ManoeuvreReport>,
    /// How a `--real-time` run kept to the wall clock; absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub real_time: Option<RealTime>,
    /// Where the Zenoh bridge's lock-step loop spent its time, the observers' share apart; absent
    /// on the local transport.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lock_step: Option<LockStepWaits>,
    /// Every gain edit a controller handled, taken or refused, with its step.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gain_edits: Vec<GainEditRecord>,
    /// Follower i's live gain requests (index i - 1) refused because the queue was full (64 waiting);
    /// absent when there were none.
    #[serde(default, skip_serializing_if = "none_overflowed")]
    pub gain_requests_overflowed: Vec<u64>,
}

fn none_overflowed(v: &[u64]) -> bool {
    v.iter().all(|&n| n == 0)
}

/// A follower on which |e| <= δ is not judged over a manoeuvre's span: the manoeuvre moves its gap.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeltaExemption {
    pub follower: usize,
    /// The manoeuvre, as in summary.json's `manoeuvres[].index`.
    pub manoeuvre: usize,
    pub from_s: f64,
    pub to_s: f64,
}

/// A fleet platoon's entry into the world, on the world's clock.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Departure {
    pub step: u64,
    pub time_s: f64,
}

/// Where a bridge's lock-step loop spent its time over a run (wall clock, so the machine's load
/// moves it), and how often serving the observers made it block, which the load does not.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LockStepWaits {
    pub steps: u64,
    /// From the step's last measurement put to its last command in (or the deadline).
    pub waiting_for_controllers_s: f64,
    /// Encoding and putting the observers' copies and live frames, and matching their
    /// subscriptions; a step's copies count as a section only when an observer wants one.
    pub observer_work_s: f64,
    /// Of that, the thread's own CPU time (getrusage, µs resolution); the rest it was preempted or blocked.
    pub observer_cpu_s: f64,
    pub observer_sections: u64,
    /// Observer sections in which the loop's thread blocked (a voluntary context switch), and their time.
    pub observer_blocked_sections: u64,
    pub observer_blocked_s: f64,
    pub observer_longest_section_ms: f64,
    /// How long Zenoh waits before it drops a copy on a congested link, µs (the session's setting).
    pub wait_before_drop_us: u64,
}

/// Pacing of a run at wall-clock speed (`--real-time`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RealTime {
    pub control_period_s: f64,
    /// Steps whose work (measure, exchange, apply, record) took longer than the control period.
    pub overruns: u64,
    /// The longest step's work, ms.
    pub worst_step_ms: f64,
    /// The furthest a step started behind its wall-clock instant, ms.
    pub worst_lag_ms: f64,
}

/// The windows the summary needs figures on: the objectives' windows and the settle window.
pub fn windows(o: &ObjectivesSection) -> Vec<Window> {
    o.windows_s
        .iter()
        .chain(std::iter::once(&o.settle_window_s))
        .map(|w| Some(*w))
        .collect()
}

fn figures(vehicle: u32, fig: &Figures, o: &ObjectivesSection) -> FollowerFigures {
    let f = &fig.followers[vehicle as usize - 1];
    let whole = fig.whole(vehicle);
    FollowerFigures {
        vehicle: Some(vehicle),
        law: f.law,
        max_abs_error_m: whole.peak_abs_error_m.map_or(0.0, |p| p.0),
        judged_max_abs_error_m: f.judged_peak_abs_error_m.map_or(0.0, |p| p.0),
        windows: o
            .windows_s
            .iter()
            .map(|w| WindowFigure {
                from_s: w[0],
                to_s: w[1],
                max_abs_error_m: fig.on(vehicle, Some(*w)).peak_abs_error_m.map(|p| p.0),
            })
            .collect(),
        min_gap_m: whole.min_gap_m.map_or(f64::INFINITY, |p| p.0),
        max_abs_force_n: whole.peak_abs_force_n.map_or(0.0, |p| p.0),
        triggers: fig.triggers(vehicle, None),
        updates_saved_share: fig.saved_share(vehicle, None),
        min_inter_event_s_after_transient: f.min_inter_event_s_after_transient,
        held_commands: f.held_commands,
        commands_by_status: f.commands_by_status.clone(),
        realism: f.realism,
        v2v: LinkCounts::default(),
        comfort: whole.comfort.comfort(),
        law_force_limits: fig.law_limits(vehicle),
        supervisor: None,
    }
}

/// Each manoeuvre's δ-exempt followers over the time it ran (to `end_s` if it never ended).
fn exemptions(
    manoeuvres: &[super::manoeuvres::ManoeuvreReport],
    end_s: f64,
) -> Vec<DeltaExemption> {
    let mut out = Vec::new();
    for m in manoeuvres {
        let Some([from_s, to_s]) = m.span_s(end_s) else {
            continue;
        };
        out.extend(
            m.delta_exempt_followers
                .iter()
                .map(|&follower| DeltaExemption {
                    follower,
                    manoeuvre: m.index,
                    from_s,
                    to_s,
                }),
        );
    }
    out
}

/// The realism counts of the worst follower's figures; times from steps of `control_period_s`.
fn realism(overall: &FollowerFigures, control_period_s: f64) -> RealismSummary {
    let (r, v, dt) = (&overall.realism, &overall.v2v, control_period_s);
    RealismSummary {
        saturated_steps: r.saturated,
        missing_sensor_samples: r.missing_gap
            + r.missing_preceding_speed
            + r.missing_speed
            + r.missing_accel,
        degraded_s: r.degraded as f64 * dt,
        controller_down_s: r.controller_down as f64 * dt,
        v2v_beacons: v.beacons,
        v2v_lost: v.lost,
        v2v_late: v.late,
        v2v_delivered: v.delivered,
    }
}

/// The world's events split into collisions, teleports and the others, each in order.
fn by_kind(events: Vec<EventRecord>) -> (Vec<EventRecord>, Vec<EventRecord>, Vec<EventRecord>) {
    let (mut collisions, mut teleports, mut others) = (Vec::new(), Vec::new(), Vec::new());
    for e in events {
        match e.event {
            WorldEvent::Collision { .. } => collisions.push(e),
            WorldEvent::Teleport { .. } => teleports.push(e),
            _ => others.push(e),
        }
    }
    (collisions, teleports, others)
}

/// Whether collision `e` is one the ideal brake would have avoided.
fn avoidable(e: &EventRecord) -> bool {
    matches!(
        e.event,
        WorldEvent::Collision {
            avoidable_by_ideal_brake: Some(true),
            ..
        }
    )
}

/// A table line's name: the follower's number, or `all` for the platoon's overall figures.
fn line_name(f: &FollowerFigures) -> String {
    f.vehicle
        .map_or_else(|| "all".to_string(), |i| i.to_string())
}

/// `x` and `y` combined by `f`, or whichever is present.
fn either(x: Option<f64>, y: Option<f64>, f: fn(f64, f64) -> f64) -> Option<f64> {
    match (x, y) {
        (Some(a), Some(b)) => Some(f(a, b)),
        (a, b) => a.or(b),
    }
}

/// The worst of every follower's figures; a NaN follower makes the overall figure NaN.
fn worst(all: &[FollowerFigures]) -> FollowerFigures {
    let mut w = all[0].clone();
    w.vehicle = None;
    w.law = None;
    w.law_force_limits = None;
    for f in &all[1..] {
        w.max_abs_error_m = max_nan(w.max_abs_error_m, f.max_abs_error_m);
        w.judged_max_abs_error_m = max_nan(w.judged_max_abs_error_m, f.judged_max_abs_error_m);
        for (a, b) in w.windows.iter_mut().zip(&f.windows) {
            a.max_abs_error_m = either(a.max_abs_error_m, b.max_abs_error_m, max_nan);
        }
        w.min_gap_m = min_nan(w.min_gap_m, f.min_gap_m);
        w.max_abs_force_n = max_nan(w.max_abs_force_n, f.max_abs_force_n);
        w.triggers = w.triggers.zip(f.triggers).map(|(a, b)| a + b);
        w.held_commands += f.held_commands;
        for (k, n) in &f.commands_by_status {
            *w.commands_by_status.entry(k.clone()).or_insert(0) += n;
        }
        w.realism.add(&f.realism);
        w.v2v.add(&f.v2v);
        w.comfort = w.comfort.worst_with(&f.comfort);
        w.supervisor = w.supervisor.zip(f.supervisor).map(|(a, b)| a.add(&b));
        w.min_inter_event_s_after_transient = either(
            w.min_inter_event_s_after_transient,
            f.min_inter_event_s_after_transient,
            min_nan,
        );
    }
    w.updates_saved_share = all
        .iter()
        .map(|f| f.updates_saved_share)
        .sum::<Option<f64>>()
        .map(|x| x / all.len() as f64);
    w
}

/// Everything the summary needs beyond the trace.
pub struct RunFacts<'a> {
    pub scenario: &'a str,
    pub fleet: Option<&'a str>,
    pub law: Option<&'a str>,
    pub backend: &'a str,
    pub transport: &'a str,
    pub departure: Option<Departure>,
    /// Steps the run plans, step 0 counted (steps + 1), as `steps_recorded` counts them.
    pub steps_planned: u64,
    pub interrupted: bool,
    /// Every world event, in the order seen.
    pub events: Vec<EventRecord>,
    pub late_commands: u64,
    pub rejected_messages: u64,
    pub foreign_commands: u64,
    /// Why the run failed (its error), None when it ran to its end or was interrupted.
    pub failure: Option<String>,
    /// SHA-256 of each trace file, hex; None for one not written or not finished.
    pub trace_sha256: Option<String>,
    pub trace_parquet_sha256: Option<String>,
    pub scenario_fingerprint: String,
    pub trace_every: u64,
    /// Whether the scenario has a realism table.
    pub realism_on: bool,
    /// Whether the followers run under the safety supervisor.
    pub supervisor_on: bool,
    pub control_period_s: f64,
    /// Follower i's V2V receptions at index i - 1.
    pub v2v: Vec<LinkCounts>,
    pub real_time: Option<RealTime>,
    pub lock_step: Option<LockStepWaits>,
    pub gain_edits: Vec<GainEditRecord>,
    /// Follower i's gain requests refused for a full queue, at index i - 1.
    pub gain_requests_overflowed: Vec<u64>,
    pub manoeuvres: Vec<super::manoeuvres::ManoeuvreReport>,
}

impl Summary {
    /// Steps recorded on the world's clock: a fleet's platoon that departed later counts its
    /// own steps from its departure.
    pub fn world_steps_recorded(&self) -> u64 {
        self.steps_recorded + self.departure.map_or(0, |d| d.step)
    }

    /// The summary of a run's figures (on `windows(o)`) against the scenario's objectives.
    pub fn compute(fig: &Figures, o: &ObjectivesSection, facts: RunFacts) -> Self {
        let mut followers: Vec<FollowerFigures> = (1..=fig.followers.len() as u32)
            .map(|i| figures(i, fig, o))
            .collect();
        for (f, v2v) in followers.iter_mut().zip(&facts.v2v) {
            f.v2v = *v2v;
        }
        if facts.supervisor_on {
            for f in &mut followers {
                let i = f.vehicle.expect("a follower's figures");
                f.supervisor = Some(fig.whole(i).supervisor.interventions());
            }
        }
        let overall = worst(&followers);
        let realism = facts
            .realism_on
            .then(|| realism(&overall, facts.control_period_s));
        // NaN compares false: a NaN figure holds no bound.
        let delta_held = overall.judged_max_abs_error_m <= o.delta_m;
        let end_s = fig.end_time_s().unwrap_or(0.0);
        let delta_exempt = exemptions(&facts.manoeuvres, end_s);
        // With manoeuvres, a vehicle that is not a member over the window has no error there.
        let exempt = !facts.manoeuvres.is_empty();
        let eps_held_on_settle_window = (1..=fig.followers.len() as u32).all(|i| {
            match fig.on(i, Some(o.settle_window_s)).peak_abs_error_m {
                Some((e, _)) => e <= o.eps_m,
                None => exempt,
            }
        });
        let completed = facts.failure.is_none() && fig.steps == facts.steps_planned;
        let (collisions, teleports, other_events) = by_kind(facts.events);
        let mut summary = Self {
            scenario: facts.scenario.to_string(),
            fleet: facts.fleet.map(String::from),
            law: facts.law.map(String::from),
            backend: facts.backend.to_string(),
            transport: facts.transport.to_string(),
            departure: facts.departure,
            steps_recorded: fig.steps,
            steps_planned: facts.steps_planned,
            completed,
            interrupted: facts.interrupted,
            delta_m: o.delta_m,
            eps_m: o.eps_m,
            settle_window_s: o.settle_window_s,
            transient_s: o.transient_s,
            delta_held,
            eps_held_on_settle_window,
            delta_exempt,
            ok: false,
            reasons: Vec::new(),
            collisions_avoidable: collisions.iter().filter(|e| avoidable(e)).count(),
            collisions,
            teleports,
            other_events,
            late_commands: facts.late_commands,
            rejected_messages: facts.rejected_messages,
            foreign_commands: facts.foreign_commands,
            failure: facts.failure,
            trace_sha256: facts.trace_sha256,
            trace_parquet_sha256: facts.trace_parquet_sha256,
            scenario_fingerprint: facts.scenario_fingerprint,
            trace_every: facts.trace_every,
            realism,
            real_time: facts.real_time,
            lock_step: facts.lock_step,
            manoeuvres: facts.manoeuvres,
            gain_edits: facts.gain_edits,
            gain_requests_overflowed: facts.gain_requests_overflowed,
            followers,
            overall,
            leader: LeaderFigures {
                max_abs_accel_mps2: fig.leader.peak_abs_accel_mps2.map(|p| p.0),
                max_abs_jerk_mps3: fig.leader.peak_abs_jerk_mps3.map(|p| p.0),
            },
        };
        summary.reasons = summary.why_not_ok();
        summary.ok = summary.reasons.is_empty();
        summary
    }

    /// Each criterion of `ok` that failed, with what failed it.
    fn why_not_ok(&self) -> Vec<String> {
        let mut why = Vec::new();
        if let Some(f) = &self.failure {
            why.push(format!("the run failed: {f}"));
        } else if self.interrupted {
            why.push("the run was interrupted".to_string());
        } else if !self.completed {
            why.push(format!(
                "{} of {} steps recorded",
                self.steps_recorded, self.steps_planned
            ));
        }
        if !self.delta_held {
            let over = self.followers.iter().filter(|f| {
                f.judged_max_abs_error_m.is_nan() || f.judged_max_abs_error_m > self.delta_m
            });
            let list: Vec<String> = over
                .map(|f| {
                    let i = f.vehicle.unwrap_or(0);
                    format!("follower {i} {:.4} m", f.judged_max_abs_error_m)
                })
                .collect();
            let apart = if self.delta_exempt.is_empty() {
                ""
            } else {
                " outside the manoeuvres"
            };
            why.push(format!(
                "|e| > delta = {} m{apart}: {}",
                self.delta_m,
                list.join(", ")
            ));
        }
        if !self.eps_held_on_settle_window {
            why.push(format!(
                "|e| > eps = {} m on [{}, {}] s",
                self.eps_m, self.settle_window_s[0], self.settle_window_s[1]
            ));
        }
        for (what, events) in [
            ("collision", &self.collisions),
            ("teleport", &self.teleports),
        ] {
            if let Some(first) = events.first() {
                why.push(format!(
                    "{} {what}(s), the first at {} s: {}",
                    events.len(),
                    first.time_s,
                    first.event
                ));
            }
        }
        for m in self.manoeuvres.iter().filter(|m| !m.completed) {
            let f = m.failure.as_deref().unwrap_or("it did not complete");
            why.push(format!("manoeuvres[{}] ({}) failed: {f}", m.index, m.kind));
        }
        why
    }

    /// What the safety supervisor did to each follower's commands, for the terminal.
    fn supervisor_table(&self) -> String {
        let mut out = format!(
            "supervisor:{:<14}{:>14}{:>14}{:>12}{:>18}\n",
            "", "interventions", "intervened s", "longest s", "largest change N"
        );
        for f in self.followers.iter().chain(std::iter::once(&self.overall)) {
            let Some(i) = f.supervisor else { continue };
            let name = line_name(f);
            out += &format!(
                "{:<25}{:>14}{:>14.3}{:>12.3}{:>18.1}\n",
                name, i.interventions, i.intervened_s, i.longest_s, i.largest_change_n
            );
        }
        out
    }

    /// What each law asks of its car after the transient, for the terminal.
    fn comfort_table(&self) -> String {
        let mut out = format!(
            "comfort after {} s: {:<5}{:>11}{:>11}{:>11}{:>11}{:>10}{:>10}{:>12}{:>11}\n",
            self.transient_s,
            "",
            "rms jerk",
            "max jerk",
            "jerk 1 s",
            "decel 2 s",
            "on law",
            "on act.",
            "reversals",
            "rms u N"
        );
        let num = |x: Option<f64>, d: usize| x.map_or("-".into(), |x| format!("{x:.d$}"));
        let pct = |x: Option<f64>| x.map_or("-".into(), |x| format!("{:.1}%", 100.0 * x));
        for f in self.followers.iter().chain(std::iter::once(&self.overall)) {
            let c = &f.comfort;
            let name = line_name(f);
            out += &format!(
                "{:<24}{:>11}{:>11}{:>11}{:>11}{:>10}{:>10}{:>12}{:>11}\n",
                name,
                num(c.rms_jerk_mps3, 3),
                num(c.peak_abs_jerk_mps3, 2),
                num(c.max_abs_jerk_1s_mps3, 3),
                num(c.max_decel_2s_mps2, 3),
                pct(c.on_law_limits_share),
                pct(c.on_actuator_limits_share),
                num(c.force_reversals_per_s, 2),
                num(c.rms_force_n, 1),
            );
        }
        out + "  (jerk m/s^3, ISO 15622's jerk over 1 s and deceleration over 2 s m/s^2, reversals of the force's sign per s)\n"
    }

    /// A plain-text envelope table for the terminal.
    pub fn table(&self) -> String {
        let mut out = format!(
            "{:<9} {:<11}{:>10} {}{:>9} {:>9} {:>8} {:>12}\n",
            "follower",
            "law",
            "max|e| m",
            self.overall
                .windows
                .iter()
                .map(|w| format!("{:>13}", format!("[{},{}] s", w.from_s, w.to_s)))
                .collect::<String>(),
            "min gap",
            "triggers",
            "saved",
            "max|u| N"
        );
        for f in self.followers.iter().chain(std::iter::once(&self.overall)) {
            let name = line_name(f);
            out += &format!(
                "{:<9} {:<11}{:>10.4} {}{:>9.3} {:>9} {:>8} {:>12.4e}\n",
                name,
                f.law.map_or("", LawName::as_str),
                f.max_abs_error_m,
                f.windows
                    .iter()
                    .map(|w| match w.max_abs_error_m {
                        Some(e) => format!("{e:>13.4}"),
                        None => format!("{:>13}", "-"),
                    })
                    .collect::<String>(),
                f.min_gap_m,
                f.triggers.map_or("-".into(), |n| n.to_string()),
                f.updates_saved_share
                    .map_or("-".into(), |x| format!("{:.2}%", 100.0 * x)),
                f.max_abs_force_n
            );
        }
        out += &self.comfort_table();
        if self.overall.supervisor.is_some() {
            out += &self.supervisor_table();
        }
        out += &self.manoeuvre_lines();
        out += &format!(
            "steps: {}/{}{}; |e| <= delta = {} m {}: {}; |e| <= eps = {} m on [{}, {}] s: {}; collisions: {} ({} the law's); teleports: {}\n",
            self.steps_recorded,
            self.steps_planned,
            if self.interrupted { " (interrupted)" } else { "" },
            self.delta_m,
            if self.delta_exempt.is_empty() { "throughout" } else { "outside the manoeuvres above" },
            self.delta_held,
            self.eps_m,
            self.settle_window_s[0],
            self.settle_window_s[1],
            self.eps_held_on_settle_window,
            self.collisions.len(),
            self.collisions_avoidable,
            self.teleports.len()
        );
        let num = |x: Option<f64>| x.map_or("-".into(), |x| format!("{x:.4}"));
        out += &format!(
            "leader: max|a| = {} m/s^2, max|jerk| = {} m/s^3 (between samples)\n",
            num(self.leader.max_abs_accel_mps2),
            num(self.leader.max_abs_jerk_mps3)
        );
        for r in &self.reasons {
            out += &format!("not ok: {r}\n");
        }
        out
    }

    /// Each manoeuvre's outcome, time and the followers δ is not judged on while it ran.
    fn manoeuvre_lines(&self) -> String {
        let mut out = String::new();
        for m in &self.manoeuvres {
            let outcome = match (&m.failure, m.time_to_complete_s) {
                (Some(f), _) => format!("FAILED: {f}"),
                (None, Some(t)) => format!("completed in {t:.2} s"),
                (None, None) => "completed".to_string(),
            };
            let exempt: Vec<String> = self
                .delta_exempt
                .iter()
                .filter(|x| x.manoeuvre == m.index)
                .map(|x| format!("{} on [{:.3}, {:.3}] s", x.follower, x.from_s, x.to_s))
                .collect();
            let apart = match exempt.is_empty() {
                true => String::new(),
                false => format!("; delta not judged on follower {}", exempt.join(", ")),
            };
            out += &format!("manoeuvre {} {}: {outcome}{apart}\n", m.index, m.kind);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::trace::TraceRow;

    /// Two followers over 0..=2 s: follower 1 has |e| = 0.05 m, follower 2 `e2` at t = 1 s.
    fn two_followers(e2: f64) -> (Figures, ObjectivesSection) {
        two_followers_exempt(e2, false)
    }

    /// As `two_followers`, follower 2 exempt from δ at t = 1 s when `exempt`.
    fn two_followers_exempt(e2: f64, exempt: bool) -> (Figures, ObjectivesSection) {
        let o = ObjectivesSection {
            delta_m: 1.0,
            eps_m: 0.1,
            settle_window_s: [1.0, 2.0],
            windows_s: vec![[0.0, 2.0]],
            transient_s: 0.0,
        };
        let mut fig = Figures::new(2, &windows(&o), o.transient_s);
        for step in 0..=2u64 {
            let at = |vehicle, e: f64| TraceRow {
                step,
                time_s: step as f64,
                vehicle,
                present: true,
                gap_m: Some(5.0 - e),
                spacing_error_m: Some(e),
                constant_spacing_error_m: Some(e),
                force_n: Some(1.0),
                desired_accel_mps2: Some(0.0),
                ..TraceRow::BLANK
            };
            fig.exempt_from_delta(|i| exempt && i == 2 && step == 1);
            fig.push(&at(0, 0.0));
            fig.push(&at(1, 0.05));
            fig.push(&at(2, if step == 1 { e2 } else { 0.05 }));
        }
        (fig, o)
    }

    fn summary(e2: f64) -> Summary {
        let (fig, o) = two_followers(e2);
        compute(&fig, &o)
    }

    fn compute(fig: &Figures, o: &ObjectivesSection) -> Summary {
        compute_with(fig, o, vec![])
    }

    fn compute_with(
        fig: &Figures,
        o: &ObjectivesSection,
        manoeuvres: Vec<super::super::manoeuvres::ManoeuvreReport>,
    ) -> Summary {
        let facts = RunFacts {
            scenario: "s",
            fleet: None,
            law: None,
            backend: "pure",
            transport: "local",
            departure: None,
            steps_planned: 3,
            interrupted: false,
            events: vec![],
            late_commands: 0,
            rejected_messages: 0,
            foreign_commands: 0,
            failure: None,
            trace_sha256: None,
            trace_parquet_sha256: None,
            scenario_fingerprint: String::new(),
            trace_every: 1,
            realism_on: false,
            supervisor_on: false,
            control_period_s: 1.0,
            v2v: vec![],
            real_time: None,
            lock_step: None,
            gain_edits: Vec::new(),
            gain_requests_overflowed: Vec::new(),
            manoeuvres,
        };
        Summary::compute(fig, o, facts)
    }

    #[test]
    fn an_exempt_sample_is_reported_but_not_judged_against_delta() {
        let (fig, o) = two_followers_exempt(3.0, true);
        let s = compute(&fig, &o);
        assert_eq!(s.followers[1].max_abs_error_m, 3.0);
        assert_eq!(s.followers[1].judged_max_abs_error_m, 0.05);
        // ε is judged on the settle window [1, 2] s whatever a manoeuvre does.
        assert!(s.delta_held);
        assert_eq!(s.reasons, ["|e| > eps = 0.1 m on [1, 2] s"]);
        let judged = summary(3.0);
        assert!(!judged.delta_held && !judged.ok);
        assert_eq!(judged.reasons[0], "|e| > delta = 1 m: follower 2 3.0000 m");
    }

    #[test]
    fn a_failed_manoeuvre_fails_the_run_with_its_reason_and_ends_its_exemption() {
        use crate::record::manoeuvres::{ManoeuvreReport, StateEntry};
        use crate::world::ManoeuvreState;
        let (fig, o) = two_followers(0.05);
        let at = |state, step: u64| StateEntry {
            state,
            step,
            time_s: step as f64,
        };
        let join = ManoeuvreReport {
            index: 1,
            kind: "join".into(),
            states: vec![
                at(ManoeuvreState::GoingToPosition, 0),
                at(ManoeuvreState::Failed, 1),
            ],
            completed: false,
            time_to_complete_s: None,
            failure: Some("timeout: still going_to_position after 1 s".into()),
            refused: vec![],
            max_abs_spacing_error_m: None,
            least_gap_m: None,
            delta_exempt_followers: vec![2],
        };
        let s = compute_with(&fig, &o, vec![join]);
        assert!(!s.ok && s.delta_held);
        assert_eq!(
            s.reasons,
            ["manoeuvres[1] (join) failed: timeout: still going_to_position after 1 s"]
        );
        let x = s.delta_exempt[0];
        assert_eq!(
            (x.follower, x.manoeuvre, x.from_s, x.to_s),
            (2, 1, 0.0, 1.0)
        );
        assert!(
            s.table().contains("manoeuvre 1 join: FAILED: timeout"),
            "{}",
            s.table()
        );
    }

    #[test]
    fn planned_and_recorded_steps_are_counted_alike_and_overall_is_no_vehicle() {
        let s = summary(0.05);
        assert_eq!((s.steps_planned, s.steps_recorded), (3, 3));
        assert!(s.completed);
        let text = serde_json::to_value(&s).unwrap();
        assert!(
            text["overall"].get("vehicle").is_none(),
            "{}",
            text["overall"]
        );
        assert_eq!(text["followers"][0]["vehicle"], 1);
    }

    #[test]
    fn a_nan_follower_makes_the_overall_figures_nan_and_fails_delta_and_eps() {
        let ok = summary(0.05);
        assert!(ok.ok && ok.delta_held && ok.eps_held_on_settle_window);
        let s = summary(f64::NAN);
        assert!(s.followers[1].max_abs_error_m.is_nan());
        assert!(s.overall.max_abs_error_m.is_nan(), "{:?}", s.overall);
        assert!(s.overall.min_gap_m.is_nan());
        assert!(s.overall.windows[0].max_abs_error_m.unwrap().is_nan());
        assert!(!s.delta_held && !s.eps_held_on_settle_window && !s.ok);
    }

    #[test]
    fn a_nan_figure_reads_back_as_nan() {
        let f = FollowerFigures {
            vehicle: Some(1),
            law: None,
            max_abs_error_m: f64::NAN,
            judged_max_abs_error_m: f64::NAN,
            windows: vec![],
            min_gap_m: 1.0,
            max_abs_force_n: 2.0,
            triggers: None,
            updates_saved_share: None,
            min_inter_event_s_after_transient: None,
            held_commands: 0,
            commands_by_status: BTreeMap::new(),
            realism: RealismTally::default(),
            v2v: LinkCounts::default(),
            comfort: Comfort::default(),
            law_force_limits: None,
            supervisor: None,
        };
        let text = serde_json::to_string(&f).unwrap();
        assert!(text.contains("\"max_abs_error_m\":null"), "{text}");
        let back: FollowerFigures = serde_json::from_str(&text).unwrap();
        assert!(back.max_abs_error_m.is_nan() && back.min_gap_m == 1.0);
    }
}
