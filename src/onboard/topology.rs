//! A follower in a platoon that changes. Its law keeps tracking its own spacing reference; this
//! stage moves what the law is handed so that neither a switch of the vehicle ahead (a cut-in, a
//! leave) nor a planned gap change reaches the law as a jump.
//!
//! The law sees a virtual predecessor displaced by an offset o(t): gap - o, the predecessor's
//! speed minus o' and its broadcast accelerations minus o''. The offset is the link's planned
//! extra gap plus a switch transient. At a switch the transient starts where the gap and the
//! predecessor's speed the law sees stay continuous, and comes to rest along a quintic (bounded
//! jerk) over the link's settle time. The observer and filters of every law only ever see those
//! continuous signals, so they are kept as they are: nothing is reset.

use crate::core::ramp::{settle_time_s, Motion, Quintic};
use crate::core::{Inbox, Link, Measurement, V2v};
use nalgebra::{Matrix3, Vector3};
use std::collections::VecDeque;

/// How far back the measured predecessor speed is fitted for its rate at a switch, s. A
/// quadratic fit has no lag for a constant jerk; a low-pass of 0.1 s lagged 0.4 m/s^2 behind a
/// leaver ending its gap ramp, and the paper's law answers each m/s^2 of a wrong rate with
/// about 340 N per 1 ms step.
const RATE_WINDOW_S: f64 = 0.1;

/// What the law was handed at the last step.
#[derive(Clone, Copy, Debug)]
struct Handed {
    time_s: f64,
    gap_m: f64,
    preceding_speed_mps: f64,
    speed_mps: f64,
    /// The offset's acceleration, m/s^2.
    offset_accel_mps2: f64,
}

impl Handed {
    /// The gap it would hand at `t` with no switch: the last one moved on by the closing speed.
    fn gap_at(&self, t: f64) -> f64 {
        self.gap_m + (self.preceding_speed_mps - self.speed_mps) * (t - self.time_s)
    }

    /// The predecessor speed it would hand at `t` with no switch, at rate `accel`.
    fn preceding_speed_at(&self, t: f64, accel_mps2: f64) -> f64 {
        self.preceding_speed_mps + accel_mps2 * (t - self.time_s)
    }
}

/// The shaping state of one follower.
#[derive(Clone, Debug, Default)]
pub struct Topology {
    last: Option<Handed>,
    switches: u32,
    /// The switch transient and the time it began, s.
    transient: Option<(Quintic, f64)>,
    /// The last predecessor broadcast held while the vehicle ahead was its sender.
    frozen: Option<V2v>,
    /// The measured predecessor speed over the last `RATE_WINDOW_S` since the last switch:
    /// (time, s; speed, m/s).
    preceding_speeds: VecDeque<(f64, f64)>,
}

impl Topology {
    /// Forgets the past: the next member step starts without a transient.
    pub fn leave(&mut self, link: &Link) {
        *self = Self {
            switches: link.switches,
            ..Self::default()
        };
    }

    /// A law taking over a car that moves (a joiner): the transient starts at its spacing error
    /// `error_m` (less the extra gap) and closing speed, so that the law starts at rest, with no
    /// error and no error rate, and the real gap reaches it along the same quintic as a switch.
    pub fn take_over(&mut self, m: &Measurement, link: &Link, error_m: f64) {
        let extra = link.extra_gap;
        let start = Motion {
            value: error_m,
            rate: m.preceding_speed_mps - extra.rate - m.speed_mps,
            accel: -extra.accel - m.accel_mps2,
        };
        let settle = Quintic::new(start, 0.0, settle_time_s(start, link.settle_s));
        self.transient = Some((settle, m.time_s));
        self.switches = link.switches;
    }

