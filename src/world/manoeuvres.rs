//! The platoon's manoeuvres as explicit state machines, after plexe-pyapi's: each step they read
//! what the network shows (who is ahead of whom, on which lane), move to their next state, say
//! what SUMO must do before the next step, and give every follower its link for the step.
//! Pure: SUMO is reached by the SUMO world, which carries out the actions.

use crate::core::ramp::{settle_time_s, Motion, Quintic};
use crate::core::Link;
use crate::scenario::file::manoeuvre::ManoeuvreSection;
use crate::world::ManoeuvreState as State;
use crate::world::WorldEvent;

/// How long a follower absorbs a switch it was not told of (a car of the traffic), s.
const UNPLANNED_SETTLE_S: f64 = 8.0;
/// How often a refusal is repeated in the events while a manoeuvre waits for room, s.
const REFUSAL_EVERY_S: f64 = 1.0;
/// A joiner's speed command per metre it is off its place beside the slot, 1/s.
const JOIN_POSITION_GAIN_PER_S: f64 = 0.5;
/// How close to its place a joiner or a merging leader must be, m, and at what relative speed, m/s.
use crate::scenario::file::manoeuvre::AT_PLACE_M as JOIN_AT_M;
const JOIN_AT_MPS: f64 = 0.3;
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

/// What the network shows at a step, in platoon order (the leader, then followers 1..=N).
pub struct View<'a> {
    pub time_s: f64,
    /// Follower i's radar target (SUMO's leader) at index i - 1; empty: nothing ahead.
    pub ahead: &'a [String],
    /// Follower i's radar gap, m, and its target's speed, m/s, at index i - 1.
    pub gaps_m: &'a [f64],
    pub target_speeds_mps: &'a [f64],
    /// Each platoon vehicle's lane index; None when it is not in the network.
    pub lanes: &'a [Option<u32>],
    /// Each platoon vehicle's position along the route, m, speed, m/s, and acceleration, m/s^2.
    pub positions_m: &'a [f64],
    pub speeds_mps: &'a [f64],
    pub accels_mps2: &'a [f64],
    /// Each cut-in car's lane index, in manoeuvre order (None: not in the network).
    pub cutters: &'a [Option<u32>],
    /// Whether the probed lane (`Conductor::probe`) has room beside every member.
    pub lane_clear: Option<bool>,
}

/// What SUMO must do before the next step.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Put car `vehicle_id` on `lane` beside the gap between platoon vehicles `ahead` and `behind`.
    Insert {
        vehicle_id: String,
        vehicle_type: String,
        lane: u32,
        ahead: usize,
        behind: usize,
    },
    /// Platoon vehicle or cut-in car to `lane`.
    ChangeLane { vehicle: Target, lane: u32 },
    /// Hand platoon vehicle i to SUMO's driver model, bound for `exit_edge` if given.
    Release {
        vehicle: usize,
        exit_edge: Option<String>,
    },
    /// SUMO's driver model drives platoon vehicle i (a joiner, the leader of a part) at
    /// `speed_mps`, safely, in lane.
    Drive { vehicle: usize, speed_mps: f64 },
    /// Platoon vehicle i (a joiner or a merging leader that is in) is driven by its plant from now on.
    Capture { vehicle: usize },
}

/// A vehicle an action concerns.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    Platoon(usize),
    Car(String),
}

struct Plan {
    spec: ManoeuvreSection,
    state: State,
    entered_s: f64,
    refused_s: Option<f64>,
    /// A leave's or a join's lane change has been asked for.
    changing_lane: bool,
    /// When a leave's or a join's gap began to open, s.
    opened_s: f64,
    /// The lane a joiner changes to, and the member behind its slot (None: it joins the tail).
    lane: u32,
    behind: Option<usize>,
}

/// Every manoeuvre of one platoon and the links they give its followers.
pub struct Conductor {
    plans: Vec<Plan>,
    links: Vec<Link>,
    /// Follower i's radar target at the last step, and the gap and target speed its law was
    /// handed before the switch stage (less the extra gap).
    last_ahead: Vec<String>,
    last_gap_m: Vec<f64>,
    last_target_speed_mps: Vec<f64>,
    /// Follower i's front-to-front spacing r_i, m.
    spacing_m: Vec<f64>,
    /// Whether follower i leads a part of the platoon (split off, or not merged yet), and the
    /// speed SUMO's driver keeps it at then, m/s (NaN: its speed when it began to lead).
    heads: Vec<bool>,
    cruise_mps: Vec<f64>,
    /// The last speed command to SUMO's driver for follower i: its speed, m/s, acceleration,
    /// m/s^2, and the time it is for, s.
    commanded: Vec<Option<(f64, f64, f64)>>,
    /// The time between observations, s.
    period_s: f64,
    /// When follower i will have absorbed its last switch, s.
    settled_at_s: Vec<f64>,
    /// The platoon's SUMO ids: the leader, then followers.
    ids: Vec<String>,
    actions: Vec<Action>,
    events: Vec<WorldEvent>,
    /// The time of the step being observed, s.
    now_s: f64,
}

