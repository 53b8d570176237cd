//! What a follower asks of its car, from its trace rows: jerk (RMS, peak, and ISO 15622's averages),
//! time on the force limits, force sign reversals and the RMS force command. Accumulated sample by
//! sample, flat in the run's duration (at most 2 s of accelerations are kept). Pure.
//!
//! ISO 15622:2018 (adaptive cruise control) bounds the deceleration averaged over 2 s and the
//! jerk averaged over 1 s: here the largest mean deceleration over any 2 s of samples, and the
//! largest |a(t) - a(t - 1 s)| / 1 s.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::core::anti_windup::ForceLimits;

/// ISO 15622's averaging window for the deceleration, s.
pub const DECEL_WINDOW_S: f64 = 2.0;
/// ISO 15622's averaging window for the jerk, s.
pub const JERK_WINDOW_S: f64 = 1.0;
/// A force this close to a law's limit is on it, N (the law clamps to the limit exactly).
pub const ON_LIMIT_N: f64 = 1.0;
/// Slack at window lengths, s.
const EDGE_S: f64 = 1e-9;

/// One sample of one follower, as the comfort figures need it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub time_s: f64,
    /// The car's true acceleration, m/s^2.
    pub accel_mps2: f64,
    /// The law's force command, N.
    pub force_n: f64,
    /// Whether an actuator limit changed the force; None without an actuator model.
    pub saturated: Option<bool>,
}

/// The comfort and actuator figures of one follower on one window; None where there is nothing
/// to measure (too few samples, no limits of that kind).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Comfort {
    /// RMS of the jerk between successive samples, m/s^3.
    pub rms_jerk_mps3: Option<f64>,
    pub peak_abs_jerk_mps3: Option<f64>,
    /// ISO 15622: the largest deceleration averaged over 2 s, m/s^2 (0 when it never decelerates).
    pub max_decel_2s_mps2: Option<f64>,
    /// ISO 15622: the largest |jerk| averaged over 1 s, m/s^3.
    pub max_abs_jerk_1s_mps3: Option<f64>,
    /// Share of samples with the force command on the law's own limits; None for a law without.
    pub on_law_limits_share: Option<f64>,
    /// Share of samples in which an actuator limit changed the force; None without an actuator.
    pub on_actuator_limits_share: Option<f64>,
    /// Sign changes of the force command per second.
    pub force_reversals_per_s: Option<f64>,
    pub rms_force_n: Option<f64>,
}

/// The larger of two figures; NaN sticks, a missing one gives way.
fn worse(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) if x.is_nan() || y.is_nan() => Some(f64::NAN),
        (Some(x), Some(y)) => Some(x.max(y)),
        (x, y) => x.or(y),
    }
}

impl Comfort {
    /// The figures as tables write them: the CSV column, the Markdown heading and its decimals.
    pub const COLUMNS: [(&'static str, &'static str, usize); 7] = [
        ("rms_jerk_mps3", "RMS jerk (m/s³)", 3),
        ("max_abs_jerk_1s_mps3", "jerk 1 s (m/s³)", 3),
        ("max_decel_2s_mps2", "decel 2 s (m/s²)", 3),
        ("on_law_limits_share", "on law limits", 4),
        ("on_actuator_limits_share", "on actuator limits", 4),
        ("force_reversals_per_s", "reversals (1/s)", 2),
        ("rms_force_n", "RMS u (N)", 1),
    ];

    /// The figures in the order of `COLUMNS` (the peak jerk is summary.json's only).
    pub fn values(&self) -> [Option<f64>; 7] {
        [
            self.rms_jerk_mps3,
            self.max_abs_jerk_1s_mps3,
            self.max_decel_2s_mps2,
            self.on_law_limits_share,
            self.on_actuator_limits_share,
            self.force_reversals_per_s,
            self.rms_force_n,
        ]
    }

    /// The figures from `values`' order (no peak jerk).
    pub fn from_values(v: [Option<f64>; 7]) -> Self {
        Self {
            rms_jerk_mps3: v[0],
            peak_abs_jerk_mps3: None,
            max_abs_jerk_1s_mps3: v[1],
            max_decel_2s_mps2: v[2],
            on_law_limits_share: v[3],
            on_actuator_limits_share: v[4],
            force_reversals_per_s: v[5],
            rms_force_n: v[6],
        }
    }

    /// Figure by figure, the worse of `self` and `other`.
    pub fn worst_with(&self, other: &Comfort) -> Comfort {
        Comfort {
            rms_jerk_mps3: worse(self.rms_jerk_mps3, other.rms_jerk_mps3),
            peak_abs_jerk_mps3: worse(self.peak_abs_jerk_mps3, other.peak_abs_jerk_mps3),
            max_decel_2s_mps2: worse(self.max_decel_2s_mps2, other.max_decel_2s_mps2),
            max_abs_jerk_1s_mps3: worse(self.max_abs_jerk_1s_mps3, other.max_abs_jerk_1s_mps3),
            on_law_limits_share: worse(self.on_law_limits_share, other.on_law_limits_share),
            on_actuator_limits_share: worse(
                self.on_actuator_limits_share,
                other.on_actuator_limits_share,
            ),
            force_reversals_per_s: worse(self.force_reversals_per_s, other.force_reversals_per_s),
            rms_force_n: worse(self.rms_force_n, other.rms_force_n),
        }
    }
}

