//! `kind = "lane_change"`: every member changes to another lane in the same step (Plexe's mode),
//! once the lane has room beside each of them.

use serde::{Deserialize, Serialize};

use super::action::{Action, Target};
use super::formation::{Formation, Newcomer};
use super::run::{Kind, KindState, Next, PlannedGap, Probe, Step};
use super::spec::{default_timeout_s, Keys, LaneMeant, LaneUse, Network, Spec};
use super::state::ManoeuvreState;
use crate::error::InputError;

/// `[[manoeuvres]]` with `kind = "lane_change"`: the platoon to `lane`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LaneChange {
    pub start_s: f64,
    pub lane: u32,
    #[serde(default = "default_timeout_s")]
    pub timeout_s: f64,
}

/// A lane change after its start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneChangeState {
    /// Until the lane has room beside every member.
    WaitingForRoom,
    /// SUMO changes every member's lane.
    ChangingLane,
}

impl KindState for LaneChangeState {
    fn reported(&self) -> ManoeuvreState {
        match self {
            LaneChangeState::WaitingForRoom => ManoeuvreState::WaitingForRoom,
            LaneChangeState::ChangingLane => ManoeuvreState::ChangingLane,
        }
    }
}

impl Spec for LaneChange {
    fn kind(&self) -> &'static str {
        "lane_change"
    }

    fn start_s(&self) -> f64 {
        self.start_s
    }

    fn timeout_s(&self) -> f64 {
        self.timeout_s
    }

    fn follower(&self) -> Option<usize> {
        None
    }

    fn delta_exempt(&self, _followers: usize) -> Vec<usize> {
        Vec::new()
    }

    fn newcomer(&self) -> Option<Newcomer> {
        None
    }

    fn earliest_end_s(&self) -> f64 {
        self.start_s
    }

    fn latest_end_s(&self) -> f64 {
        self.start_s + self.timeout_s
    }

    fn validate(&self, _: &Keys) -> Result<(), InputError> {
        Ok(())
    }

    fn network(&self) -> Network<'_> {
        Network {
            lane: Some(LaneUse {
                key: "lane",
                lane: self.lane,
                meant: LaneMeant::Away,
            }),
            exit_edge: None,
            car: None,
            departs_on: None,
            moves_platoon_to: Some(self.lane),
        }
    }
}

impl Kind for LaneChange {
    type State = LaneChangeState;

    fn before_start(&self, _: &mut Step) {}

    fn start(&self, _: &mut Step) -> LaneChangeState {
        LaneChangeState::WaitingForRoom
    }

    fn advance(&self, state: &mut LaneChangeState, s: &mut Step) -> Next<LaneChangeState> {
        match state {
            LaneChangeState::WaitingForRoom if s.view.clear() => {
                let members: Vec<usize> = s.formation.members().collect();
                for i in members {
                    s.act(Action::ChangeLane {
                        vehicle: Target::Platoon(i),
                        lane: self.lane,
                    });
                }
                Next::Enter(LaneChangeState::ChangingLane)
            }
            LaneChangeState::WaitingForRoom => Next::Refuse(format!(
                "no gap on lane {} beside every member of the platoon",
                self.lane
            )),
            LaneChangeState::ChangingLane => {
                let mut members = s.formation.members();
                if members.all(|i| s.view.lanes[i] == Some(self.lane)) {
                    Next::Complete
                } else {
                    Next::Stay
                }
            }
        }
    }

    fn extra_gap(&self, _: &LaneChangeState, _: &Formation) -> Option<PlannedGap> {
        None
    }

    fn probe(&self, state: &LaneChangeState, f: &Formation) -> Option<Probe> {
        match state {
            LaneChangeState::WaitingForRoom => Some((self.lane, f.members().collect())),
            LaneChangeState::ChangingLane => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manoeuvre::run::Running;
    use crate::manoeuvre::testing::{Bench, Road};
    use ManoeuvreState as S;

    fn bench() -> Bench<LaneChange> {
        let spec = LaneChange {
            start_s: 1.0,
            lane: 2,
            timeout_s: 20.0,
        };
        Bench::new(spec, Road::new(2))
    }

    #[test]
    fn it_waits_for_room_beside_every_member_then_all_change_in_one_step() {
        let mut b = bench();
        b.stays(0.9);
        assert!(b.run.probe(&b.formation).is_none());
        b.enters(1.0, S::WaitingForRoom);
        assert_eq!(b.run.probe(&b.formation), Some((2, vec![0, 1, 2])));
        b.road.lane_clear = Some(false);
        b.refuses(1.1, "no gap on lane 2 beside every member of the platoon");
        b.road.lane_clear = None;
        b.stays(1.2);
        b.road.lane_clear = Some(true);
        b.enters(1.3, S::ChangingLane);
        let to = |i| Action::ChangeLane {
            vehicle: Target::Platoon(i),
            lane: 2,
        };
        assert_eq!(b.take(), [to(0), to(1), to(2)]);
        assert!(b.run.probe(&b.formation).is_none());
    }

    #[test]
    fn it_completes_once_every_member_is_on_the_lane() {
        let mut b = bench();
        b.enters(1.0, S::WaitingForRoom);
        b.enters(1.1, S::ChangingLane);
        b.road.lanes[0] = Some(2);
        b.road.lanes[1] = Some(2);
        b.stays(1.2);
        b.road.lanes[2] = Some(2);
        b.enters(1.3, S::Completed);
    }
}
