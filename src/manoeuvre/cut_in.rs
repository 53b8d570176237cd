//! `kind = "cut_in"`: a car that SUMO drives, with no controller and no V2V, is put beside the
//! gap in front of a follower and changes into it without cooperation; at `leave_s` it changes
//! back out.

use serde::{Deserialize, Serialize};

use super::action::{Action, Target};
use super::formation::{Formation, Newcomer};
use super::run::{Kind, KindState, Next, PlannedGap, Probe, Step};
use super::spec::{
    default_settle_s, default_timeout_s, Car, Keys, LaneMeant, LaneUse, Network, Spec,
};
use super::state::ManoeuvreState;
use crate::error::InputError;

/// `[[manoeuvres]]` with `kind = "cut_in"`: the car is put on `from_lane` beside the gap in
/// front of `follower`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CutIn {
    pub start_s: f64,
    pub follower: usize,
    /// The car's SUMO id (new to the network) and its vType in the route file.
    pub vehicle_id: String,
    pub vehicle_type: String,
    pub from_lane: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub leave_s: Option<f64>,
    /// How long a follower takes to absorb the jump of its gap, s.
    #[serde(default = "default_settle_s")]
    pub settle_s: f64,
    #[serde(default = "default_timeout_s")]
    pub timeout_s: f64,
}

/// A cut-in after its start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CutInState {
    /// SUMO is asked to put the car beside the gap.
    Inserting,
    /// The car is in the network and changes into the gap.
    CuttingIn,
    /// The follower's radar sees the car.
    InGap,
    /// The car changes back out.
    CuttingOut,
    /// The follower sees the vehicle in line ahead again and absorbs the jump.
    ClosingUp,
}

impl KindState for CutInState {
    fn reported(&self) -> ManoeuvreState {
        match self {
            CutInState::Inserting => ManoeuvreState::Inserting,
            CutInState::CuttingIn => ManoeuvreState::CuttingIn,
            CutInState::InGap => ManoeuvreState::InGap,
            CutInState::CuttingOut => ManoeuvreState::CuttingOut,
            CutInState::ClosingUp => ManoeuvreState::ClosingUp,
        }
    }
}

impl Spec for CutIn {
    fn kind(&self) -> &'static str {
        "cut_in"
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
        None
    }

    fn earliest_end_s(&self) -> f64 {
        self.leave_s.unwrap_or(self.start_s + self.settle_s)
    }

    fn latest_end_s(&self) -> f64 {
        self.leave_s.unwrap_or(self.start_s) + self.timeout_s
    }

    fn validate(&self, c: &Keys) -> Result<(), InputError> {
        if self.vehicle_id.is_empty() {
            c.fail("vehicle_id", "must name the car that cuts in")?;
        }
        if let Some(j) = c.earlier_car(&self.vehicle_id) {
            let why = format!(
                "{:?} is manoeuvres[{}]'s car too: name a new one",
                self.vehicle_id,
                j + 1
            );
            c.fail("vehicle_id", why)?;
        }
        if self.vehicle_type.is_empty() {
            c.fail("vehicle_type", "must name a vType of the route file")?;
        }
        c.positive("settle_s", self.settle_s)?;
        let Some(l) = self.leave_s else {
            return Ok(());
        };
        c.periods("leave_s", l)?;
        if l <= self.start_s {
            let why = format!("{l} s is not after start_s = {} s", self.start_s);
            c.fail("leave_s", why)?;
        }
        if l >= c.duration_s {
            let why = format!(
                "{l} s is not before the run's end (run.duration_s = {})",
                c.duration_s
            );
            c.fail("leave_s", why)?;
        }
        Ok(())
    }

    fn network(&self) -> Network<'_> {
        Network {
            lane: Some(LaneUse {
                key: "from_lane",
                lane: self.from_lane,
                meant: LaneMeant::Beside("cut-in car"),
            }),
            exit_edge: None,
            car: Some(Car {
                id: &self.vehicle_id,
                vehicle_type: &self.vehicle_type,
            }),
            departs_on: None,
            moves_platoon_to: None,
        }
    }
}

impl Kind for CutIn {
    type State = CutInState;

    fn before_start(&self, _: &mut Step) {}

    fn start(&self, s: &mut Step) -> CutInState {
        let ahead = s.formation.in_line_ahead(self.follower);
        s.act(Action::Insert {
            vehicle_id: self.vehicle_id.clone(),
            vehicle_type: self.vehicle_type.clone(),
            lane: self.from_lane,
            ahead,
            behind: self.follower,
        });
        CutInState::Inserting
    }

    fn advance(&self, state: &mut CutInState, s: &mut Step) -> Next<CutInState> {
        let i = self.follower;
        match state {
            CutInState::Inserting => self.inserting(s),
            CutInState::CuttingIn if s.view.sees(i, &self.vehicle_id) => {
                s.formation.set_settle(i, self.settle_s);
                Next::Enter(CutInState::InGap)
            }
            CutInState::CuttingIn => Next::Stay,
            CutInState::InGap => self.in_gap(s),
            CutInState::CuttingOut if s.sees_in_line_ahead(i) => Next::Enter(CutInState::ClosingUp),
            CutInState::CuttingOut => Next::Stay,
            CutInState::ClosingUp if s.settled(i) => Next::Complete,
            CutInState::ClosingUp => Next::Stay,
        }
    }

    fn extra_gap(&self, _: &CutInState, _: &Formation) -> Option<PlannedGap> {
        None
    }

    fn probe(&self, _: &CutInState, _: &Formation) -> Option<Probe> {
        None
    }
}