/// The accumulators behind `Comfort`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ComfortTally {
    samples: u64,
    first_s: Option<f64>,
    last: Option<Sample>,
    jerk_sq_sum: f64,
    jerks: u64,
    peak_abs_jerk: Option<f64>,
    /// (time, acceleration) of the last 2 s of samples, oldest first, and their sum.
    recent: VecDeque<(f64, f64)>,
    recent_sum: f64,
    max_decel_2s: Option<f64>,
    max_abs_jerk_1s: Option<f64>,
    /// Whether the samples were judged against the law's own limits.
    law_limited: bool,
    on_law_limits: u64,
    on_actuator_limits: u64,
    with_actuator: u64,
    last_sign: f64,
    reversals: u64,
    force_sq_sum: f64,
    /// Another run's figures folded in (`Figures::worst_with`).
    merged: Option<Comfort>,
}

impl ComfortTally {
    /// Adds one sample; `limits` are the law's own force limits, if it has any.
    pub fn push(&mut self, s: Sample, limits: Option<&ForceLimits>) {
        self.samples += 1;
        self.first_s.get_or_insert(s.time_s);
        if let Some(p) = self.last.filter(|p| s.time_s > p.time_s) {
            let j = (s.accel_mps2 - p.accel_mps2) / (s.time_s - p.time_s);
            self.jerk_sq_sum += j * j;
            self.jerks += 1;
            self.peak_abs_jerk = worse(self.peak_abs_jerk, Some(j.abs()));
        }
        self.iso_windows(s.time_s, s.accel_mps2);
        if let Some(l) = limits {
            self.law_limited = true;
            let on = s.force_n >= l.max_traction_n - ON_LIMIT_N
                || s.force_n <= -l.max_braking_n + ON_LIMIT_N;
            self.on_law_limits += u64::from(on);
        }
        if let Some(sat) = s.saturated {
            self.with_actuator += 1;
            self.on_actuator_limits += u64::from(sat);
        }
        if s.force_n != 0.0 {
            let sign = s.force_n.signum();
            self.reversals += u64::from(self.last_sign != 0.0 && sign != self.last_sign);
            self.last_sign = sign;
        }
        self.force_sq_sum += s.force_n * s.force_n;
        self.last = Some(s);
    }

    /// ISO 15622's 2 s mean deceleration and 1 s jerk, once the samples span each window.
    fn iso_windows(&mut self, t: f64, a: f64) {
        self.recent.push_back((t, a));
        self.recent_sum += a;
        while self
            .recent
            .front()
            .is_some_and(|(t0, _)| t - t0 > DECEL_WINDOW_S + EDGE_S)
        {
            let (_, a0) = self.recent.pop_front().expect("a front sample");
            self.recent_sum -= a0;
        }
        let (t0, _) = self.recent[0];
        if t - t0 >= DECEL_WINDOW_S - EDGE_S {
            let mean = self.recent_sum / self.recent.len() as f64;
            self.max_decel_2s = worse(self.max_decel_2s, Some((-mean).max(0.0)));
        }
        // The latest sample at least 1 s older than this one.
        let k = self
            .recent
            .partition_point(|(tk, _)| t - tk >= JERK_WINDOW_S - EDGE_S);
        if k > 0 {
            let (tk, ak) = self.recent[k - 1];
            self.max_abs_jerk_1s = worse(self.max_abs_jerk_1s, Some(((a - ak) / (t - tk)).abs()));
        }
    }

    /// The figures so far (with any run folded in).
    pub fn comfort(&self) -> Comfort {
        let n = self.samples as f64;
        let span_s = match (self.first_s, self.last) {
            (Some(a), Some(b)) if b.time_s > a => Some(b.time_s - a),
            _ => None,
        };
        let own = Comfort {
            rms_jerk_mps3: (self.jerks > 0).then(|| (self.jerk_sq_sum / self.jerks as f64).sqrt()),
            peak_abs_jerk_mps3: self.peak_abs_jerk,
            max_decel_2s_mps2: self.max_decel_2s,
            max_abs_jerk_1s_mps3: self.max_abs_jerk_1s,
            on_law_limits_share: (self.samples > 0 && self.law_limited)
                .then(|| self.on_law_limits as f64 / n),
            on_actuator_limits_share: (self.with_actuator > 0)
                .then(|| self.on_actuator_limits as f64 / self.with_actuator as f64),
            force_reversals_per_s: span_s.map(|s| self.reversals as f64 / s),
            rms_force_n: (self.samples > 0).then(|| (self.force_sq_sum / n).sqrt()),
        };
        match &self.merged {
            Some(m) => own.worst_with(m),
            None => own,
        }
    }

