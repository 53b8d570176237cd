//! A follower in a platoon that changes. Its law keeps tracking its own spacing reference; this
//! stage moves what the law is handed so that neither a switch of the vehicle ahead (a cut-in, a
//! leave) nor a planned gap change reaches the law as a jump.
//!
//! The law sees a virtual predecessor displaced by an offset o(t): gap - o, the predecessor's
//! speed minus o' and its broadcast accelerations minus o''. The offset is the link's planned
//! extra gap plus a switch transient. At a switch the transient starts where the gap and the
//! predecessor's speed the law sees stay continuous, and comes to rest along a quintic (bounded
//! jerk) over the link's settle time. The observer and filters of every law only ever see those
//! continuous signals, so they are kept as they are: nothing is reset. A broadcast whose source
//! changes (another sender, or a live one after a held one) fades in from the last one handed.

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
    /// The predecessor's and the leader's broadcasts as handed, across changes of their source.
    predecessor: Handover,
    leader: Handover,
    /// The link's V2V senders (predecessor, leader), and the steps they last changed at.
    roles: Option<(u32, u32)>,
    roles_since: [u64; 2],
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
        let switched = link.switches != self.switches;
        if switched {
            self.switches = link.switches;
            self.start_transient(m, link);
        }
        let offset = self.offset(m, link.extra_gap);
        let shaped = Measurement {
            gap_m: m.gap_m - offset.value,
            preceding_speed_mps: m.preceding_speed_mps - offset.rate,
            ..*m
        };
        self.remember(m, &shaped, offset.accel, switched);
        let inbox = self.hand_inbox(m, link, inbox, offset);
        (shaped, inbox)
    }

    /// At a switch of the vehicle ahead: the transient that takes the handed gap and speed from
    /// where they were to the new target's. Value and rate continue the handed gap and speed;
    /// the acceleration keeps the handed speed's rate (the new target's own is not known yet:
    /// taken as 0). The offset's part of that rate is known exactly: only the measured part is
    /// filtered.
    fn start_transient(&mut self, m: &Measurement, link: &Link) {
        let Some(last) = self.last else {
            return;
        };
        let extra = link.extra_gap;
        let a = end_slope(&self.preceding_speeds) - last.offset_accel_mps2;
        let start = Motion {
            value: m.gap_m - extra.value - last.gap_at(m.time_s),
            rate: m.preceding_speed_mps - extra.rate - last.preceding_speed_at(m.time_s, a),
            accel: -extra.accel - a,
        };
        let settle = Quintic::new(start, 0.0, settle_time_s(start, link.settle_s));
        self.transient = Some((settle, m.time_s));
    }

    /// What is taken off the measured gap (value), preceding speed (rate) and the broadcasts'
    /// accelerations (accel) at `m`: the link's extra gap and any transient still running.
    fn offset(&mut self, m: &Measurement, extra: Motion) -> Motion {
        let transient = match self.transient {
            Some((q, t0)) if m.time_s - t0 < q.duration_s() => q.at(m.time_s - t0),
            _ => {
                self.transient = None;
                Motion::default()
            }
        };
        Motion {
            value: extra.value + transient.value,
            rate: extra.rate + transient.rate,
            accel: extra.accel + transient.accel,
        }
    }

    /// Keeps the measured preceding speeds of the last `RATE_WINDOW_S` (since the switch) and
    /// what was handed at `m`.
    fn remember(
        &mut self,
        m: &Measurement,
        shaped: &Measurement,
        offset_accel: f64,
        switched: bool,
    ) {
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
            offset_accel_mps2: offset_accel,
        });
    }

    /// The broadcasts handed at `m`. The one of the vehicle ahead moves with it by `offset`;
    /// another's (the last one held while the vehicle ahead was its sender) is handed as it was,
    /// ageing as under radio loss.
    fn hand_inbox(&mut self, m: &Measurement, link: &Link, inbox: Inbox, offset: Motion) -> Inbox {
        let moved = |v: V2v| V2v {
            speed_mps: v.speed_mps - offset.rate,
            accel_mps2: v.accel_mps2 - offset.accel,
            desired_accel_mps2: v.desired_accel_mps2 - offset.accel,
            ..v
        };
        if link.v2v_ahead {
            self.frozen = inbox.predecessor.map(moved);
        }
        // The senders' roles change with the link: a broadcast sent from that step on may mean
        // another thing (a SUMO-driven car sends its measured acceleration, a member its
        // command's), and arrives a step later.
        let roles = Some((link.v2v_from, link.v2v_leader));
        if self.roles != roles {
            if self.roles.is_some() {
                self.roles_since = [self.roles_since[1], m.seq];
            }
            self.roles = roles;
        }
        let [before, since] = self.roles_since;
        let epoch = |v: &V2v| if v.seq >= since { since } else { before };
        let (t, settle_s) = (m.time_s, link.settle_s);
        let predecessor = self
            .frozen
            .map(|v| (v, (v.vehicle, link.v2v_ahead, epoch(&v))));
        let leader = inbox.leader.map(|v| (v, (v.vehicle, true, epoch(&v))));
        Inbox {
            predecessor: self.predecessor.hand(predecessor, t, settle_s),
            leader: self.leader.hand(leader, t, settle_s),
        }
    }
}