impl CutIn {
    /// Once SUMO has the car: into the follower's lane; after a second without it, a refusal.
    fn inserting(&self, s: &mut Step) -> Next<CutInState> {
        if s.view.car_lane(&self.vehicle_id).is_some() {
            let lane = s.view.lanes[self.follower].unwrap_or(0);
            s.act(Action::ChangeLane {
                vehicle: Target::Car(self.vehicle_id.clone()),
                lane,
            });
            Next::Enter(CutInState::CuttingIn)
        } else if s.since_s() >= 1.0 {
            Next::Refuse(format!(
                "no gap on lane {}: SUMO has not inserted the car beside follower {}'s gap",
                self.from_lane, self.follower
            ))
        } else {
            Next::Stay
        }
    }

    /// In the gap: out again at `leave_s`, or done once the follower has absorbed the jump.
    fn in_gap(&self, s: &mut Step) -> Next<CutInState> {
        match self.leave_s {
            Some(l) if s.t() + 1e-9 >= l => {
                s.act(Action::ChangeLane {
                    vehicle: Target::Car(self.vehicle_id.clone()),
                    lane: self.from_lane,
                });
                Next::Enter(CutInState::CuttingOut)
            }
            Some(_) => Next::Stay,
            None if s.since_s() >= self.settle_s && s.settled(self.follower) => Next::Complete,
            None => Next::Stay,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manoeuvre::run::Running;
    use crate::manoeuvre::testing::{Bench, Road};
    use ManoeuvreState as S;

    /// A car cuts in front of follower 2 (of 3) from lane 2 at 1 s.
    fn bench(leave_s: Option<f64>) -> Bench<CutIn> {
        let spec = CutIn {
            start_s: 1.0,
            follower: 2,
            vehicle_id: "car".into(),
            vehicle_type: "t".into(),
            from_lane: 2,
            leave_s,
            settle_s: 1.0,
            timeout_s: 20.0,
        };
        Bench::new(spec, Road::new(3))
    }

    fn car() -> Target {
        Target::Car("car".into())
    }

    /// Up to the car in the gap, at 3.3 s: the follower's radar locks on it 10 m closer.
    fn in_gap(b: &mut Bench<CutIn>) {
        b.enters(1.0, S::Inserting);
        b.road.cars = vec!["car".into()];
        b.road.car_lanes = vec![Some(2)];
        b.enters(3.1, S::CuttingIn);
        b.road.ahead[1] = Some("car".into());
        b.road.gaps_m[1] = 6.0;
        b.enters(3.3, S::InGap);
        b.take();
    }

    #[test]
    fn at_its_start_it_asks_sumo_for_the_car_beside_the_followers_gap() {
        let mut b = bench(None);
        b.stays(0.9);
        assert!(b.take().is_empty());
        b.enters(1.0, S::Inserting);
        let insert = Action::Insert {
            vehicle_id: "car".into(),
            vehicle_type: "t".into(),
            lane: 2,
            ahead: 1,
            behind: 2,
        };
        assert_eq!(b.take(), [insert]);
    }

    #[test]
    fn until_sumo_has_the_car_it_refuses_once_a_second_then_the_car_changes_into_the_lane() {
        let mut b = bench(None);
        b.enters(1.0, S::Inserting);
        b.take();
        b.stays(1.5);
        let why = "no gap on lane 2: SUMO has not inserted the car beside follower 2's gap";
        b.refuses(2.0, why);
        b.stays(2.5);
        b.refuses(3.0, why);
        b.road.cars = vec!["car".into()];
        b.road.car_lanes = vec![Some(2)];
        b.enters(3.1, S::CuttingIn);
        let into = Action::ChangeLane {
            vehicle: car(),
            lane: 1,
        };
        assert_eq!(b.take(), [into]);
    }

    #[test]
    fn it_is_in_the_gap_once_the_followers_radar_sees_it_and_the_follower_settles_over_its_time() {
        let mut b = bench(None);
        b.enters(1.0, S::Inserting);
        b.road.cars = vec!["car".into()];
        b.road.car_lanes = vec![Some(2)];
        b.enters(3.1, S::CuttingIn);
        b.stays(3.2);
        b.road.ahead[1] = Some("car".into());
        b.road.gaps_m[1] = 6.0;
        b.enters(3.3, S::InGap);
        assert_eq!(b.formation.links()[1].settle_s, 1.0);
        assert_eq!(b.formation.links()[1].switches, 1);
        // A 10 m jump takes sqrt(5.78 * 10) = 7.6 s to absorb at 1 m/s^2: longer than settle_s.
        b.stays(4.4);
        b.stays(10.8);
        b.enters(11.0, S::Completed);
    }

    #[test]
    fn with_a_leave_time_it_cuts_out_and_closes_up_once_the_follower_has_settled_again() {
        let mut b = bench(Some(5.0));
        in_gap(&mut b);
        b.stays(4.9);
        b.enters(5.0, S::CuttingOut);
        let out = Action::ChangeLane {
            vehicle: car(),
            lane: 2,
        };
        assert_eq!(b.take(), [out]);
        b.stays(5.1);
        b.road.ahead[1] = Some("v1".into());
        b.road.gaps_m[1] = 16.0;
        b.enters(5.2, S::ClosingUp);
        b.stays(12.7);
        b.enters(12.9, S::Completed);
    }

    #[test]
    fn its_network_needs_are_its_lane_beside_the_platoon_and_its_car() {
        let b = bench(None);
        let spec = b.run.spec().network();
        assert_eq!(spec.car.map(|c| (c.id, c.vehicle_type)), Some(("car", "t")));
        assert_eq!(spec.lane.map(|l| (l.key, l.lane)), Some(("from_lane", 2)));
    }
}
