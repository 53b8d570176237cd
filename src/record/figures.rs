//! A run's figures, accumulated row by row in memory flat in the run's duration: the one place
//! where spacing-error peaks, least gaps, force peaks, trigger counts and command statuses are
//! computed. The summary, the envelope check, envelope recording and compare all read them. Pure.
//!
//! NaN is the worst value: once a peak or a minimum is NaN it stays NaN.

use std::collections::BTreeMap;

use super::comfort::{ComfortTally, Sample};
use super::supervisor::InterventionTally;
use super::trace::TraceRow;
use crate::core::anti_windup::ForceLimits;
use crate::core::law::LawName;
use crate::core::{CommandStatus, Mode};

/// Time tolerance at window edges, s.
pub const EDGE_S: f64 = 1e-9;

/// A closed time window, s; None is the whole run.
pub type Window = Option<[f64; 2]>;

/// Whether `t` lies in the closed window (a missing window is the whole run).
pub fn in_window(t: f64, w: Window) -> bool {
    w.is_none_or(|w| t >= w[0] - EDGE_S && t <= w[1] + EDGE_S)
}

/// Whether a figure holds `x <= bound`: a missing figure or NaN never does.
pub fn at_most(x: Option<f64>, bound: f64) -> bool {
    x.is_some_and(|x| x <= bound)
}

/// A value and the time it was seen, s.
pub type Extreme = (f64, f64);

/// The larger of `a` and `b`; NaN when either is (`f64::max` would drop it).
pub fn max_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// The smaller of `a` and `b`; NaN when either is (`f64::min` would drop it).
pub fn min_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.min(b)
    }
}

/// Keeps the larger of `best` and `x` (first seen on ties; NaN wins and sticks).
fn keep_max(best: &mut Option<Extreme>, x: f64, t: f64) {
    if best.is_none_or(|(b, _)| !b.is_nan() && (x > b || x.is_nan())) {
        *best = Some((x, t));
    }
}

/// Keeps the smaller of `best` and `x` (first seen on ties; NaN wins and sticks).
fn keep_min(best: &mut Option<Extreme>, x: f64, t: f64) {
    if best.is_none_or(|(b, _)| !b.is_nan() && (x < b || x.is_nan())) {
        *best = Some((x, t));
    }
}

/// One follower's figures on one window; None where the window holds no sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WindowFigures {
    pub peak_abs_error_m: Option<Extreme>,
    pub peak_abs_force_n: Option<Extreme>,
    pub min_gap_m: Option<Extreme>,
    /// ESO triggers on the window.
    pub triggers: u64,
    /// Samples on the window.
    pub samples: u64,
    /// Jerk, force limits and reversals; on the whole run, only after the transient.
    pub comfort: ComfortTally,
    /// The safety supervisor's interventions.
    pub supervisor: InterventionTally,
}

/// One follower's figures over the run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FollowerTally {
    pub law: Option<LawName>,
    /// True once a sample carried an ESO estimate (the law has an event-triggered observer).
    pub has_eso: bool,
    /// In the order of `Figures::windows`.
    pub windows: Vec<WindowFigures>,
    /// The largest |e| where it is judged against δ: outside the manoeuvres that move its gap.
    pub judged_peak_abs_error_m: Option<Extreme>,
    /// Sum of e^2 over every sample, m^2.
    pub sum_sq_error_m2: f64,
    /// Sum of u^2 over every sample, N^2.
    pub sum_sq_force_n2: f64,
    /// Smallest time between triggers at or after the transient, s.
    pub min_inter_event_s_after_transient: Option<f64>,
    last_trigger_s: Option<f64>,
    /// Commands counted by status, keyed by the status's name in trace.csv.
    pub commands_by_status: BTreeMap<String, u64>,
    /// Commands whose status is not `ok`.
    pub held_commands: u64,
    pub first_time_s: Option<f64>,
    pub last_time_s: Option<f64>,
    pub realism: RealismTally,
}

/// One follower's count of what realism did to it, in samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RealismTally {
    /// An actuator limit changed the force.
    pub saturated: u64,
    /// Sensor samples missing (dropouts, or a delayed sensor not yet filled), per channel.
    pub missing_gap: u64,
    pub missing_preceding_speed: u64,
    pub missing_speed: u64,
    pub missing_accel: u64,
    /// In degraded CACC's degraded mode.
    pub degraded: u64,
    /// With the controller down, on its fallback.
    pub controller_down: u64,
}

