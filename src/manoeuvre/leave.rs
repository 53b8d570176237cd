//! `kind = "leave"`: a follower opens its gap, changes to another lane and is handed to SUMO's
//! driver; the follower behind it closes up on the vehicle ahead of it.

use serde::{Deserialize, Serialize};

use super::action::{Action, Target};
use super::formation::{Formation, Newcomer};
use super::run::{Kind, KindState, Next, PlannedGap, Probe, Step};
use super::spec::{
    default_open_gap_m, default_ramp_s, default_settle_s, default_timeout_s, Keys, LaneMeant,
    LaneUse, Network, Spec,
};
use super::state::ManoeuvreState;
use crate::error::InputError;

/// `[[manoeuvres]]` with `kind = "leave"`: `follower` opens its gap by `open_gap_m` over
/// `ramp_s` and changes to `lane`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Leave {
    pub start_s: f64,
    pub follower: usize,
    pub lane: u32,
    /// Where SUMO's driver takes it once it has left (an edge, e.g. an off-ramp); default:
    /// the rest of the platoon's route.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exit_edge: Option<String>,
    #[serde(default = "default_open_gap_m")]
    pub open_gap_m: f64,
    #[serde(default = "default_ramp_s")]
    pub ramp_s: f64,
    #[serde(default = "default_settle_s")]
    pub settle_s: f64,
    #[serde(default = "default_timeout_s")]
    pub timeout_s: f64,
}

/// A leave after its start; the leaver's gap opens from `opened_s` on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LeaveState {
    OpeningGap {
        opened_s: f64,
    },
    /// It changes lanes once the lane has room (`asked`: SUMO was told to).
    Leaving {
        opened_s: f64,
        asked: bool,
    },
    /// It is SUMO's; the follower behind closes up.
    ClosingUp,
}

impl KindState for LeaveState {
    fn reported(&self) -> ManoeuvreState {
        match self {
            LeaveState::OpeningGap { .. } => ManoeuvreState::OpeningGap,
            LeaveState::Leaving { .. } => ManoeuvreState::Leaving,
            LeaveState::ClosingUp => ManoeuvreState::ClosingUp,
        }
    }
}

impl Spec for Leave {
    fn kind(&self) -> &'static str {
        "leave"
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

    /// The leaver, and the follower behind it.
    fn delta_exempt(&self, followers: usize) -> Vec<usize> {
        let behind = (self.follower < followers).then_some(self.follower + 1);
        std::iter::once(self.follower).chain(behind).collect()
    }

    fn newcomer(&self) -> Option<Newcomer> {
        None
    }

    fn earliest_end_s(&self) -> f64 {
        self.start_s + self.ramp_s
    }

    fn latest_end_s(&self) -> f64 {
        self.start_s + self.ramp_s + self.timeout_s
    }

    fn validate(&self, c: &Keys) -> Result<(), InputError> {
        c.non_negative("open_gap_m", self.open_gap_m)?;
        c.positive("ramp_s", self.ramp_s)?;
        c.positive("settle_s", self.settle_s)
    }

    fn network(&self) -> Network<'_> {
        Network {
            lane: Some(LaneUse {
                key: "lane",
                lane: self.lane,
                meant: LaneMeant::Away,
            }),
            exit_edge: self.exit_edge.as_deref(),
            car: None,
            departs_on: None,
            moves_platoon_to: None,
        }
    }
}

impl Kind for Leave {
    type State = LeaveState;

    fn before_start(&self, _: &mut Step) {}

    /// The follower behind it absorbs the switch at the release.
    fn start(&self, s: &mut Step) -> LeaveState {
        if self.follower < s.formation.followers() {
            s.formation.set_settle(self.follower + 1, self.settle_s);
        }
        LeaveState::OpeningGap { opened_s: s.t() }
    }

    fn advance(&self, state: &mut LeaveState, s: &mut Step) -> Next<LeaveState> {
        match state {
            LeaveState::OpeningGap { opened_s } if s.since_s() + 1e-9 >= self.ramp_s => {
                Next::Enter(LeaveState::Leaving {
                    opened_s: *opened_s,
                    asked: false,
                })
            }
            LeaveState::OpeningGap { .. } => Next::Stay,
            LeaveState::Leaving { asked, .. } => self.leaving(asked, s),
            // Once the follower behind has its new target and has absorbed the jump.
            LeaveState::ClosingUp if s.t() > s.entered_s && s.settled(self.follower + 1) => {
                Next::Complete
            }
            LeaveState::ClosingUp => Next::Stay,
        }
    }