    /// What the law is handed at this step for measurement `m` and held broadcasts `inbox`.
    pub fn shape(&mut self, m: &Measurement, link: &Link, inbox: Inbox) -> (Measurement, Inbox) {
        let extra = link.extra_gap;
        let switched = link.switches != self.switches;
        if switched {
            self.switches = link.switches;
            if let Some(last) = self.last {
                // Value and rate continue the handed gap and speed; the acceleration keeps the
                // handed speed's rate (the new target's own is not known yet: taken as 0). The
                // offset's part of that rate is known exactly: only the measured part is filtered.
                let a = end_slope(&self.preceding_speeds) - last.offset_accel_mps2;
                let start = Motion {
                    value: m.gap_m - extra.value - last.gap_at(m.time_s),
                    rate: m.preceding_speed_mps - extra.rate - last.preceding_speed_at(m.time_s, a),
                    accel: -extra.accel - a,
                };
                let settle = Quintic::new(start, 0.0, settle_time_s(start, link.settle_s));
                self.transient = Some((settle, m.time_s));
            }
        }
        let transient = match self.transient {
            Some((q, t0)) if m.time_s - t0 < q.duration_s() => q.at(m.time_s - t0),
            _ => {
                self.transient = None;
                Motion::default()
            }
        };
        let offset = Motion {
            value: extra.value + transient.value,
            rate: extra.rate + transient.rate,
            accel: extra.accel + transient.accel,
        };
        let shaped = Measurement {
            gap_m: m.gap_m - offset.value,
            preceding_speed_mps: m.preceding_speed_mps - offset.rate,
            ..*m
        };
        if switched {
            self.preceding_speeds.clear();
        }
        while self
            .preceding_speeds
            .front()
            .is_some_and(|&(t, _)| m.time_s - t > RATE_WINDOW_S)
        {
            self.preceding_speeds.pop_front();
        }
        self.preceding_speeds
            .push_back((m.time_s, m.preceding_speed_mps));
        self.last = Some(Handed {
            time_s: m.time_s,
            gap_m: shaped.gap_m,
            preceding_speed_mps: shaped.preceding_speed_mps,
            speed_mps: m.speed_mps,
            offset_accel_mps2: offset.accel,
        });
        // The broadcast of the vehicle ahead moves with it; another's (the last one held while
        // the vehicle ahead was its sender) is handed as it was, ageing as under radio loss.
        let moved = |v: V2v| V2v {
            speed_mps: v.speed_mps - offset.rate,
            accel_mps2: v.accel_mps2 - offset.accel,
            desired_accel_mps2: v.desired_accel_mps2 - offset.accel,
            ..v
        };
        if link.v2v_ahead {
            self.frozen = inbox.predecessor.map(moved);
        }
        let inbox = Inbox {
            predecessor: self.frozen,
            leader: inbox.leader,
        };
        (shaped, inbox)
    }
}

/// The slope at the last sample of the least-squares quadratic through `samples` (time, value);
/// 0 with fewer than three.
fn end_slope(samples: &VecDeque<(f64, f64)>) -> f64 {
    let Some(&(t_end, _)) = samples.back() else {
        return 0.0;
    };
    if samples.len() < 3 {
        return 0.0;
    }
    let (mut a, mut b) = (Matrix3::zeros(), Vector3::zeros());
    for &(t, v) in samples {
        let p = Vector3::new(1.0, t - t_end, (t - t_end).powi(2));
        a += p * p.transpose();
        b += p * v;
    }
    a.lu().solve(&b).map_or(0.0, |c| c[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_end_slope_of_a_quadratic_is_exact() {
        let samples: VecDeque<(f64, f64)> = (0..100)
            .map(|k| {
                let t = 12.9 + 0.001 * k as f64;
                (t, 25.0 + 0.3 * (t - 13.0) - 2.0 * (t - 13.0).powi(2))
            })
            .collect();
        let t_end = 12.9 + 0.099;
        let want = 0.3 - 4.0 * (t_end - 13.0);
        assert!(
            (end_slope(&samples) - want).abs() < 1e-6,
            "{}",
            end_slope(&samples)
        );
        assert_eq!(end_slope(&samples.iter().take(2).copied().collect()), 0.0);
    }
}