impl RealismTally {
    fn push(&mut self, r: &TraceRow) {
        let count = |n: &mut u64, x: bool| *n += u64::from(x);
        count(&mut self.saturated, r.saturated == Some(true));
        count(&mut self.missing_gap, r.received_gap_m.is_none());
        count(
            &mut self.missing_preceding_speed,
            r.received_preceding_speed_mps.is_none(),
        );
        count(&mut self.missing_speed, r.received_speed_mps.is_none());
        count(&mut self.missing_accel, r.received_accel_mps2.is_none());
        count(&mut self.degraded, r.mode == Some(Mode::Degraded));
        count(
            &mut self.controller_down,
            r.command_status == Some(CommandStatus::ControllerDown),
        );
    }

    /// Adds another follower's counts.
    pub fn add(&mut self, o: &RealismTally) {
        self.saturated += o.saturated;
        self.missing_gap += o.missing_gap;
        self.missing_preceding_speed += o.missing_preceding_speed;
        self.missing_speed += o.missing_speed;
        self.missing_accel += o.missing_accel;
        self.degraded += o.degraded;
        self.controller_down += o.controller_down;
    }
}

/// What the leader did: its largest |acceleration| and |jerk|, the jerk between successive samples.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LeaderTally {
    pub peak_abs_accel_mps2: Option<Extreme>,
    pub peak_abs_jerk_mps3: Option<Extreme>,
    /// The last sample's time and acceleration.
    last: Option<(f64, f64)>,
}

impl LeaderTally {
    fn push(&mut self, t: f64, a: f64) {
        keep_max(&mut self.peak_abs_accel_mps2, a.abs(), t);
        if let Some((t0, a0)) = self.last.filter(|(t0, _)| t > *t0) {
            keep_max(&mut self.peak_abs_jerk_mps3, ((a - a0) / (t - t0)).abs(), t);
        }
        self.last = Some((t, a));
    }
}

/// Every follower's figures, on the whole run and on the windows asked for.
#[derive(Clone, Debug, PartialEq)]
pub struct Figures {
    pub windows: Vec<Window>,
    pub transient_s: f64,
    pub followers: Vec<FollowerTally>,
    pub leader: LeaderTally,
    /// Steps seen (rows of the leader).
    pub steps: u64,
    /// Follower i's own force limits at index i - 1 (None: its law has none).
    law_limits: Vec<Option<ForceLimits>>,
    /// Status names seen so far: serialised once, not per row.
    names: Vec<(CommandStatus, String)>,
    /// Follower i (index i - 1) is not judged against δ this step (`exempt_from_delta`).
    exempt: Vec<bool>,
}

impl Figures {
    /// Figures of `n` followers on the whole run and on `windows` (duplicates are kept once).
    pub fn new(n: usize, windows: &[Window], transient_s: f64) -> Self {
        let mut ws: Vec<Window> = vec![None];
        for w in windows {
            if !ws.contains(w) {
                ws.push(*w);
            }
        }
        let tally = FollowerTally {
            windows: vec![WindowFigures::default(); ws.len()],
            ..FollowerTally::default()
        };
        Self {
            windows: ws,
            transient_s,
            followers: vec![tally; n],
            leader: LeaderTally::default(),
            steps: 0,
            law_limits: vec![None; n],
            names: Vec::new(),
            exempt: vec![false; n],
        }
    }

    /// The same figures judging follower i's force against its law's limits at index i - 1.
    pub fn with_law_limits(mut self, limits: Vec<Option<ForceLimits>>) -> Self {
        self.law_limits = limits;
        self.law_limits.resize(self.followers.len(), None);
        self
    }

    /// Marks, until the next call, which followers (from 1) a manoeuvre exempts from δ.
    pub fn exempt_from_delta(&mut self, exempt: impl Fn(u32) -> bool) {
        for (i, x) in self.exempt.iter_mut().enumerate() {
            *x = exempt(i as u32 + 1);
        }
    }