    fn extra_gap(&self, state: &LeaveState, _: &Formation) -> Option<PlannedGap> {
        let opened_s = match state {
            LeaveState::OpeningGap { opened_s } | LeaveState::Leaving { opened_s, .. } => opened_s,
            LeaveState::ClosingUp => return None,
        };
        Some(PlannedGap {
            follower: self.follower,
            open_m: self.open_gap_m,
            ramp_s: self.ramp_s,
            opened_s: *opened_s,
        })
    }

    fn probe(&self, state: &LeaveState, _: &Formation) -> Option<Probe> {
        match state {
            LeaveState::Leaving { .. } => Some((self.lane, vec![self.follower])),
            LeaveState::OpeningGap { .. } | LeaveState::ClosingUp => None,
        }
    }
}

impl Leave {
    /// On the lane: released to SUMO's driver. Else SUMO is asked once to change lanes when the
    /// lane has room.
    fn leaving(&self, asked: &mut bool, s: &mut Step) -> Next<LeaveState> {
        let i = self.follower;
        if s.view.lanes[i] == Some(self.lane) {
            s.act(Action::Release {
                vehicle: i,
                exit_edge: self.exit_edge.clone(),
            });
            s.formation.release(i);
            return Next::Enter(LeaveState::ClosingUp);
        }
        if *asked {
            return Next::Stay;
        }
        if !s.view.clear() {
            return Next::Refuse(format!("no gap on lane {} beside follower {i}", self.lane));
        }
        s.act(Action::ChangeLane {
            vehicle: Target::Platoon(i),
            lane: self.lane,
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

    /// Follower `follower` of 3 leaves to lane 0 at 1 s.
    fn bench(follower: usize) -> Bench<Leave> {
        let spec = Leave {
            start_s: 1.0,
            follower,
            lane: 0,
            exit_edge: Some("off".into()),
            open_gap_m: 5.0,
            ramp_s: 1.0,
            settle_s: 1.0,
            timeout_s: 20.0,
        };
        Bench::new(spec, Road::new(3))
    }

    #[test]
    fn it_opens_its_gap_over_the_ramp_then_waits_for_room_on_the_lane() {
        let mut b = bench(2);
        b.enters(1.0, S::OpeningGap);
        assert_eq!(b.formation.links()[2].settle_s, 1.0, "the follower behind");
        let gap = b.run.extra_gap(&b.formation).expect("its gap opens");
        assert_eq!((gap.follower, gap.open_m, gap.opened_s), (2, 5.0, 1.0));
        assert!(b.run.probe(&b.formation).is_none());
        b.stays(1.9);
        b.enters(2.0, S::Leaving);
        assert_eq!(
            b.run.extra_gap(&b.formation),
            Some(gap),
            "held while it leaves"
        );
        assert_eq!(b.run.probe(&b.formation), Some((0, vec![2])));
        b.road.lane_clear = Some(false);
        b.refuses(2.1, "no gap on lane 0 beside follower 2");
        b.road.lane_clear = Some(true);
        b.stays(2.2);
        let change = Action::ChangeLane {
            vehicle: Target::Platoon(2),
            lane: 0,
        };
        assert_eq!(b.take(), [change]);
        b.stays(2.3);
        assert!(b.take().is_empty(), "asked once");
    }

    #[test]
    fn on_the_lane_it_is_released_and_the_follower_behind_closes_up_and_settles() {
        let mut b = bench(2);
        b.enters(1.0, S::OpeningGap);
        b.enters(2.0, S::Leaving);
        // Off the lane, follower 3 locks on follower 1, 24 m farther: sqrt(5.78 * 24) = 11.8 s
        // to absorb.
        b.road.lanes[2] = Some(0);
        b.road.ahead[2] = Some("v1".into());
        b.road.gaps_m[2] = 40.0;
        b.enters(2.1, S::ClosingUp);
        let release = Action::Release {
            vehicle: 2,
            exit_edge: Some("off".into()),
        };
        assert_eq!(b.take(), [release]);
        assert!(!b.formation.member(2));
        assert!(b.run.extra_gap(&b.formation).is_none());
        let l3 = b.formation.links()[2];
        assert_eq!((l3.v2v_from, l3.switches), (1, 1));
        b.stays(2.2);
        b.stays(13.8);
        b.enters(14.0, S::Completed);
    }

    #[test]
    fn the_last_follower_leaves_with_nobody_to_settle_behind_it() {
        let mut b = bench(3);
        b.enters(1.0, S::OpeningGap);
        b.enters(2.0, S::Leaving);
        b.road.lanes[3] = Some(0);
        b.enters(2.1, S::ClosingUp);
        b.enters(2.2, S::Completed);
    }
}