impl Conductor {
    /// The manoeuvres of a platoon whose vehicles are `ids` (the leader first) at front-to-front
    /// spacings `spacing_m` (follower i's at index i - 1).
    /// The conductor of `manoeuvres` for the vehicles `ids` (the leader, then followers), at
    /// front-to-front spacings `spacing_m`, observed every `period_s`.
    pub fn new(
        manoeuvres: &[ManoeuvreSection],
        ids: Vec<String>,
        spacing_m: Vec<f64>,
        period_s: f64,
    ) -> Self {
        let n = ids.len() - 1;
        let mut links = vec![
            Link {
                member: true,
                switches: 0,
                v2v_from: 0,
                v2v_leader: 0,
                v2v_ahead: true,
                extra_gap: Motion::default(),
                settle_s: UNPLANNED_SETTLE_S,
            };
            n
        ];
        for j in manoeuvres.iter().filter_map(ManoeuvreSection::newcomer) {
            links[j - 1].member = false;
        }
        let mut heads = vec![false; n];
        for m in manoeuvres {
            if let ManoeuvreSection::Merge { follower, .. } = m {
                heads[follower - 1] = true;
            }
        }
        Self {
            plans: manoeuvres
                .iter()
                .map(|m| Plan {
                    spec: m.clone(),
                    state: State::Waiting,
                    entered_s: 0.0,
                    refused_s: None,
                    changing_lane: false,
                    opened_s: 0.0,
                    lane: 0,
                    behind: None,
                })
                .collect(),
            links,
            last_ahead: (0..n).map(|i| ids[i].clone()).collect(),
            last_gap_m: vec![f64::NAN; n],
            last_target_speed_mps: vec![f64::NAN; n],
            settled_at_s: vec![0.0; n],
            spacing_m,
            heads,
            cruise_mps: vec![f64::NAN; n],
            commanded: vec![None; n],
            period_s,
            ids,
            actions: Vec::new(),
            events: Vec::new(),
            now_s: 0.0,
        }
    }

    /// The cut-in cars' ids, in manoeuvre order, for the view.
    pub fn cutters(&self) -> Vec<String> {
        self.plans
            .iter()
            .filter_map(|p| match &p.spec {
                ManoeuvreSection::CutIn { vehicle_id, .. } => Some(vehicle_id.clone()),
                _ => None,
            })
            .collect()
    }

    /// The lane whose room the next view should report and the platoon vehicles it must have
    /// room beside, when a lane change waits for it.
    pub fn probe(&self) -> Option<(u32, Vec<usize>)> {
        self.plans.iter().find_map(|p| match (&p.spec, p.state) {
            (ManoeuvreSection::LaneChange { lane, .. }, State::WaitingForRoom) => {
                let all = (0..self.ids.len()).filter(|&i| i == 0 || self.member(i));
                Some((*lane, all.collect()))
            }
            (ManoeuvreSection::Leave { lane, follower, .. }, State::Leaving) => {
                Some((*lane, vec![*follower]))
            }
            (ManoeuvreSection::Join { follower, .. }, State::ChangingLane) => {
                Some((p.lane, vec![*follower]))
            }
            _ => None,
        })
    }

    /// Whether follower i (1..=N) is a member its controller drives.
    pub fn member(&self, i: usize) -> bool {
        self.links[i - 1].member
    }