    /// Follower by follower and window by window, the worst of `self` and `other` (the same
    /// followers and windows, e.g. two platoons of one fleet): the larger peaks and trigger
    /// counts, the smaller gap and inter-event time; NaN sticks.
    pub fn worst_with(&mut self, other: &Figures) -> Result<(), String> {
        if self.windows != other.windows || self.followers.len() != other.followers.len() {
            return Err(format!(
                "runs of {} and {} followers on other windows cannot be bounded together",
                self.followers.len(),
                other.followers.len()
            ));
        }
        for (a, b) in self.followers.iter_mut().zip(&other.followers) {
            for (x, y) in a.windows.iter_mut().zip(&b.windows) {
                for (best, other, larger) in [
                    (&mut x.peak_abs_error_m, y.peak_abs_error_m, true),
                    (&mut x.peak_abs_force_n, y.peak_abs_force_n, true),
                    (&mut x.min_gap_m, y.min_gap_m, false),
                ] {
                    if let Some((v, t)) = other {
                        if larger {
                            keep_max(best, v, t);
                        } else {
                            keep_min(best, v, t);
                        }
                    }
                }
                x.comfort.worst_with(&y.comfort);
                x.supervisor.worst_with(&y.supervisor);
                x.triggers = x.triggers.max(y.triggers);
                x.samples = x.samples.min(y.samples);
            }
            if let Some((v, t)) = b.judged_peak_abs_error_m {
                keep_max(&mut a.judged_peak_abs_error_m, v, t);
            }
            a.has_eso |= b.has_eso;
            let either = |x: Option<f64>, y: Option<f64>, f: fn(f64, f64) -> f64| match (x, y) {
                (Some(x), Some(y)) => Some(f(x, y)),
                (x, y) => x.or(y),
            };
            a.first_time_s = either(a.first_time_s, b.first_time_s, min_nan);
            a.last_time_s = either(a.last_time_s, b.last_time_s, max_nan);
            a.min_inter_event_s_after_transient = either(
                a.min_inter_event_s_after_transient,
                b.min_inter_event_s_after_transient,
                min_nan,
            );
        }
        for (best, theirs) in [
            (
                &mut self.leader.peak_abs_accel_mps2,
                other.leader.peak_abs_accel_mps2,
            ),
            (
                &mut self.leader.peak_abs_jerk_mps3,
                other.leader.peak_abs_jerk_mps3,
            ),
        ] {
            if let Some((v, t)) = theirs {
                keep_max(best, v, t);
            }
        }
        self.steps = self.steps.min(other.steps);
        Ok(())
    }

    /// The figures of follower `i` (from 1) on window `w`, which must have been asked for.
    pub fn on(&self, i: u32, w: Window) -> &WindowFigures {
        let k = self
            .windows
            .iter()
            .position(|x| *x == w)
            .expect("a window asked for at construction");
        &self.followers[i as usize - 1].windows[k]
    }

    /// Adds one trace row; the leader's row counts a step, a follower's row a sample.
    pub fn push(&mut self, r: &TraceRow) {
        if r.vehicle == 0 {
            self.steps += 1;
            if r.present {
                self.leader.push(r.time_s, r.accel_mps2);
            }
            return;
        }
        let (Some(e), Some(gap), Some(u)) = (r.spacing_error_m, r.gap_m, r.force_n) else {
            return;
        };
        if !r.present
            || r.constant_spacing_error_m.is_none()
            || r.desired_accel_mps2.is_none()
            || r.vehicle as usize > self.followers.len()
        {
            return;
        }
        let status = r.command_status.map(|c| self.name(c).to_string());
        let (t, fired) = (r.time_s, r.triggered.unwrap_or(false));
        let k = r.vehicle as usize - 1;
        let f = &mut self.followers[k];
        let limits = self.law_limits[k].as_ref();
        if !self.exempt[k] {
            keep_max(&mut f.judged_peak_abs_error_m, e.abs(), t);
        }
        let sample = Sample {
            time_s: t,
            accel_mps2: r.accel_mps2,
            force_n: u,
            saturated: r.saturated,
        };
        f.law = r.law;
        f.has_eso |= r.q_hat_mps3.is_some();
        for (w, fig) in self.windows.iter().zip(&mut f.windows) {
            if in_window(t, *w) {
                if w.is_some() || t >= self.transient_s - EDGE_S {
                    fig.comfort.push(sample, limits);
                }
                fig.supervisor.push(r);
                keep_max(&mut fig.peak_abs_error_m, e.abs(), t);
                keep_max(&mut fig.peak_abs_force_n, u.abs(), t);
                keep_min(&mut fig.min_gap_m, gap, t);
                fig.triggers += u64::from(fired);
                fig.samples += 1;
            }
        }
        f.sum_sq_error_m2 += e * e;
        f.sum_sq_force_n2 += u * u;
        if fired && t >= self.transient_s {
            if let Some(last) = f.last_trigger_s {
                let dt = t - last;
                f.min_inter_event_s_after_transient = Some(
                    f.min_inter_event_s_after_transient
                        .map_or(dt, |m| min_nan(m, dt)),
                );
            }
            f.last_trigger_s = Some(t);
        }
        if let Some(name) = status {
            if r.command_status != Some(CommandStatus::Ok) {
                f.held_commands += 1;
            }
            *f.commands_by_status.entry(name).or_insert(0) += 1;
        }
        f.realism.push(r);
        f.first_time_s.get_or_insert(t);
        f.last_time_s = Some(t);
    }

