//! The platoon as its manoeuvres change it: who is a member, who leads a part, the links every
//! follower is given, and how SUMO's driver is told to drive a car that is not a member. Shared
//! by every kind; pure.

use super::action::Action;
use super::view::View;
use crate::core::ramp::{settle_time_s, Motion};
use crate::core::Link;

/// How long a follower absorbs a switch it was not told of (a car of the traffic), s.
pub const UNPLANNED_SETTLE_S: f64 = 8.0;
/// A joiner's speed command per metre it is off its place beside the slot, 1/s.
const JOIN_POSITION_GAIN_PER_S: f64 = 0.5;
/// How close to its place a joiner or a merging leader must come before its law takes it over,
/// m, and at what relative speed, m/s.
pub const AT_PLACE_M: f64 = 0.5;
const AT_PLACE_MPS: f64 = 0.3;

/// Whether a car `off_m` from its place at `dv_mps` relative to the vehicle ahead is at it.
pub fn at_place((off_m, dv_mps): (f64, f64)) -> bool {
    off_m.abs() < AT_PLACE_M && dv_mps.abs() < AT_PLACE_MPS
}

/// How a speed command to SUMO's driver moves: towards the target's acceleration plus what
/// closes the speed error in `time_constant_s`, at most `accel_mps2`, changed at most at
/// `jerk_mps3`.
struct DriveLimits {
    accel_mps2: f64,
    jerk_mps3: f64,
    time_constant_s: f64,
}

/// A head (a split-off or merging leader) drives gently: its V2V followers feed its
/// acceleration forward, and a step in it would step their force.
const HEAD_DRIVE: DriveLimits = DriveLimits {
    accel_mps2: 1.0,
    jerk_mps3: 2.0,
    time_constant_s: 1.0,
};
/// A joiner keeps beside a platoon that may brake hard (behind a cut-in, at 4 m/s^2).
const JOINER_DRIVE: DriveLimits = DriveLimits {
    accel_mps2: 3.0,
    jerk_mps3: 5.0,
    time_constant_s: 0.5,
};

/// A speed command to SUMO's driver: its speed, m/s, acceleration, m/s^2, and the time it is
/// for, s.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Commanded {
    speed_mps: f64,
    accel_mps2: f64,
    at_s: f64,
}

/// A follower that is no member until its manoeuvre completes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Newcomer {
    pub follower: usize,
    /// Whether it leads the followers behind it until then (a merging leader).
    pub leads: bool,
}

/// One platoon's vehicles as the manoeuvres see and change them.
pub struct Formation {
    /// The platoon's SUMO ids: the leader, then followers.
    pub ids: Vec<String>,
    links: Vec<Link>,
    /// Follower i's radar target at the last step, and the gap and target speed its law was
    /// handed before the switch stage (less the extra gap; None before the first step).
    last_ahead: Vec<Option<String>>,
    last_gap_m: Vec<Option<f64>>,
    last_target_speed_mps: Vec<Option<f64>>,
    /// Follower i's front-to-front spacing r_i, m.
    pub spacing_m: Vec<f64>,
    /// Whether follower i leads a part of the platoon (split off, or not merged yet), and the
    /// speed SUMO's driver keeps it at then, m/s (None: its speed when it began to lead).
    heads: Vec<bool>,
    cruise_mps: Vec<Option<f64>>,
    /// The last speed command to SUMO's driver for follower i.
    commanded: Vec<Option<Commanded>>,
    /// The time between observations, s.
    period_s: f64,
    /// When follower i will have absorbed its last switch, s.
    settled_at_s: Vec<f64>,
}

impl Formation {
    /// The vehicles `ids` (the leader, then followers) at front-to-front spacings `spacing_m`
    /// (follower i's at index i - 1), observed every `period_s`, with `newcomers` not members yet.
    pub fn new(
        ids: Vec<String>,
        spacing_m: Vec<f64>,
        period_s: f64,
        newcomers: impl IntoIterator<Item = Newcomer>,
    ) -> Self {
        let n = ids.len() - 1;
        let link = Link {
            member: true,
            switches: 0,
            v2v_from: 0,
            v2v_leader: 0,
            v2v_ahead: true,
            extra_gap: Motion::default(),
            settle_s: UNPLANNED_SETTLE_S,
        };
        let mut links = vec![link; n];
        let mut heads = vec![false; n];
        for c in newcomers {
            links[c.follower - 1].member = false;
            heads[c.follower - 1] |= c.leads;
        }
        Self {
            links,
            last_ahead: ids[..n].iter().cloned().map(Some).collect(),
            last_gap_m: vec![None; n],
            last_target_speed_mps: vec![None; n],
            settled_at_s: vec![0.0; n],
            spacing_m,
            heads,
            cruise_mps: vec![None; n],
            commanded: vec![None; n],
            period_s,
            ids,
        }
    }

