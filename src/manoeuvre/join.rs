//! `kind = "join"`: a car SUMO drives beside the platoon from the start (its controller idle)
//! takes its place in it: it moves beside its slot, the member behind the slot opens its gap,
//! it changes into the gap and its law takes it over.

use serde::{Deserialize, Serialize};

use super::action::{Action, Target};
use super::formation::{at_place, Formation, Newcomer};
use super::run::{Kind, KindState, Next, PlannedGap, Probe, Step};
use super::spec::{
    default_approach_mps, default_ramp_s, default_settle_s, default_timeout_s, Keys, LaneMeant,
    LaneUse, Network, Spec,
};
use super::state::ManoeuvreState;
use crate::error::InputError;

/// `[[manoeuvres]]` with `kind = "join"`: `follower` drives on `from_lane` until it joins; the
/// member behind its slot opens its gap by `open_gap_m` over `ramp_s`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Join {
    pub start_s: f64,
    pub follower: usize,
    pub from_lane: u32,
    /// How much faster or slower than the vehicle ahead of its slot it may drive, m/s.
    #[serde(default = "default_approach_mps")]
    pub approach_mps: f64,
    /// Default: the platoon's spacing_m, room for one car at the nominal gap.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub open_gap_m: Option<f64>,
    #[serde(default = "default_ramp_s")]
    pub ramp_s: f64,
    #[serde(default = "default_settle_s")]
    pub settle_s: f64,
    #[serde(default = "default_timeout_s")]
    pub timeout_s: f64,
}

/// The joiner's slot, fixed once it is beside it: the member behind it (None: it joins the
/// tail), when that member began to open its gap, s, and the platoon's lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slot {
    pub behind: Option<usize>,
    pub opened_s: f64,
    pub lane: u32,
}

/// A join after its start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JoinState {
    /// The joiner drives to its place beside the slot.
    GoingToPosition,
    /// The member behind the slot opens its gap.
    OpeningGap(Slot),
    /// The joiner changes into the gap once the lane has room (`asked`: SUMO was told to).
    ChangingLane { slot: Slot, asked: bool },
    /// Its law drives it; the member behind absorbs the switch.
    ClosingUp { behind: Option<usize> },
}

impl KindState for JoinState {
    fn reported(&self) -> ManoeuvreState {
        match self {
            JoinState::GoingToPosition => ManoeuvreState::GoingToPosition,
            JoinState::OpeningGap(_) => ManoeuvreState::OpeningGap,
            JoinState::ChangingLane { .. } => ManoeuvreState::ChangingLane,
            JoinState::ClosingUp { .. } => ManoeuvreState::ClosingUp,
        }
    }
}

impl Spec for Join {
    fn kind(&self) -> &'static str {
        "join"
    }

    fn start_s(&self) -> f64 {
        self.start_s
    }

    fn timeout_s(&self) -> f64 {
        self.timeout_s
    }

    fn follower(&self) -> Option<usize> {
        Some(self.follower)
    }

    /// The joiner, and the member behind it.
    fn delta_exempt(&self, followers: usize) -> Vec<usize> {
        let behind = (self.follower < followers).then_some(self.follower + 1);
        std::iter::once(self.follower).chain(behind).collect()
    }

    fn newcomer(&self) -> Option<Newcomer> {
        Some(Newcomer {
            follower: self.follower,
            leads: false,
        })
    }

    fn earliest_end_s(&self) -> f64 {
        self.start_s + self.ramp_s + self.settle_s
    }

    /// Its approach, ramp, lane change and closing up each have a timeout.
    fn latest_end_s(&self) -> f64 {
        self.start_s + self.ramp_s + 3.0 * self.timeout_s + self.timeout_s
    }

    fn validate(&self, c: &Keys) -> Result<(), InputError> {
        c.positive("approach_mps", self.approach_mps)?;
        if let Some(g) = self.open_gap_m {
            c.non_negative("open_gap_m", g)?;
        }
        c.positive("ramp_s", self.ramp_s)?;
        c.positive("settle_s", self.settle_s)?;
        c.newcomer(self.follower)
    }

    fn network(&self) -> Network<'_> {
        Network {
            lane: Some(LaneUse {
                key: "from_lane",
                lane: self.from_lane,
                meant: LaneMeant::Beside("joiner"),
            }),
            exit_edge: None,
            car: None,
            departs_on: Some((self.follower, self.from_lane)),
            moves_platoon_to: None,
        }
    }
}

