//! The conductor of one platoon's manoeuvres: each step it moves every manoeuvre on by what
//! the network shows (each kind's own step, `crate::manoeuvre`), keeps the leaders of parts at
//! their speed, plans the gaps the manoeuvres open and gives every follower its link; what the
//! manoeuvres report becomes world events. Pure: the SUMO world fills the view and carries out
//! the actions.

use crate::core::Link;
use crate::manoeuvre::run::{Probe, Report, Running};
use crate::manoeuvre::{Action, Formation, ManoeuvreSection, View};
use crate::world::WorldEvent;

/// Every manoeuvre of one platoon and the links they give its followers.
pub struct Conductor {
    runs: Vec<Box<dyn Running>>,
    formation: Formation,
    actions: Vec<Action>,
    events: Vec<WorldEvent>,
}

impl Conductor {
    /// The conductor of `manoeuvres` for the vehicles `ids` (the leader, then followers), at
    /// front-to-front spacings `spacing_m` (follower i's at index i - 1), observed every
    /// `period_s`.
    pub fn new(
        manoeuvres: &[ManoeuvreSection],
        ids: Vec<String>,
        spacing_m: Vec<f64>,
        period_s: f64,
    ) -> Self {
        let newcomers = manoeuvres.iter().filter_map(|m| m.spec().newcomer());
        Self {
            formation: Formation::new(ids, spacing_m, period_s, newcomers),
            runs: manoeuvres.iter().map(ManoeuvreSection::run).collect(),
            actions: Vec::new(),
            events: Vec::new(),
        }
    }

    /// The cars of the traffic the manoeuvres bring, in manoeuvre order, for the view.
    pub fn cars(&self) -> Vec<String> {
        self.runs
            .iter()
            .filter_map(|r| r.spec().network().car.map(|c| c.id.to_string()))
            .collect()
    }

    /// The lane whose room the next view should report and the platoon vehicles it must have
    /// room beside, when a manoeuvre waits for it (the first that does).
    pub fn probe(&self) -> Option<Probe> {
        self.runs.iter().find_map(|r| r.probe(&self.formation))
    }

    /// Whether follower i (1..=N) is a member its controller drives.
    pub fn member(&self, i: usize) -> bool {
        self.formation.member(i)
    }

    /// The followers whose plants take over from SUMO's driver before the next step.
    pub fn captured(&self) -> impl Iterator<Item = usize> + '_ {
        self.actions.iter().filter_map(|a| match a {
            Action::Capture { vehicle } => Some(*vehicle),
            Action::Insert { .. }
            | Action::ChangeLane { .. }
            | Action::Release { .. }
            | Action::Drive { .. } => None,
        })
    }

    /// Follower links for the step last observed.
    pub fn links(&self) -> &[Link] {
        self.formation.links()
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
        let driven = self.actions.len();
        for (k, run) in self.runs.iter_mut().enumerate() {
            let Some(report) = run.advance(&mut self.formation, view, &mut self.actions) else {
                continue;
            };
            let (index, manoeuvre) = (k + 1, run.spec().kind().to_string());
            self.events.push(match report {
                Report::Entered { state, reason } => WorldEvent::Manoeuvre {
                    index,
                    manoeuvre,
                    state,
                    reason,
                },
                Report::Refused(reason) => WorldEvent::ManoeuvreRefused {
                    index,
                    manoeuvre,
                    reason,
                },
            });
        }
        self.formation.drive_heads(view, &mut self.actions, driven);
        self.formation.clear_extra_gaps();
        for run in &self.runs {
            if let Some(gap) = run.extra_gap(&self.formation) {
                self.formation
                    .hold_extra_gap(gap.follower, gap.at(view.time_s));
            }
        }
        self.formation.follow(view);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manoeuvre::{leave::Leave, merge::Merge, split::Split};

    /// A leader and followers 1..=n in one lane, 20 m apart at 25 m/s, each locked on the one
    /// ahead; `at` steps of 0.1 s.
    struct Road {
        ids: Vec<String>,
        ahead: Vec<Option<String>>,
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
                ahead: ids[..n].iter().cloned().map(Some).collect(),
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
                cars: &[],
                car_lanes: &[],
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
            ManoeuvreSection::Split(Split {
                start_s: 1.0,
                follower: 2,
                open_gap_m: 5.0,
                ramp_s: 1.0,
                cruise_speed_mps: Some(23.0),
                timeout_s: 20.0,
            }),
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
            ManoeuvreSection::Merge(Merge {
                start_s: 1.0,
                follower: 2,
                approach_mps: 2.0,
                settle_s: 1.0,
                timeout_s: 20.0,
            }),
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
            ManoeuvreSection::Leave(Leave {
                start_s: 0.0,
                follower: 2,
                lane: 0,
                exit_edge: None,
                open_gap_m: 5.0,
                ramp_s: 1.0,
                settle_s: 1.0,
                timeout_s: 20.0,
            }),
        );
        road.observe(&mut c, 0.0);
        road.observe(&mut c, 1.0);
        road.lanes[2] = Some(0);
        road.observe(&mut c, 1.1);
        assert!(!c.member(2));
        road.ahead[2] = Some("v1".into());
        road.gaps_m[2] = 40.0;
        road.observe(&mut c, 1.2);
        let l3 = c.links()[2];
        assert_eq!((l3.v2v_from, l3.v2v_ahead, l3.switches), (1, true, 1));
    }
}
