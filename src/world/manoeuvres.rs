//! The platoon's manoeuvres as explicit state machines, after plexe-pyapi's: each step they read
//! what the network shows (who is ahead of whom, on which lane), move to their next state, say
//! what SUMO must do before the next step, and give every follower its link for the step.
//! Pure: SUMO is reached by the SUMO world, which carries out the actions.

use crate::core::ramp::{settle_time_s, Motion, Quintic};
use crate::core::Link;
use crate::scenario::file::manoeuvre::ManoeuvreSection;
use crate::world::WorldEvent;

/// How long a follower absorbs a switch it was not told of (a car of the traffic), s.
const UNPLANNED_SETTLE_S: f64 = 8.0;
/// How often a refusal is repeated in the events while a manoeuvre waits for room, s.
const REFUSAL_EVERY_S: f64 = 1.0;
/// A joiner's speed command per metre it is off its place beside the slot, 1/s.
const JOIN_POSITION_GAIN_PER_S: f64 = 0.5;
/// How close to its place beside the slot a joiner must be, m, and at what relative speed, m/s.
const JOIN_AT_M: f64 = 0.5;
const JOIN_AT_MPS: f64 = 0.3;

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
    /// Each platoon vehicle's position along the route, m, and speed, m/s.
    pub positions_m: &'a [f64],
    pub speeds_mps: &'a [f64],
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
    /// SUMO's driver model drives platoon vehicle i (a joiner) at `speed_mps`, safely, in lane.
    Drive { vehicle: usize, speed_mps: f64 },
    /// Platoon vehicle i (a joiner that is in) is driven by its plant from now on.
    Capture { vehicle: usize },
}

/// A vehicle an action concerns.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    Platoon(usize),
    Car(String),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    Waiting,
    Inserting,
    CuttingIn,
    InGap,
    CuttingOut,
    GoingToPosition,
    Probing,
    Changing,
    OpeningGap,
    Leaving,
    ClosingUp,
    Completed,
    Failed,
}

impl State {
    fn name(self) -> &'static str {
        match self {
            State::Waiting => "waiting",
            State::Inserting => "inserting",
            State::CuttingIn => "cutting_in",
            State::InGap => "in_gap",
            State::CuttingOut => "cutting_out",
            State::GoingToPosition => "going_to_position",
            State::Probing => "waiting_for_room",
            State::Changing => "changing_lane",
            State::OpeningGap => "opening_gap",
            State::Leaving => "leaving",
            State::ClosingUp => "closing_up",
            State::Completed => "completed",
            State::Failed => "failed",
        }
    }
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
    pub fn new(manoeuvres: &[ManoeuvreSection], ids: Vec<String>, spacing_m: Vec<f64>) -> Self {
        let n = ids.len() - 1;
        let mut links = vec![
            Link {
                member: true,
                switches: 0,
                v2v_from: 0,
                v2v_ahead: true,
                extra_gap: Motion::default(),
                settle_s: UNPLANNED_SETTLE_S,
            };
            n
        ];
        for j in manoeuvres.iter().filter_map(ManoeuvreSection::joiner) {
            links[j - 1].member = false;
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
            (ManoeuvreSection::LaneChange { lane, .. }, State::Probing) => {
                let all = (0..self.ids.len()).filter(|&i| i == 0 || self.member(i));
                Some((*lane, all.collect()))
            }
            (ManoeuvreSection::Leave { lane, follower, .. }, State::Leaving) => {
                Some((*lane, vec![*follower]))
            }
            (ManoeuvreSection::Join { follower, .. }, State::Changing) => {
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
        for k in 0..self.plans.len() {
            self.advance(k, view);
        }
        self.plan_gaps(t);
        for i in 1..self.links.len() + 1 {
            let ahead = &view.ahead[i - 1];
            let from = self.member_ahead(i);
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
            link.v2v_ahead = *ahead == self.ids[from];
        }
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
                (ManoeuvreSection::Join { ramp_s, .. }, State::OpeningGap | State::Changing) => {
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

    /// Drives joiner k's car beside its slot, centred in the opening gap; its distance to
    /// that place, m, and its speed relative to the member ahead of the slot, m/s.
    fn drive_joiner(&mut self, k: usize, view: &View, approach: bool) -> (f64, f64) {
        let ManoeuvreSection::Join {
            follower,
            approach_mps,
            ..
        } = self.plans[k].spec
        else {
            unreachable!("only a join has a joiner")
        };
        let front = self.member_ahead(follower);
        let place_m = view.positions_m[front]
            - 0.5 * (self.spacing_m[follower - 1] + self.join_gap_m(&self.plans[k].spec));
        let off_m = place_m - view.positions_m[follower];
        let v_front = view.speeds_mps[front];
        let dv = if approach {
            (JOIN_POSITION_GAIN_PER_S * off_m).clamp(-approach_mps, approach_mps)
        } else {
            0.0
        };
        self.actions.push(Action::Drive {
            vehicle: follower,
            speed_mps: (v_front + dv).max(0.0),
        });
        (off_m, view.speeds_mps[follower] - v_front)
    }

    fn enter(&mut self, k: usize, state: State, t: f64, reason: Option<String>) {
        let p = &mut self.plans[k];
        p.state = state;
        p.entered_s = t;
        p.refused_s = None;
        self.events.push(WorldEvent::Manoeuvre {
            index: k + 1,
            manoeuvre: p.spec.kind().to_string(),
            state: state.name().to_string(),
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
        self.events.push(WorldEvent::Manoeuvre {
            index: k + 1,
            manoeuvre: p.spec.kind().to_string(),
            state: "refused".to_string(),
            reason: Some(reason),
        });
    }

    /// The nearest member ahead of follower i (0: the leader).
    fn member_ahead(&self, i: usize) -> usize {
        (1..i).rev().find(|&j| self.member(j)).unwrap_or(0)
    }

    fn advance(&mut self, k: usize, view: &View) {
        let t = view.time_s;
        let (state, entered) = (self.plans[k].state, self.plans[k].entered_s);
        if matches!(state, State::Completed | State::Failed) {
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
            let why = format!(
                "timeout: still {} after {} s",
                state.name(),
                spec.timeout_s()
            );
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
                let ahead = self.member_ahead(*follower);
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
                let ahead = self.member_ahead(*follower);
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
                    let front = self.member_ahead(*follower);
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
                    self.enter(k, State::Changing, t, None);
                }
            }
            (ManoeuvreSection::Join { follower, .. }, State::Changing) => {
                let lane = self.plans[k].lane;
                let front = self.ids[self.member_ahead(*follower)].as_str();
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
            (ManoeuvreSection::LaneChange { .. }, State::Waiting) => {
                self.enter(k, State::Probing, t, None)
            }
            (ManoeuvreSection::LaneChange { lane, .. }, State::Probing) => match view.lane_clear {
                Some(true) => {
                    for i in 0..self.ids.len() {
                        if i == 0 || self.member(i) {
                            self.actions.push(Action::ChangeLane {
                                vehicle: Target::Platoon(i),
                                lane: *lane,
                            });
                        }
                    }
                    self.enter(k, State::Changing, t, None);
                }
                _ => self.refuse(
                    k,
                    t,
                    format!("no gap on lane {lane} beside every member of the platoon"),
                ),
            },
            (ManoeuvreSection::LaneChange { lane, .. }, State::Changing) => {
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
            ManoeuvreSection::LaneChange { .. } => return true,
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
        | ManoeuvreSection::Leave { settle_s, .. } => *settle_s,
        ManoeuvreSection::LaneChange { .. } => UNPLANNED_SETTLE_S,
    }
}