/// One broadcast stream as a law is handed it. When its source changes (another sender, the
/// held broadcast of the vehicle ahead giving way to a live one, or a sender whose role
/// changed: a joiner taken over, a head split off or merged), the handed speed and
/// accelerations move from the last handed to the new source's along a quintic over the settle
/// time: a feedforward law would otherwise step its force by its gain times the difference.
#[derive(Clone, Copy, Debug, Default)]
struct Handover {
    /// The source of the last handed broadcast.
    source: Option<Source>,
    last: Option<V2v>,
    /// Handed minus new at the change (m/s, m/s^2, m/s^2), its fade from 1 to 0 and its start, s.
    fade: Option<([f64; 3], Quintic, f64)>,
}

/// Where a handed broadcast comes from: (sender, live rather than held, the step from which
/// the senders' roles it was sent under held).
type Source = (u32, bool, u64);

impl Handover {
    fn hand(&mut self, new: Option<(V2v, Source)>, t: f64, settle_s: f64) -> Option<V2v> {
        let (v, source) = new?;
        let source = Some(source);
        if let (Some(last), true) = (self.last, self.source.is_some() && self.source != source) {
            let d = [
                last.speed_mps - v.speed_mps,
                last.accel_mps2 - v.accel_mps2,
                last.desired_accel_mps2 - v.desired_accel_mps2,
            ];
            let one = Motion {
                value: 1.0,
                ..Motion::default()
            };
            self.fade = Some((d, Quintic::new(one, 0.0, settle_s.max(f64::EPSILON)), t));
        }
        self.source = source;
        let w = match self.fade {
            Some((d, q, t0)) if t - t0 < q.duration_s() => Some((d, q.at(t - t0).value)),
            _ => {
                self.fade = None;
                None
            }
        };
        let handed = match w {
            Some((d, w)) => V2v {
                speed_mps: v.speed_mps + w * d[0],
                accel_mps2: v.accel_mps2 + w * d[1],
                desired_accel_mps2: v.desired_accel_mps2 + w * d[2],
                ..v
            },
            None => v,
        };
        self.last = Some(handed);
        Some(handed)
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

    fn broadcast(vehicle: u32, accel_mps2: f64) -> V2v {
        V2v {
            vehicle,
            seq: 0,
            speed_mps: 25.0,
            accel_mps2,
            desired_accel_mps2: accel_mps2,
        }
    }

    #[test]
    fn a_new_source_fades_in_from_the_last_handed_broadcast() {
        let mut h = Handover::default();
        assert_eq!(
            h.hand(Some((broadcast(2, 0.0), (2, true, 0))), 0.0, 4.0)
                .unwrap()
                .accel_mps2,
            0.0
        );
        // The same sender, held then live again: a change of source.
        let held = h
            .hand(Some((broadcast(2, 0.0), (2, false, 0))), 1.0, 4.0)
            .unwrap();
        assert_eq!(held.accel_mps2, 0.0);
        let first = h
            .hand(Some((broadcast(2, 1.5), (2, true, 0))), 2.0, 4.0)
            .unwrap();
        assert!(first.accel_mps2.abs() < 1e-12, "{}", first.accel_mps2);
        let mid = h
            .hand(Some((broadcast(2, 1.5), (2, true, 0))), 4.0, 4.0)
            .unwrap();
        assert!((mid.accel_mps2 - 0.75).abs() < 1e-9, "{}", mid.accel_mps2);
        let done = h
            .hand(Some((broadcast(2, 1.5), (2, true, 0))), 6.0, 4.0)
            .unwrap();
        assert_eq!(done.accel_mps2, 1.5);
        // Another sender.
        let other = h
            .hand(Some((broadcast(1, -1.0), (1, true, 0))), 7.0, 4.0)
            .unwrap();
        assert_eq!(other.accel_mps2, 1.5);
        assert_eq!(other.vehicle, 1);
    }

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