    /// The followers whose plants take over from SUMO's driver before the next step.
    pub fn captured(&self) -> impl Iterator<Item = usize> + '_ {
        self.actions.iter().filter_map(|a| match a {
            Action::Capture { vehicle } => Some(*vehicle),
            _ => None,
        })
    }

    /// Follower links for the step last observed.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// What SUMO must do before the next step; taken once.
    pub fn take_actions(&mut self) -> Vec<Action> {
        std::mem::take(&mut self.actions)
    }

    /// State changes and refusals of the step last observed; taken once.
    pub fn take_events(&mut self) -> Vec<WorldEvent> {
        std::mem::take(&mut self.events)
    }

    /// Moves every manoeuvre on by what `view` shows and sets this step's links.
    pub fn observe(&mut self, view: &View) {
        let t = view.time_s;
        self.now_s = t;
        let driven = self.actions.len();
        for k in 0..self.plans.len() {
            self.advance(k, view);
        }
        self.drive_heads(view, driven);
        self.plan_gaps(t);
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
                if link.member && !ahead.is_empty() {
                    link.switches += 1;
                    // As the follower's onboard stack will time the transient (topology.rs).
                    let jump = Motion {
                        value: gap_m - self.last_gap_m[i - 1],
                        rate: target_speed_mps - self.last_target_speed_mps[i - 1],
                        accel: 0.0,
                    };
                    if jump.value.is_finite() && jump.rate.is_finite() {
                        self.settled_at_s[i - 1] = t + settle_time_s(jump, link.settle_s);
                    }
                }
            }
            self.last_gap_m[i - 1] = gap_m;
            self.last_target_speed_mps[i - 1] = target_speed_mps;
            link.v2v_from = from as u32;
            link.v2v_leader = head as u32;
            link.v2v_ahead = *ahead == self.ids[from];
        }
    }

    /// Keeps each leader of a part at its cruise speed, unless a manoeuvre drove it this step
    /// (its actions from index `from` on).
    fn drive_heads(&mut self, view: &View, from: usize) {
        for i in 1..=self.heads.len() {
            let by_plan = self.actions[from..]
                .iter()
                .any(|a| matches!(a, Action::Drive { vehicle, .. } if *vehicle == i));
            if !self.heads[i - 1] || by_plan {
                continue;
            }
            if self.cruise_mps[i - 1].is_nan() {
                self.cruise_mps[i - 1] = view.speeds_mps[i];
            }
            self.drive(i, (self.cruise_mps[i - 1], 0.0), view);
        }
    }

    /// Follower i towards a target moving at `speed_mps` and `accel_mps2` under SUMO's driver,
    /// the command's acceleration and jerk
    /// bounded (`HEAD_DRIVE` for a head, else `JOINER_DRIVE`).
    fn drive(&mut self, i: usize, (speed_mps, accel_mps2): (f64, f64), view: &View) {
        let limits = if self.heads[i - 1] {
            HEAD_DRIVE
        } else {
            JOINER_DRIVE
        };
        // The command is for the next step; the first starts from where SUMO's driver has the car.
        let t = view.time_s + self.period_s;
        let (v, a, at) =
            self.commanded[i - 1].unwrap_or((view.speeds_mps[i], view.accels_mps2[i], view.time_s));
        let dt = t - at;
        let most = limits.accel_mps2;
        let want = (accel_mps2 + (speed_mps - v) / limits.time_constant_s).clamp(-most, most);
        let jerk = limits.jerk_mps3 * dt;
        let a = a + (want - a).clamp(-jerk, jerk);
        let v = v + a * dt;
        let (v, a) = if v > 0.0 { (v, a) } else { (0.0, 0.0) };
        self.commanded[i - 1] = Some((v, a, t));
        self.actions.push(Action::Drive {
            vehicle: i,
            speed_mps: v,
        });
    }

    /// The planned extra gaps at `t`: a leaver's, and the gap the member behind a joiner's slot
    /// opens for it until the joiner is in.
    fn plan_gaps(&mut self, t: f64) {
        for l in &mut self.links {
            l.extra_gap = Motion::default();
        }
        for p in &self.plans {
            let (i, open_m, ramp_s) = match (&p.spec, p.state) {
                (
                    ManoeuvreSection::Leave {
                        follower,
                        open_gap_m,
                        ramp_s,
                        ..
                    },
                    State::OpeningGap | State::Leaving,
                ) => (*follower, *open_gap_m, *ramp_s),
                (
                    ManoeuvreSection::Split {
                        follower,
                        open_gap_m,
                        ramp_s,
                        ..
                    },
                    State::OpeningGap,
                ) => (*follower, *open_gap_m, *ramp_s),
                (
                    ManoeuvreSection::Join { ramp_s, .. },
                    State::OpeningGap | State::ChangingLane,
                ) => {
                    let Some(b) = p.behind else { continue };
                    (b, self.join_gap_m(&p.spec), *ramp_s)
                }
                _ => continue,
            };
            let ramp = Quintic::new(Motion::default(), open_m, ramp_s);
            self.links[i - 1].extra_gap = ramp.at(t - p.opened_s);
        }
    }

    /// How far a join opens the gap behind the joiner's slot, m.
    fn join_gap_m(&self, spec: &ManoeuvreSection) -> f64 {
        match spec {
            ManoeuvreSection::Join {
                follower,
                open_gap_m,
                ..
            } => open_gap_m.unwrap_or(self.spacing_m[follower - 1]),
            _ => unreachable!("only a join opens a gap for a joiner"),
        }
    }

    /// Drives follower `i` of manoeuvre k to its place `behind_m` behind the vehicle in line
    /// ahead of it; its distance to that place, m, and its speed relative to that vehicle, m/s.
    fn drive_to(
        &mut self,
        k: usize,
        i: usize,
        behind_m: f64,
        view: &View,
        approach: bool,
    ) -> (f64, f64) {
        let approach_mps = match self.plans[k].spec {
            ManoeuvreSection::Join { approach_mps, .. }
            | ManoeuvreSection::Merge { approach_mps, .. } => approach_mps,
            _ => unreachable!("only a join or a merge drives a car to a place"),
        };
        let front = self.in_line_ahead(i);
        let off_m = view.positions_m[front] - behind_m - view.positions_m[i];
        let v_front = view.speeds_mps[front];
        let dv = if approach {
            (JOIN_POSITION_GAIN_PER_S * off_m).clamp(-approach_mps, approach_mps)
        } else {
            0.0
        };
        self.drive(i, (v_front + dv, view.accels_mps2[front]), view);
        (off_m, view.speeds_mps[i] - v_front)
    }

    /// Drives joiner k's car beside its slot, centred in the opening gap (`drive_to`).
    fn drive_joiner(&mut self, k: usize, view: &View, approach: bool) -> (f64, f64) {
        let i = self.plans[k].spec.joiner().expect("a join");
        let behind_m = 0.5 * (self.spacing_m[i - 1] + self.join_gap_m(&self.plans[k].spec));
        self.drive_to(k, i, behind_m, view, approach)
    }

    /// The nearest vehicle in line ahead of follower i, a member or the leader of a part (0:
    /// the leader).
    fn in_line_ahead(&self, i: usize) -> usize {
        (1..i)
            .rev()
            .find(|&j| self.member(j) || self.heads[j - 1])
            .unwrap_or(0)
    }

    /// The leader of follower i's part of the platoon (0: the platoon's leader).
    fn head_ahead(&self, i: usize) -> usize {
        (1..i).rev().find(|&j| self.heads[j - 1]).unwrap_or(0)
    }

    fn enter(&mut self, k: usize, state: State, t: f64, reason: Option<String>) {
        let p = &mut self.plans[k];
        p.state = state;
        p.entered_s = t;
        p.refused_s = None;
        self.events.push(WorldEvent::Manoeuvre {
            index: k + 1,
            manoeuvre: p.spec.kind().to_string(),
            state,
            reason,
        });
    }

    /// A refusal while waiting for room, said once every `REFUSAL_EVERY_S`.
    fn refuse(&mut self, k: usize, t: f64, reason: String) {
        let p = &mut self.plans[k];
        if p.refused_s.is_some_and(|r| t - r < REFUSAL_EVERY_S) {
            return;
        }
        p.refused_s = Some(t);
        self.events.push(WorldEvent::ManoeuvreRefused {
            index: k + 1,
            manoeuvre: p.spec.kind().to_string(),
            reason,
        });
    }

    fn advance(&mut self, k: usize, view: &View) {
        let t = view.time_s;
        let (state, entered) = (self.plans[k].state, self.plans[k].entered_s);
        if state.is_final() {
            return;
        }
        let spec = self.plans[k].spec.clone();
        let joiner = matches!(spec, ManoeuvreSection::Join { .. });
        if joiner && matches!(state, State::Waiting) && t + 1e-9 < spec.start_s() {
            self.drive_joiner(k, view, false);
            return;
        }
        if state == State::Waiting {
            if t + 1e-9 < spec.start_s() {
                return;
            }
        } else if t - entered > spec.timeout_s() {
            let why = format!("timeout: still {state} after {} s", spec.timeout_s());
            return self.enter(k, State::Failed, t, Some(why));
        }
        let cutter = self
            .plans
            .iter()
            .take(k)
            .filter(|p| matches!(p.spec, ManoeuvreSection::CutIn { .. }))
            .count();
        match (&spec, state) {
            (
                ManoeuvreSection::CutIn {
                    follower,
                    vehicle_id,
                    vehicle_type,
                    from_lane,
                    ..
                },
                State::Waiting,
            ) => {
                let ahead = self.in_line_ahead(*follower);
                self.actions.push(Action::Insert {
                    vehicle_id: vehicle_id.clone(),
                    vehicle_type: vehicle_type.clone(),
                    lane: *from_lane,
                    ahead,
                    behind: *follower,
                });
                self.enter(k, State::Inserting, t, None);
            }
            (ManoeuvreSection::CutIn { follower, .. }, State::Inserting) => {
                if view.cutters[cutter].is_some() {
                    let lane = view.lanes[*follower].unwrap_or(0);
                    self.actions.push(Action::ChangeLane {
                        vehicle: Target::Car(self.cutter_id(k)),
                        lane,
                    });
                    self.enter(k, State::CuttingIn, t, None);
                } else if t - entered >= 1.0 {
                    let ManoeuvreSection::CutIn { from_lane, .. } = spec else {
                        unreachable!()
                    };
                    let why = format!(
                        "no gap on lane {from_lane}: SUMO has not inserted the car beside \
                         follower {follower}'s gap"
                    );
                    self.refuse(k, t, why);
                }
            }
            (
                ManoeuvreSection::CutIn {
                    follower,
                    vehicle_id,
                    ..
                },
                State::CuttingIn,
            ) if view.ahead[follower - 1] == *vehicle_id => {
                self.links[follower - 1].settle_s = spec_settle(&spec);
                self.enter(k, State::InGap, t, None);
            }
            (
                ManoeuvreSection::CutIn {
                    leave_s,
                    from_lane,
                    settle_s,
                    ..
                },
                State::InGap,
            ) => match leave_s {
                Some(l) if t + 1e-9 >= *l => {
                    self.actions.push(Action::ChangeLane {
                        vehicle: Target::Car(self.cutter_id(k)),
                        lane: *from_lane,
                    });
                    self.enter(k, State::CuttingOut, t, None);
                }
                None if t - entered >= *settle_s && self.settled(k) => {
                    self.enter(k, State::Completed, t, None)
                }
                _ => {}
            },
            (ManoeuvreSection::CutIn { follower, .. }, State::CuttingOut) => {
                let ahead = self.in_line_ahead(*follower);
                if view.ahead[follower - 1] == self.ids[ahead] {
                    self.enter(k, State::ClosingUp, t, None);
                }
            }
            (ManoeuvreSection::CutIn { .. }, State::ClosingUp) if self.settled(k) => {
                self.enter(k, State::Completed, t, None);
            }
            (ManoeuvreSection::Join { .. }, State::Waiting) => {
                self.drive_joiner(k, view, true);
                self.enter(k, State::GoingToPosition, t, None);
            }
            (ManoeuvreSection::Join { follower, .. }, State::GoingToPosition) => {
                let (off_m, dv) = self.drive_joiner(k, view, true);
                if off_m.abs() < JOIN_AT_M && dv.abs() < JOIN_AT_MPS {
                    let behind = (follower + 1..=self.links.len()).find(|&j| self.member(j));
                    let front = self.in_line_ahead(*follower);
                    let p = &mut self.plans[k];
                    p.behind = behind;
                    p.opened_s = t;
                    p.lane = view.lanes[front].unwrap_or(0);
                    p.changing_lane = false;
                    if let Some(b) = behind {
                        self.links[b - 1].settle_s = spec_settle(&spec);
                    }
                    self.enter(k, State::OpeningGap, t, None);
                }
            }
            (ManoeuvreSection::Join { ramp_s, .. }, State::OpeningGap) => {
                self.drive_joiner(k, view, true);
                let open = self.plans[k].behind.is_none() || t - entered + 1e-9 >= *ramp_s;
                if open {
                    self.enter(k, State::ChangingLane, t, None);
                }
            }
            (ManoeuvreSection::Join { follower, .. }, State::ChangingLane) => {
                let lane = self.plans[k].lane;
                let front = self.ids[self.in_line_ahead(*follower)].as_str();
                if view.lanes[*follower] == Some(lane) && view.ahead[follower - 1] == front {
                    // In: its law drives it from this step; its own first radar lock is no switch.
                    self.links[follower - 1].member = true;
                    self.last_ahead[follower - 1] = view.ahead[follower - 1].clone();
                    self.actions.push(Action::Capture { vehicle: *follower });
                    self.enter(k, State::ClosingUp, t, None);
                    return;
                }
                self.drive_joiner(k, view, true);
                if self.plans[k].changing_lane {
                    return;
                }
                if view.lane_clear == Some(true) {
                    self.actions.push(Action::ChangeLane {
                        vehicle: Target::Platoon(*follower),
                        lane,
                    });
                    self.plans[k].changing_lane = true;
                } else {
                    let why = format!("no gap on lane {lane} beside follower {follower}'s slot");
                    self.refuse(k, t, why);
                }
            }
            (ManoeuvreSection::Join { settle_s, .. }, State::ClosingUp)
                if t - entered + 1e-9 >= *settle_s && self.settled(k) =>
            {
                self.enter(k, State::Completed, t, None);
            }
            (ManoeuvreSection::Split { .. }, State::Waiting) => {
                self.plans[k].opened_s = t;
                self.enter(k, State::OpeningGap, t, None);
            }
            (
                ManoeuvreSection::Split {
                    follower,
                    ramp_s,
                    cruise_speed_mps,
                    ..
                },
                State::OpeningGap,
            ) if t - entered + 1e-9 >= *ramp_s => {
                // From this step SUMO's driver keeps it in lane at its cruise speed.
                let i = *follower;
                self.links[i - 1].member = false;
                self.heads[i - 1] = true;
                self.cruise_mps[i - 1] = cruise_speed_mps.unwrap_or(view.speeds_mps[i]);
                self.commanded[i - 1] = Some((view.speeds_mps[i], view.accels_mps2[i], t));
                self.enter(k, State::Completed, t, None);
            }
            (ManoeuvreSection::Merge { follower, .. }, State::Waiting) => {
                self.links[follower - 1].settle_s = spec_settle(&spec);
                self.enter(k, State::CatchingUp, t, None);
            }
            (ManoeuvreSection::Merge { follower, .. }, State::CatchingUp) => {
                let i = *follower;
                let (off_m, dv) = self.drive_to(k, i, self.spacing_m[i - 1], view, true);
                let front = self.ids[self.in_line_ahead(i)].as_str();
                let at_place = off_m.abs() < JOIN_AT_M && dv.abs() < JOIN_AT_MPS;
                if at_place && view.ahead[i - 1] == front {
                    self.heads[i - 1] = false;
                    self.links[i - 1].member = true;
                    self.last_ahead[i - 1] = view.ahead[i - 1].clone();
                    self.actions.push(Action::Capture { vehicle: i });
                    self.enter(k, State::ClosingUp, t, None);
                }
            }
            (ManoeuvreSection::Merge { settle_s, .. }, State::ClosingUp)
                if t - entered + 1e-9 >= *settle_s =>
            {
                self.enter(k, State::Completed, t, None);
            }
            (ManoeuvreSection::LaneChange { .. }, State::Waiting) => {
                self.enter(k, State::WaitingForRoom, t, None)
            }
            (ManoeuvreSection::LaneChange { lane, .. }, State::WaitingForRoom) => {
                match view.lane_clear {
                    Some(true) => {
                        for i in 0..self.ids.len() {
                            if i == 0 || self.member(i) {
                                self.actions.push(Action::ChangeLane {
                                    vehicle: Target::Platoon(i),
                                    lane: *lane,
                                });
                            }
                        }
                        self.enter(k, State::ChangingLane, t, None);
                    }
                    _ => self.refuse(
                        k,
                        t,
                        format!("no gap on lane {lane} beside every member of the platoon"),
                    ),
                }
            }
            (ManoeuvreSection::LaneChange { lane, .. }, State::ChangingLane) => {
                let all = (0..self.ids.len())
                    .filter(|&i| i == 0 || self.member(i))
                    .all(|i| view.lanes[i] == Some(*lane));
                if all {
                    self.enter(k, State::Completed, t, None);
                }
            }
            (ManoeuvreSection::Leave { follower, .. }, State::Waiting) => {
                // The follower behind it (index `follower`) absorbs the switch at the release.
                if *follower < self.links.len() {
                    self.links[*follower].settle_s = spec_settle(&spec);
                }
                self.enter(k, State::OpeningGap, t, None);
                self.plans[k].opened_s = t;
            }
            (ManoeuvreSection::Leave { ramp_s, .. }, State::OpeningGap)
                if t - entered + 1e-9 >= *ramp_s =>
            {
                self.enter(k, State::Leaving, t, None);
                self.plans[k].changing_lane = false;
            }
            (
                ManoeuvreSection::Leave {
                    follower,
                    lane,
                    exit_edge,
                    ..
                },
                State::Leaving,
            ) => {
                if view.lanes[*follower] == Some(*lane) {
                    self.actions.push(Action::Release {
                        vehicle: *follower,
                        exit_edge: exit_edge.clone(),
                    });
                    self.links[follower - 1].member = false;
                    self.enter(k, State::ClosingUp, t, None);
                } else if !self.plans[k].changing_lane {
                    if view.lane_clear == Some(true) {
                        self.actions.push(Action::ChangeLane {
                            vehicle: Target::Platoon(*follower),
                            lane: *lane,
                        });
                        self.plans[k].changing_lane = true;
                    } else {
                        let why = format!("no gap on lane {lane} beside follower {follower}");
                        self.refuse(k, t, why);
                    }
                }
            }
            // Once the follower behind has its new target and has absorbed the jump.
            (ManoeuvreSection::Leave { .. }, State::ClosingUp)
                if t > entered && self.settled(k) =>
            {
                self.enter(k, State::Completed, t, None);
            }
            _ => {}
        }
    }

    /// Whether the follower a manoeuvre's last switch concerns has absorbed it (the follower
    /// a car cut in front of, the one behind a vehicle that left or that joined).
    fn settled(&self, k: usize) -> bool {
        let p = &self.plans[k];
        let i = match p.spec {
            ManoeuvreSection::CutIn { follower, .. } => follower,
            ManoeuvreSection::Leave { follower, .. } => follower + 1,
            ManoeuvreSection::Join { .. } => match p.behind {
                Some(b) => b,
                None => return true,
            },
            ManoeuvreSection::LaneChange { .. }
            | ManoeuvreSection::Split { .. }
            | ManoeuvreSection::Merge { .. } => return true,
        };
        self.settled_at_s
            .get(i - 1)
            .is_none_or(|&at| p.entered_s >= at || self.now_s >= at)
    }

    fn cutter_id(&self, k: usize) -> String {
        match &self.plans[k].spec {
            ManoeuvreSection::CutIn { vehicle_id, .. } => vehicle_id.clone(),
            _ => unreachable!("only a cut-in has a car"),
        }
    }
}