    /// The number of followers.
    pub fn followers(&self) -> usize {
        self.links.len()
    }

    /// Follower links for the step last observed.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// Whether follower i (1..=N) is a member its controller drives.
    pub fn member(&self, i: usize) -> bool {
        self.links[i - 1].member
    }

    /// The leader and every member.
    pub fn members(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.ids.len()).filter(|&i| i == 0 || self.member(i))
    }

    /// Follower i absorbs its next switch over `settle_s`.
    pub fn set_settle(&mut self, i: usize, settle_s: f64) {
        self.links[i - 1].settle_s = settle_s;
    }

    /// Follower i is no member any more: SUMO's driver has it.
    pub fn release(&mut self, i: usize) {
        self.links[i - 1].member = false;
    }

    /// From this step follower i leads the followers behind it, kept by SUMO's driver in lane
    /// at `cruise_mps`, its first command from its speed and acceleration now.
    pub fn lead(&mut self, i: usize, cruise_mps: f64, view: &View) {
        self.links[i - 1].member = false;
        self.heads[i - 1] = true;
        self.cruise_mps[i - 1] = Some(cruise_mps);
        self.commanded[i - 1] = Some(Commanded {
            speed_mps: view.speeds_mps[i],
            accel_mps2: view.accels_mps2[i],
            at_s: view.time_s,
        });
    }

    /// Follower i is in: a member its law drives from this step; its own first radar lock is no
    /// switch. Returns the action that hands it to its plant.
    pub fn capture(&mut self, i: usize, view: &View) -> Action {
        self.heads[i - 1] = false;
        self.links[i - 1].member = true;
        self.last_ahead[i - 1] = view.ahead[i - 1].clone();
        Action::Capture { vehicle: i }
    }

    /// The nearest vehicle in line ahead of follower i, a member or the leader of a part (0:
    /// the leader).
    pub fn in_line_ahead(&self, i: usize) -> usize {
        (1..i)
            .rev()
            .find(|&j| self.member(j) || self.heads[j - 1])
            .unwrap_or(0)
    }

    /// The leader of follower i's part of the platoon (0: the platoon's leader).
    fn head_ahead(&self, i: usize) -> usize {
        (1..i).rev().find(|&j| self.heads[j - 1]).unwrap_or(0)
    }

    /// The first member behind follower i, if any.
    pub fn member_behind(&self, i: usize) -> Option<usize> {
        (i + 1..=self.followers()).find(|&j| self.member(j))
    }

    /// Whether follower i has absorbed its last switch, judged for a state entered at
    /// `entered_s` and now `now_s` (a follower past the last: yes).
    pub fn settled(&self, i: usize, entered_s: f64, now_s: f64) -> bool {
        self.settled_at_s
            .get(i - 1)
            .is_none_or(|&at| entered_s >= at || now_s >= at)
    }

    /// Follower i towards a target moving at `speed_mps` and `accel_mps2` under SUMO's driver,
    /// the command's acceleration and jerk bounded (`HEAD_DRIVE` for a head, else
    /// `JOINER_DRIVE`).
    pub fn drive(&mut self, i: usize, (speed_mps, accel_mps2): (f64, f64), view: &View) -> Action {
        let limits = if self.heads[i - 1] {
            HEAD_DRIVE
        } else {
            JOINER_DRIVE
        };
        // The command is for the next step; the first starts from where SUMO's driver has the car.
        let t = view.time_s + self.period_s;
        let from = self.commanded[i - 1].unwrap_or(Commanded {
            speed_mps: view.speeds_mps[i],
            accel_mps2: view.accels_mps2[i],
            at_s: view.time_s,
        });
        let (v, a) = (from.speed_mps, from.accel_mps2);
        let dt = t - from.at_s;
        let most = limits.accel_mps2;
        let want = (accel_mps2 + (speed_mps - v) / limits.time_constant_s).clamp(-most, most);
        let jerk = limits.jerk_mps3 * dt;
        let a = a + (want - a).clamp(-jerk, jerk);
        let v = v + a * dt;
        let (v, a) = if v > 0.0 { (v, a) } else { (0.0, 0.0) };
        self.commanded[i - 1] = Some(Commanded {
            speed_mps: v,
            accel_mps2: a,
            at_s: t,
        });
        Action::Drive {
            vehicle: i,
            speed_mps: v,
        }
    }

    /// Drives follower i to its place `behind_m` behind the vehicle in line ahead of it, closing
    /// in at up to `approach_mps` (None: at that vehicle's speed); its distance to that place,
    /// m, and its speed relative to that vehicle, m/s.
    pub fn drive_to(
        &mut self,
        i: usize,
        behind_m: f64,
        approach_mps: Option<f64>,
        view: &View,
        actions: &mut Vec<Action>,
    ) -> (f64, f64) {
        let front = self.in_line_ahead(i);
        let off_m = view.positions_m[front] - behind_m - view.positions_m[i];
        let v_front = view.speeds_mps[front];
        let dv = match approach_mps {
            Some(most) => (JOIN_POSITION_GAIN_PER_S * off_m).clamp(-most, most),
            None => 0.0,
        };
        actions.push(self.drive(i, (v_front + dv, view.accels_mps2[front]), view));
        (off_m, view.speeds_mps[i] - v_front)
    }

    /// Keeps each leader of a part at its cruise speed, unless a manoeuvre drove it this step
    /// (its actions from index `from` on).
    pub fn drive_heads(&mut self, view: &View, actions: &mut Vec<Action>, from: usize) {
        for i in 1..=self.heads.len() {
            let by_plan = actions[from..]
                .iter()
                .any(|a| matches!(a, Action::Drive { vehicle, .. } if *vehicle == i));
            if !self.heads[i - 1] || by_plan {
                continue;
            }
            let cruise = *self.cruise_mps[i - 1].get_or_insert(view.speeds_mps[i]);
            actions.push(self.drive(i, (cruise, 0.0), view));
        }
    }

    /// No follower holds an extra gap (before the manoeuvres plan this step's).
    pub fn clear_extra_gaps(&mut self) {
        for l in &mut self.links {
            l.extra_gap = Motion::default();
        }
    }

    /// Follower i holds `gap` beyond its law's reference this step.
    pub fn hold_extra_gap(&mut self, i: usize, gap: Motion) {
        self.links[i - 1].extra_gap = gap;
    }

    /// This step's links from what `view` shows: each follower's senders, and a switch counted
    /// (and its settling timed) when the vehicle its radar is locked on changed.
    pub fn follow(&mut self, view: &View) {
        let t = view.time_s;
        for i in 1..self.links.len() + 1 {
            let ahead = &view.ahead[i - 1];
            let from = self.in_line_ahead(i);
            let head = self.head_ahead(i);
            let link = &mut self.links[i - 1];
            let extra = link.extra_gap;
            let gap_m = view.gaps_m[i - 1] - extra.value;
            let target_speed_mps = view.target_speeds_mps[i - 1] - extra.rate;
            if *ahead != self.last_ahead[i - 1] {
                self.last_ahead[i - 1] = ahead.clone();
                if link.member && ahead.is_some() {
                    link.switches += 1;
                    // As the follower's onboard stack will time the transient (topology.rs).
                    let last = self.last_gap_m[i - 1].zip(self.last_target_speed_mps[i - 1]);
                    if let Some((last_gap_m, last_speed_mps)) = last {
                        let jump = Motion {
                            value: gap_m - last_gap_m,
                            rate: target_speed_mps - last_speed_mps,
                            accel: 0.0,
                        };
                        if jump.value.is_finite() && jump.rate.is_finite() {
                            self.settled_at_s[i - 1] = t + settle_time_s(jump, link.settle_s);
                        }
                    }
                }
            }
            self.last_gap_m[i - 1] = Some(gap_m);
            self.last_target_speed_mps[i - 1] = Some(target_speed_mps);
            link.v2v_from = from as u32;
            link.v2v_leader = head as u32;
            link.v2v_ahead = ahead.as_deref() == Some(self.ids[from].as_str());
        }
    }
}