    /// Folds in another run's figures: `comfort` then gives the worse of the two.
    pub fn worst_with(&mut self, other: &ComfortTally) {
        let theirs = other.comfort();
        self.merged = Some(match &self.merged {
            Some(m) => m.worst_with(&theirs),
            None => theirs,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: ForceLimits = ForceLimits {
        max_traction_n: 6000.0,
        max_braking_n: 12000.0,
    };

    fn tally(steps: u64, dt: f64, f: impl Fn(f64) -> (f64, f64)) -> Comfort {
        let mut c = ComfortTally::default();
        for k in 0..=steps {
            let t = k as f64 * dt;
            let (accel_mps2, force_n) = f(t);
            let s = Sample {
                time_s: t,
                accel_mps2,
                force_n,
                saturated: Some(k.is_multiple_of(4)),
            };
            c.push(s, Some(&LIMITS));
        }
        c.comfort()
    }

    #[test]
    fn a_sine_acceleration_has_the_jerk_of_its_derivative() {
        // a = A sin(w t): jerk A w cos(w t), RMS A w / sqrt(2); over 1 s the largest mean jerk
        // is 2 A sin(w / 2) (a window centred on a zero crossing).
        // Five whole periods of 4 s.
        let (a, w) = (1.5, std::f64::consts::PI / 2.0);
        let c = tally(20_000, 1e-3, |t| (a * (w * t).sin(), 100.0));
        let rms = c.rms_jerk_mps3.unwrap();
        assert!((rms - a * w / 2f64.sqrt()).abs() < 1e-3, "{rms}");
        assert!((c.peak_abs_jerk_mps3.unwrap() - a * w).abs() < 1e-3);
        let iso = c.max_abs_jerk_1s_mps3.unwrap();
        assert!((iso - 2.0 * a * (w / 2.0).sin()).abs() < 1e-3, "{iso}");
        // The largest 2 s mean deceleration, around the trough: 2 A sin(w L / 2) / (w L), L = 2 s.
        let decel = c.max_decel_2s_mps2.unwrap();
        assert!((decel - a * w.sin() / w).abs() < 2e-3, "{decel}");
    }

    #[test]
    fn a_bang_bang_force_is_on_its_limits_and_reverses_every_step() {
        let c = tally(1000, 1e-3, |t| {
            let k = (t * 1e3).round() as u64;
            (
                0.0,
                if k.is_multiple_of(2) {
                    6000.0
                } else {
                    -12000.0
                },
            )
        });
        assert_eq!(c.on_law_limits_share, Some(1.0));
        assert!((c.force_reversals_per_s.unwrap() - 1000.0).abs() < 1e-6);
        assert!((c.on_actuator_limits_share.unwrap() - 251.0 / 1001.0).abs() < 1e-12);
        let rms = ((501.0 * 6000f64.powi(2) + 500.0 * 12000f64.powi(2)) / 1001.0).sqrt();
        assert!((c.rms_force_n.unwrap() - rms).abs() < 1e-6);
        assert_eq!(c.max_decel_2s_mps2, None, "the samples span 1 s only");
    }

    #[test]
    fn a_force_inside_its_limits_is_not_on_them_and_a_law_without_limits_has_no_share() {
        let c = tally(100, 1e-2, |_| (0.0, 5998.0));
        assert_eq!(c.on_law_limits_share, Some(0.0));
        assert_eq!(c.force_reversals_per_s, Some(0.0));
        let mut free = ComfortTally::default();
        free.push(
            Sample {
                time_s: 0.0,
                accel_mps2: 0.0,
                force_n: 1.0,
                saturated: None,
            },
            None,
        );
        let f = free.comfort();
        assert_eq!(
            (f.on_law_limits_share, f.on_actuator_limits_share),
            (None, None)
        );
    }

    #[test]
    fn the_worst_of_two_runs_keeps_each_figures_larger_value() {
        let smooth = tally(3000, 1e-3, |t| (0.1 * t, 10.0));
        let mut a = ComfortTally::default();
        a.push(
            Sample {
                time_s: 0.0,
                accel_mps2: 0.0,
                force_n: 6000.0,
                saturated: None,
            },
            Some(&LIMITS),
        );
        let mut b = a.clone();
        b.worst_with(&a);
        assert_eq!(b.comfort().on_law_limits_share, Some(1.0));
        let both = smooth.worst_with(&b.comfort());
        assert_eq!(both.on_law_limits_share, Some(1.0));
        assert_eq!(both.rms_jerk_mps3, smooth.rms_jerk_mps3);
    }
}