    /// The status's serde name, as trace.csv and summary.json spell it.
    fn name(&mut self, c: CommandStatus) -> &str {
        let k = match self.names.iter().position(|(s, _)| *s == c) {
            Some(k) => k,
            None => {
                let v = serde_json::to_value(c).expect("a status serialises");
                let name = v.as_str().map_or_else(|| v.to_string(), String::from);
                self.names.push((c, name));
                self.names.len() - 1
            }
        };
        &self.names[k].1
    }

    /// ESO triggers of follower `i` on window `w`; None when its law has no event-triggered ESO.
    pub fn triggers(&self, i: u32, w: Window) -> Option<u64> {
        let f = &self.followers[i as usize - 1];
        f.has_eso.then(|| self.on(i, w).triggers)
    }

    /// The share of time-triggered ESO updates saved on `w`, 1 - triggers / samples; None
    /// without an event-triggered ESO.
    pub fn saved_share(&self, i: u32, w: Window) -> Option<f64> {
        let samples = self.on(i, w).samples;
        let n = self.triggers(i, w)?;
        (samples > 0).then(|| 1.0 - n as f64 / samples as f64)
    }

    /// Follower `i`'s (from 1) law's own force limits, if it has any.
    pub fn law_limits(&self, i: u32) -> Option<ForceLimits> {
        self.law_limits[i as usize - 1]
    }

    /// The figures of follower `i` (from 1) on the whole run.
    pub fn whole(&self, i: u32) -> &WindowFigures {
        &self.followers[i as usize - 1].windows[0]
    }

