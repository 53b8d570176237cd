//! `kind = "merge"`: a follower leads a second platoon from the start (the followers behind it
//! following it), driven by SUMO in lane; from its start it catches up with the vehicle ahead,
//! and at its place behind it its law takes it over.

use serde::{Deserialize, Serialize};

use super::formation::{at_place, Formation, Newcomer, AT_PLACE_M};
use super::run::{Kind, KindState, Next, PlannedGap, Probe, Step};
use super::spec::{default_approach_mps, default_settle_s, default_timeout_s, Keys, Network, Spec};
use super::state::ManoeuvreState;
use crate::error::InputError;

/// `[[manoeuvres]]` with `kind = "merge"`: `follower` catches up at up to `approach_mps` faster
/// than the vehicle ahead.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Merge {
    pub start_s: f64,
    pub follower: usize,
    #[serde(default = "default_approach_mps")]
    pub approach_mps: f64,
    #[serde(default = "default_settle_s")]
    pub settle_s: f64,
    #[serde(default = "default_timeout_s")]
    pub timeout_s: f64,
}

/// A merge after its start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MergeState {
    /// SUMO's driver brings the second leader to its place.
    CatchingUp,
    /// Its law drives it and absorbs the switch.
    ClosingUp,
}

impl KindState for MergeState {
    fn reported(&self) -> ManoeuvreState {
        match self {
            MergeState::CatchingUp => ManoeuvreState::CatchingUp,
            MergeState::ClosingUp => ManoeuvreState::ClosingUp,
        }
    }
}

impl Spec for Merge {
    fn kind(&self) -> &'static str {
        "merge"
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

    fn delta_exempt(&self, _followers: usize) -> Vec<usize> {
        vec![self.follower]
    }

    fn newcomer(&self) -> Option<Newcomer> {
        Some(Newcomer {
            follower: self.follower,
            leads: true,
        })
    }

    fn earliest_end_s(&self) -> f64 {
        self.start_s + self.settle_s
    }

    fn latest_end_s(&self) -> f64 {
        self.start_s + self.timeout_s + self.timeout_s
    }

    fn validate(&self, c: &Keys) -> Result<(), InputError> {
        c.positive("approach_mps", self.approach_mps)?;
        c.positive("settle_s", self.settle_s)?;
        c.newcomer(self.follower)?;
        self.rear_group(c)
    }

    fn network(&self) -> Network<'_> {
        Network {
            lane: None,
            exit_edge: None,
            car: None,
            departs_on: None,
            moves_platoon_to: None,
        }
    }
}

impl Merge {
    /// The merging follower starts behind its place: else there is nothing to merge.
    fn rear_group(&self, c: &Keys) -> Result<(), InputError> {
        let (x, f) = (c.initial_position_m, self.follower);
        let (Some(ahead), Some(own)) = (x.get(f - 1), x.get(f)) else {
            return Ok(()); // the positions' own check names them
        };
        let behind_place_m = ahead - own - c.spacing_m;
        if behind_place_m < AT_PLACE_M {
            c.fail(
                "follower",
                format!(
                    "follower {f} starts {behind_place_m} m behind its place (platoon.initial_position_m, spacing_m = {}): a merge brings a group that starts further back than {AT_PLACE_M} m",
                    c.spacing_m
                ),
            )?;
        }
        Ok(())
    }
}

impl Kind for Merge {
    type State = MergeState;

    fn before_start(&self, _: &mut Step) {}

    fn start(&self, s: &mut Step) -> MergeState {
        s.formation.set_settle(self.follower, self.settle_s);
        MergeState::CatchingUp
    }

    fn advance(&self, state: &mut MergeState, s: &mut Step) -> Next<MergeState> {
        let i = self.follower;
        match state {
            MergeState::CatchingUp => {
                let behind_m = s.formation.spacing_m[i - 1];
                let off = s.drive_to(i, behind_m, Some(self.approach_mps));
                if at_place(off) && s.sees_in_line_ahead(i) {
                    s.capture(i);
                    Next::Enter(MergeState::ClosingUp)
                } else {
                    Next::Stay
                }
            }
            MergeState::ClosingUp if s.since_s() + 1e-9 >= self.settle_s => Next::Complete,
            MergeState::ClosingUp => Next::Stay,
        }
    }

    fn extra_gap(&self, _: &MergeState, _: &Formation) -> Option<PlannedGap> {
        None
    }

    fn probe(&self, _: &MergeState, _: &Formation) -> Option<Probe> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manoeuvre::action::Action;
    use crate::manoeuvre::testing::{Bench, Road};
    use ManoeuvreState as S;

    /// Follower 2 leads followers 2 and 3, 10 m too far back.
    fn bench() -> Bench<Merge> {
        let spec = Merge {
            start_s: 1.0,
            follower: 2,
            approach_mps: 2.0,
            settle_s: 1.0,
            timeout_s: 20.0,
        };
        let mut road = Road::new(3);
        road.positions_m[2] -= 10.0;
        road.positions_m[3] -= 10.0;
        road.gaps_m[1] += 10.0;
        Bench::new(spec, road)
    }

    #[test]
    fn the_second_leader_is_no_member_and_leads_its_part_until_it_merges() {
        let mut b = bench();
        b.stays(0.5);
        assert!(!b.formation.member(2));
        assert_eq!(b.formation.links()[2].v2v_leader, 2);
        b.enters(1.0, S::CatchingUp);
        assert_eq!(b.formation.links()[1].settle_s, 1.0);
    }

    #[test]
    fn it_catches_up_faster_and_at_its_place_its_law_takes_it_over() {
        let mut b = bench();
        b.enters(1.0, S::CatchingUp);
        b.stays(1.1);
        let speed = match b.take()[..] {
            [Action::Drive {
                vehicle: 2,
                speed_mps,
            }] => speed_mps,
            ref a => panic!("{a:?}"),
        };
        assert!(speed > 25.0, "{speed}");
        b.road.positions_m[2] += 10.0;
        b.road.positions_m[3] += 10.0;
        b.road.gaps_m[1] -= 10.0;
        b.enters(1.2, S::ClosingUp);
        assert_eq!(b.take().last(), Some(&Action::Capture { vehicle: 2 }));
        assert!(b.formation.member(2));
        assert_eq!(b.formation.links()[2].v2v_leader, 0);
        assert_eq!(
            b.formation.links()[1].switches,
            0,
            "its own first lock is no switch"
        );
        b.stays(2.1);
        b.enters(2.2, S::Completed);
    }

    #[test]
    fn at_its_place_but_behind_a_car_of_the_traffic_it_keeps_catching_up() {
        let mut b = bench();
        b.enters(1.0, S::CatchingUp);
        b.road.positions_m[2] += 10.0;
        b.road.ahead[1] = Some("car".into());
        b.stays(1.1);
        assert!(!b.formation.member(2));
    }
}