impl Kind for Join {
    type State = JoinState;

    /// Before its start the joiner keeps beside its slot, at the speed of the vehicle ahead of it.
    fn before_start(&self, s: &mut Step) {
        self.drive_beside(s, false);
    }

    fn start(&self, s: &mut Step) -> JoinState {
        self.drive_beside(s, true);
        JoinState::GoingToPosition
    }

    fn advance(&self, state: &mut JoinState, s: &mut Step) -> Next<JoinState> {
        match state {
            JoinState::GoingToPosition => self.going_to_position(s),
            JoinState::OpeningGap(slot) => {
                self.drive_beside(s, true);
                if slot.behind.is_none() || s.since_s() + 1e-9 >= self.ramp_s {
                    Next::Enter(JoinState::ChangingLane {
                        slot: *slot,
                        asked: false,
                    })
                } else {
                    Next::Stay
                }
            }
            JoinState::ChangingLane { slot, asked } => self.changing_lane(*slot, asked, s),
            JoinState::ClosingUp { behind } => {
                let settled = behind.is_none_or(|b| s.settled(b));
                if s.since_s() + 1e-9 >= self.settle_s && settled {
                    Next::Complete
                } else {
                    Next::Stay
                }
            }
        }
    }

    fn extra_gap(&self, state: &JoinState, f: &Formation) -> Option<PlannedGap> {
        let slot = match state {
            JoinState::OpeningGap(slot) | JoinState::ChangingLane { slot, .. } => slot,
            JoinState::GoingToPosition | JoinState::ClosingUp { .. } => return None,
        };
        Some(PlannedGap {
            follower: slot.behind?,
            open_m: self.gap_m(f),
            ramp_s: self.ramp_s,
            opened_s: slot.opened_s,
        })
    }

    fn probe(&self, state: &JoinState, _: &Formation) -> Option<Probe> {
        match state {
            JoinState::ChangingLane { slot, .. } => Some((slot.lane, vec![self.follower])),
            JoinState::GoingToPosition | JoinState::OpeningGap(_) | JoinState::ClosingUp { .. } => {
                None
            }
        }
    }
}

impl Join {
    /// How far the member behind the slot opens its gap, m.
    fn gap_m(&self, f: &Formation) -> f64 {
        self.open_gap_m.unwrap_or(f.spacing_m[self.follower - 1])
    }

    /// Drives the joiner beside its slot, centred in the opening gap; closing in on that place
    /// when `approach`, else at the speed of the vehicle ahead of the slot (`Formation::drive_to`).
    fn drive_beside(&self, s: &mut Step, approach: bool) -> (f64, f64) {
        let i = self.follower;
        let behind_m = 0.5 * (s.formation.spacing_m[i - 1] + self.gap_m(s.formation));
        s.drive_to(i, behind_m, approach.then_some(self.approach_mps))
    }

    /// Beside its slot: the member behind it starts to open its gap.
    fn going_to_position(&self, s: &mut Step) -> Next<JoinState> {
        if !at_place(self.drive_beside(s, true)) {
            return Next::Stay;
        }
        let behind = s.formation.member_behind(self.follower);
        let front = s.formation.in_line_ahead(self.follower);
        let slot = Slot {
            behind,
            opened_s: s.t(),
            lane: s.view.lanes[front].unwrap_or(0),
        };
        if let Some(b) = behind {
            s.formation.set_settle(b, self.settle_s);
        }
        Next::Enter(JoinState::OpeningGap(slot))
    }