    /// The last sample's time over every follower, s.
    pub fn end_time_s(&self) -> Option<f64> {
        self.followers
            .iter()
            .filter_map(|f| f.last_time_s)
            .reduce(max_nan)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn worst_with_keeps_the_larger_peaks_and_the_smaller_gaps() {
        let mut a = Figures::new(1, &[], 0.0);
        let mut b = a.clone();
        a.followers[0].windows[0] = WindowFigures {
            peak_abs_error_m: Some((1.0, 2.0)),
            peak_abs_force_n: Some((10.0, 1.0)),
            min_gap_m: Some((3.0, 4.0)),
            triggers: 5,
            samples: 100,
            ..WindowFigures::default()
        };
        b.followers[0].windows[0] = WindowFigures {
            peak_abs_error_m: Some((0.5, 1.0)),
            peak_abs_force_n: Some((f64::NAN, 3.0)),
            min_gap_m: Some((2.0, 5.0)),
            triggers: 7,
            samples: 100,
            ..WindowFigures::default()
        };
        a.worst_with(&b).unwrap();
        let w = &a.followers[0].windows[0];
        assert_eq!(w.peak_abs_error_m, Some((1.0, 2.0)));
        assert!(w.peak_abs_force_n.unwrap().0.is_nan(), "NaN sticks");
        assert_eq!(w.min_gap_m, Some((2.0, 5.0)));
        assert_eq!(w.triggers, 7);
        assert!(a.worst_with(&Figures::new(2, &[], 0.0)).is_err());
    }

    use super::*;

    fn row(step: u64, vehicle: u32, e: f64) -> TraceRow {
        TraceRow {
            step,
            time_s: step as f64,
            vehicle,
            law: Some(LawName::parse("et_eso_dsc").unwrap()),
            present: true,
            position_m: 0.0,
            speed_mps: 0.0,
            accel_mps2: 0.0,
            preceding_speed_mps: Some(0.0),
            gap_m: Some(4.0 - step as f64),
            spacing_error_m: Some(e),
            constant_spacing_error_m: Some(e),
            force_n: Some(2.0),
            desired_accel_mps2: Some(0.0),
            q_mps3: None,
            q_hat_mps3: Some(0.0),
            triggered: Some(step.is_multiple_of(2)),
            command_status: Some(if step == 1 {
                CommandStatus::HeldLate
            } else {
                CommandStatus::Ok
            }),
            ..TraceRow::BLANK
        }
    }

    fn figures(es: &[f64], w: Window) -> Figures {
        let mut f = Figures::new(1, &[w], 1.0);
        for (k, &e) in es.iter().enumerate() {
            f.push(&TraceRow {
                vehicle: 0,
                ..row(k as u64, 0, 0.0)
            });
            f.push(&row(k as u64, 1, e));
        }
        f
    }

    #[test]
    fn peaks_and_minima_respect_closed_windows() {
        let f = figures(&[5.0, -2.0, 1.0, -4.0], Some([1.0, 2.0]));
        assert_eq!(f.steps, 4);
        assert_eq!(f.whole(1).peak_abs_error_m, Some((5.0, 0.0)));
        assert_eq!(f.on(1, Some([1.0, 2.0])).peak_abs_error_m, Some((2.0, 1.0)));
        assert_eq!(f.whole(1).min_gap_m, Some((1.0, 3.0)));
        assert_eq!((f.whole(1).triggers, f.whole(1).samples), (2, 4));
        let empty = figures(&[1.0], Some([1.5, 1.6]));
        assert_eq!(empty.on(1, Some([1.5, 1.6])).peak_abs_error_m, None);
    }

    #[test]
    fn the_leaders_peak_accel_and_jerk_are_over_its_samples() {
        let mut f = Figures::new(0, &[], 0.0);
        for (k, a) in [0.0, 0.5, -0.25, 0.0].into_iter().enumerate() {
            f.push(&TraceRow {
                time_s: k as f64 * 0.5,
                accel_mps2: a,
                ..row(k as u64, 0, 0.0)
            });
        }
        assert_eq!(f.leader.peak_abs_accel_mps2, Some((0.5, 0.5)));
        assert_eq!(f.leader.peak_abs_jerk_mps3, Some((1.5, 1.0)));
    }

    #[test]
    fn a_nan_sample_is_the_worst_and_sticks() {
        let f = figures(&[1.0, f64::NAN, 3.0], None);
        assert!(f.whole(1).peak_abs_error_m.unwrap().0.is_nan());
        assert_eq!(f.whole(1).peak_abs_error_m.unwrap().1, 1.0);
    }

    #[test]
    fn nan_sticky_max_and_min_keep_a_nan_either_side() {
        assert!(max_nan(f64::NAN, 1.0).is_nan() && max_nan(1.0, f64::NAN).is_nan());
        assert!(min_nan(f64::NAN, 1.0).is_nan() && min_nan(1.0, f64::NAN).is_nan());
        assert_eq!((max_nan(1.0, 2.0), min_nan(1.0, 2.0)), (2.0, 1.0));
    }

    #[test]
    fn commands_are_counted_by_status_name_and_triggers_spaced_after_the_transient() {
        let f = figures(&[0.0; 5], None);
        let t = &f.followers[0];
        let by: Vec<(&str, u64)> = t
            .commands_by_status
            .iter()
            .map(|(k, v)| (k.as_str(), *v))
            .collect();
        assert_eq!(by, [("held_late", 1), ("ok", 4)]);
        assert_eq!(t.held_commands, 1);
        // Triggers at 0, 2 and 4 s; the transient ends at 1 s, so only 2 and 4 count.
        assert_eq!(t.min_inter_event_s_after_transient, Some(2.0));
        assert_eq!(
            (f.triggers(1, None), f.saved_share(1, None)),
            (Some(3), Some(0.4))
        );
    }
}