fn spec_settle(m: &ManoeuvreSection) -> f64 {
    match m {
        ManoeuvreSection::CutIn { settle_s, .. }
        | ManoeuvreSection::Join { settle_s, .. }
        | ManoeuvreSection::Merge { settle_s, .. }
        | ManoeuvreSection::Leave { settle_s, .. } => *settle_s,
        ManoeuvreSection::LaneChange { .. } | ManoeuvreSection::Split { .. } => UNPLANNED_SETTLE_S,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A leader and followers 1..=n in one lane, 20 m apart at 25 m/s, each locked on the one
    /// ahead; `at` steps of 0.1 s.
    struct Road {
        ids: Vec<String>,
        ahead: Vec<String>,
        gaps_m: Vec<f64>,
        speeds_mps: Vec<f64>,
        accels_mps2: Vec<f64>,
        lanes: Vec<Option<u32>>,
        positions_m: Vec<f64>,
    }

    impl Road {
        fn new(n: usize) -> Self {
            let ids: Vec<String> = (0..=n).map(|i| format!("v{i}")).collect();
            Self {
                ahead: ids[..n].to_vec(),
                gaps_m: vec![16.0; n],
                speeds_mps: vec![25.0; n + 1],
                accels_mps2: vec![0.0; n + 1],
                lanes: vec![Some(1); n + 1],
                positions_m: (0..=n).map(|i| 100.0 - 20.0 * i as f64).collect(),
                ids,
            }
        }

        fn observe(&self, c: &mut Conductor, time_s: f64) {
            c.observe(&View {
                time_s,
                ahead: &self.ahead,
                gaps_m: &self.gaps_m,
                target_speeds_mps: &self.speeds_mps[..self.ids.len() - 1],
                lanes: &self.lanes,
                positions_m: &self.positions_m,
                speeds_mps: &self.speeds_mps,
                accels_mps2: &self.accels_mps2,
                cutters: &[],
                lane_clear: Some(true),
            });
        }
    }

    fn conductor(road: &Road, m: ManoeuvreSection) -> Conductor {
        let n = road.ids.len() - 1;
        Conductor::new(&[m], road.ids.clone(), vec![20.0; n], 0.1)
    }

    #[test]
    fn after_a_split_the_rear_part_reads_its_new_leader_and_it_is_kept_at_its_cruise_speed() {
        let road = Road::new(4);
        let mut c = conductor(
            &road,
            ManoeuvreSection::Split {
                start_s: 1.0,
                follower: 2,
                open_gap_m: 5.0,
                ramp_s: 1.0,
                cruise_speed_mps: Some(23.0),
                timeout_s: 20.0,
            },
        );
        road.observe(&mut c, 0.0);
        assert_eq!((c.links()[2].v2v_from, c.links()[2].v2v_leader), (2, 0));
        road.observe(&mut c, 1.0);
        road.observe(&mut c, 1.5);
        assert!(
            c.links()[1].extra_gap.value > 0.0,
            "follower 2 opens its gap"
        );
        c.take_actions();
        road.observe(&mut c, 2.0);
        assert!(!c.member(2));
        let l3 = c.links()[2];
        assert_eq!((l3.v2v_from, l3.v2v_leader, l3.v2v_ahead), (2, 2, true));
        assert_eq!(c.links()[3].v2v_leader, 2);
        assert_eq!(c.links()[0].v2v_leader, 0);
        c.take_actions();
        road.observe(&mut c, 2.1);
        let drives: Vec<f64> = c
            .take_actions()
            .into_iter()
            .filter_map(|a| match a {
                Action::Drive {
                    vehicle: 2,
                    speed_mps,
                } => Some(speed_mps),
                _ => None,
            })
            .collect();
        // Toward 23 m/s from 25 m/s at rest, observed every 0.1 s: from the split at 2.0 s the
        // command for 2.2 s has had 0.2 s at the most 2 m/s^3 (-0.2, then -0.4 m/s^2).
        assert_eq!(drives.len(), 1);
        assert!((drives[0] - 24.94).abs() < 1e-9, "{drives:?}");
    }

    #[test]
    fn a_merging_leader_is_no_member_until_it_is_at_its_place_and_then_is_taken_over() {
        let mut road = Road::new(3);
        // Follower 2 leads followers 2 and 3, 10 m too far back.
        road.positions_m[2] -= 10.0;
        road.positions_m[3] -= 10.0;
        road.gaps_m[1] += 10.0;
        let mut c = conductor(
            &road,
            ManoeuvreSection::Merge {
                start_s: 1.0,
                follower: 2,
                approach_mps: 2.0,
                settle_s: 1.0,
                timeout_s: 20.0,
            },
        );
        road.observe(&mut c, 0.0);
        assert!(!c.member(2));
        assert_eq!(
            c.links()[2].v2v_leader,
            2,
            "follower 3 reads the second leader"
        );
        road.observe(&mut c, 1.0);
        road.observe(&mut c, 1.1);
        assert!(c.captured().next().is_none());
        road.positions_m[2] += 10.0;
        road.positions_m[3] += 10.0;
        road.gaps_m[1] -= 10.0;
        road.observe(&mut c, 1.2);
        assert!(c.member(2));
        assert_eq!(c.captured().collect::<Vec<_>>(), [2]);
        assert_eq!(c.links()[2].v2v_leader, 0);
        assert_eq!(c.links()[1].switches, 0, "its own first lock is no switch");
    }

    #[test]
    fn behind_a_vehicle_that_left_the_follower_reads_the_member_ahead_of_it() {
        let mut road = Road::new(3);
        let mut c = conductor(
            &road,
            ManoeuvreSection::Leave {
                start_s: 0.0,
                follower: 2,
                lane: 0,
                exit_edge: None,
                open_gap_m: 5.0,
                ramp_s: 1.0,
                settle_s: 1.0,
                timeout_s: 20.0,
            },
        );
        road.observe(&mut c, 0.0);
        road.observe(&mut c, 1.0);
        road.lanes[2] = Some(0);
        road.observe(&mut c, 1.1);
        assert!(!c.member(2));
        road.ahead[2] = "v1".into();
        road.gaps_m[2] = 40.0;
        road.observe(&mut c, 1.2);
        let l3 = c.links()[2];
        assert_eq!((l3.v2v_from, l3.v2v_ahead, l3.switches), (1, true, 1));
    }
}