    /// In the platoon's lane behind the vehicle in line ahead: in. Else beside the slot, asking
    /// SUMO once to change lanes when the lane has room.
    fn changing_lane(&self, slot: Slot, asked: &mut bool, s: &mut Step) -> Next<JoinState> {
        let i = self.follower;
        if s.view.lanes[i] == Some(slot.lane) && s.sees_in_line_ahead(i) {
            s.capture(i);
            return Next::Enter(JoinState::ClosingUp {
                behind: slot.behind,
            });
        }
        self.drive_beside(s, true);
        if *asked {
            return Next::Stay;
        }
        if !s.view.clear() {
            let why = format!("no gap on lane {} beside follower {i}'s slot", slot.lane);
            return Next::Refuse(why);
        }
        s.act(Action::ChangeLane {
            vehicle: Target::Platoon(i),
            lane: slot.lane,
        });
        *asked = true;
        Next::Stay
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manoeuvre::run::Running;
    use crate::manoeuvre::testing::{Bench, Road};
    use ManoeuvreState as S;

    /// Follower `follower` (of 3) joins at 1 s from lane 2, beside its slot from the start.
    fn bench(follower: usize) -> Bench<Join> {
        let spec = Join {
            start_s: 1.0,
            follower,
            from_lane: 2,
            approach_mps: 2.0,
            open_gap_m: None,
            ramp_s: 1.0,
            settle_s: 1.0,
            timeout_s: 20.0,
        };
        let mut road = Road::new(3);
        road.lanes[follower] = Some(2);
        Bench::new(spec, road)
    }

    fn drives(actions: &[Action]) -> Vec<usize> {
        let driven = actions.iter().filter_map(|a| match a {
            Action::Drive { vehicle, .. } => Some(*vehicle),
            _ => None,
        });
        driven.collect()
    }

    /// Up to the lane change, the gap behind the slot open at 2.1 s.
    fn changing_lane(b: &mut Bench<Join>) {
        b.enters(1.0, S::GoingToPosition);
        b.enters(1.1, S::OpeningGap);
        b.enters(2.1, S::ChangingLane);
        b.take();
    }

    #[test]
    fn before_its_start_the_joiner_keeps_beside_its_slot_and_is_no_member() {
        let mut b = bench(2);
        assert!(!b.formation.member(2));
        b.stays(0.5);
        let drive = Action::Drive {
            vehicle: 2,
            speed_mps: 25.0,
        };
        assert_eq!(b.take(), [drive]);
        b.enters(1.0, S::GoingToPosition);
        assert_eq!(drives(&b.take()), [2]);
    }

    #[test]
    fn off_its_place_it_drives_to_it_and_there_the_member_behind_opens_its_gap() {
        let mut b = bench(2);
        b.road.positions_m[2] -= 5.0;
        b.enters(1.0, S::GoingToPosition);
        b.stays(1.1);
        let speed = match b.take().last() {
            Some(Action::Drive { speed_mps, .. }) => *speed_mps,
            a => panic!("{a:?}"),
        };
        assert!(speed > 25.0, "it closes in: {speed}");
        b.road.positions_m[2] += 5.0;
        b.enters(1.2, S::OpeningGap);
        assert_eq!(b.formation.links()[2].settle_s, 1.0, "the member behind");
        let gap = b.run.extra_gap(&b.formation).expect("a gap opens");
        assert_eq!((gap.follower, gap.open_m, gap.opened_s), (3, 20.0, 1.2));
        assert!(b.run.probe(&b.formation).is_none());
        b.stays(1.7);
        b.enters(2.2, S::ChangingLane);
    }

    #[test]
    fn it_changes_lanes_once_the_lane_has_room_and_is_in_once_behind_the_vehicle_ahead() {
        let mut b = bench(2);
        changing_lane(&mut b);
        assert_eq!(b.run.probe(&b.formation), Some((1, vec![2])));
        assert!(
            b.run.extra_gap(&b.formation).is_some(),
            "the gap stays open"
        );
        b.road.lane_clear = Some(false);
        b.refuses(2.2, "no gap on lane 1 beside follower 2's slot");
        b.road.lane_clear = Some(true);
        b.stays(2.3);
        let change = Action::ChangeLane {
            vehicle: Target::Platoon(2),
            lane: 1,
        };
        assert_eq!(b.take().last(), Some(&change));
        b.stays(2.4);
        assert_eq!(drives(&b.take()), [2], "asked once");
        b.road.lanes[2] = Some(1);
        b.enters(2.5, S::ClosingUp);
        assert_eq!(b.take(), [Action::Capture { vehicle: 2 }]);
        assert!(b.formation.member(2));
        assert_eq!(
            b.formation.links()[1].switches,
            0,
            "its first lock is no switch"
        );
        b.stays(3.4);
        b.enters(3.5, S::Completed);
        assert!(b.take().is_empty());
    }

    #[test]
    fn at_the_tail_no_gap_opens_and_it_changes_lanes_at_once() {
        let mut b = bench(3);
        b.enters(1.0, S::GoingToPosition);
        b.enters(1.1, S::OpeningGap);
        assert!(b.run.extra_gap(&b.formation).is_none());
        b.enters(1.2, S::ChangingLane);
    }
}
