//! `kind = "split"`: the platoon splits in front of a follower, which opens its gap and then
//! leads the rear part, driven by SUMO in lane; the followers behind it follow it.

use serde::{Deserialize, Serialize};

use super::formation::{Formation, Newcomer};
use super::run::{Kind, KindState, Next, PlannedGap, Probe, Step};
use super::spec::{default_open_gap_m, default_ramp_s, default_timeout_s, Keys, Network, Spec};
use super::state::ManoeuvreState;
use crate::error::InputError;

/// `[[manoeuvres]]` with `kind = "split"`: `follower` opens its gap by `open_gap_m` over
/// `ramp_s`, then leads at `cruise_speed_mps` (default: its speed at the split).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Split {
    pub start_s: f64,
    pub follower: usize,
    #[serde(default = "default_open_gap_m")]
    pub open_gap_m: f64,
    #[serde(default = "default_ramp_s")]
    pub ramp_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cruise_speed_mps: Option<f64>,
    #[serde(default = "default_timeout_s")]
    pub timeout_s: f64,
}

/// A split after its start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SplitState {
    /// The follower opens its gap, from `opened_s` on.
    OpeningGap { opened_s: f64 },
}

impl KindState for SplitState {
    fn reported(&self) -> ManoeuvreState {
        match self {
            SplitState::OpeningGap { .. } => ManoeuvreState::OpeningGap,
        }
    }
}

impl Spec for Split {
    fn kind(&self) -> &'static str {
        "split"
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

    /// The new head.
    fn delta_exempt(&self, _followers: usize) -> Vec<usize> {
        vec![self.follower]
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
        if let Some(v) = self.cruise_speed_mps {
            c.non_negative("cruise_speed_mps", v)?;
        }
        Ok(())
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

impl Kind for Split {
    type State = SplitState;

    fn before_start(&self, _: &mut Step) {}

    fn start(&self, s: &mut Step) -> SplitState {
        SplitState::OpeningGap { opened_s: s.t() }
    }

    fn advance(&self, state: &mut SplitState, s: &mut Step) -> Next<SplitState> {
        match state {
            // From this step SUMO's driver keeps it in lane at its cruise speed.
            SplitState::OpeningGap { .. } if s.since_s() + 1e-9 >= self.ramp_s => {
                let i = self.follower;
                let cruise = self.cruise_speed_mps.unwrap_or(s.view.speeds_mps[i]);
                s.formation.lead(i, cruise, s.view);
                Next::Complete
            }
            SplitState::OpeningGap { .. } => Next::Stay,
        }
    }

    fn extra_gap(&self, state: &SplitState, _: &Formation) -> Option<PlannedGap> {
        match state {
            SplitState::OpeningGap { opened_s } => Some(PlannedGap {
                follower: self.follower,
                open_m: self.open_gap_m,
                ramp_s: self.ramp_s,
                opened_s: *opened_s,
            }),
        }
    }

    fn probe(&self, _: &SplitState, _: &Formation) -> Option<Probe> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manoeuvre::run::Running;
    use crate::manoeuvre::testing::{Bench, Road};
    use ManoeuvreState as S;

    fn bench(cruise_speed_mps: Option<f64>) -> Bench<Split> {
        let spec = Split {
            start_s: 1.0,
            follower: 2,
            open_gap_m: 5.0,
            ramp_s: 1.0,
            cruise_speed_mps,
            timeout_s: 20.0,
        };
        Bench::new(spec, Road::new(3))
    }

    #[test]
    fn the_follower_opens_its_gap_over_the_ramp_then_leads_the_rear_part() {
        let mut b = bench(Some(23.0));
        b.stays(0.9);
        assert!(b.run.extra_gap(&b.formation).is_none());
        b.enters(1.0, S::OpeningGap);
        let gap = b.run.extra_gap(&b.formation).expect("its gap opens");
        assert_eq!((gap.follower, gap.open_m, gap.opened_s), (2, 5.0, 1.0));
        assert!(gap.at(1.5).value > 0.0 && gap.at(1.5).value < 5.0);
        b.stays(1.9);
        assert!(b.formation.member(2));
        b.enters(2.0, S::Completed);
        assert!(!b.formation.member(2));
        assert!(b.run.extra_gap(&b.formation).is_none());
        let l3 = b.formation.links()[2];
        assert_eq!((l3.v2v_from, l3.v2v_leader), (2, 2));
        assert!(
            b.take().is_empty(),
            "the conductor keeps it at its cruise speed"
        );
    }

    #[test]
    fn without_a_cruise_speed_a_head_keeps_its_speed_at_the_split() {
        let mut b = bench(None);
        b.enters(1.0, S::OpeningGap);
        b.road.speeds_mps[2] = 24.0;
        b.enters(2.0, S::Completed);
        let view = b.road.view(2.1);
        let mut actions = Vec::new();
        b.formation.drive_heads(&view, &mut actions, 0);
        // From 24 m/s at rest towards 24 m/s: it stays.
        assert_eq!(
            actions,
            [Action::Drive {
                vehicle: 2,
                speed_mps: 24.0
            }]
        );
    }

    use crate::manoeuvre::action::Action;
}
