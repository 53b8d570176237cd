//! A road without SUMO for the kinds' tests: a platoon in one lane, and one manoeuvre run on it.

use super::action::Action;
use super::formation::Formation;
use super::run::{Kind, Report, Run, Running};
use super::state::ManoeuvreState;
use super::view::View;

/// A leader and followers 1..=n on lane 1, 20 m apart at 25 m/s, each locked on the one ahead;
/// what the tests change is what the next view shows.
pub struct Road {
    pub ids: Vec<String>,
    pub ahead: Vec<Option<String>>,
    pub gaps_m: Vec<f64>,
    pub speeds_mps: Vec<f64>,
    pub accels_mps2: Vec<f64>,
    pub lanes: Vec<Option<u32>>,
    pub positions_m: Vec<f64>,
    pub cars: Vec<String>,
    pub car_lanes: Vec<Option<u32>>,
    pub lane_clear: Option<bool>,
}

impl Road {
    pub fn new(n: usize) -> Self {
        let ids: Vec<String> = (0..=n).map(|i| format!("v{i}")).collect();
        Self {
            ahead: ids[..n].iter().cloned().map(Some).collect(),
            gaps_m: vec![16.0; n],
            speeds_mps: vec![25.0; n + 1],
            accels_mps2: vec![0.0; n + 1],
            lanes: vec![Some(1); n + 1],
            positions_m: (0..=n).map(|i| 100.0 - 20.0 * i as f64).collect(),
            cars: Vec::new(),
            car_lanes: Vec::new(),
            lane_clear: Some(true),
            ids,
        }
    }

    pub fn view(&self, time_s: f64) -> View<'_> {
        View {
            time_s,
            ahead: &self.ahead,
            gaps_m: &self.gaps_m,
            target_speeds_mps: &self.speeds_mps[..self.ids.len() - 1],
            lanes: &self.lanes,
            positions_m: &self.positions_m,
            speeds_mps: &self.speeds_mps,
            accels_mps2: &self.accels_mps2,
            cars: &self.cars,
            car_lanes: &self.car_lanes,
            lane_clear: self.lane_clear,
        }
    }
}

/// One manoeuvre of kind K on a road, stepped as the conductor steps it: the manoeuvre, then
/// the links from what the road shows.
pub struct Bench<K: Kind> {
    pub road: Road,
    pub formation: Formation,
    pub run: Run<K>,
    pub actions: Vec<Action>,
}

impl<K: Kind> Bench<K> {
    pub fn new(spec: K, road: Road) -> Self {
        let n = road.ids.len() - 1;
        let formation = Formation::new(road.ids.clone(), vec![20.0; n], 0.1, spec.newcomer());
        Self {
            road,
            formation,
            run: Run::new(spec),
            actions: Vec::new(),
        }
    }

    /// The step at `t`: what the manoeuvre reports.
    pub fn at(&mut self, t: f64) -> Option<Report> {
        let view = self.road.view(t);
        let report = self
            .run
            .advance(&mut self.formation, &view, &mut self.actions);
        self.formation.follow(&view);
        report
    }

    /// The step at `t`, which enters `state`.
    pub fn enters(&mut self, t: f64, state: ManoeuvreState) {
        let r = self.at(t);
        assert_eq!(
            r,
            Some(Report::Entered {
                state,
                reason: None
            }),
            "at {t} s"
        );
    }

    /// The step at `t`, which stays where it is.
    pub fn stays(&mut self, t: f64) {
        let before = self.run.state();
        assert_eq!(self.at(t), None, "at {t} s");
        assert_eq!(self.run.state(), before, "at {t} s");
    }

    /// The step at `t`, which refuses with a reason containing `why`.
    pub fn refuses(&mut self, t: f64, why: &str) {
        match self.at(t) {
            Some(Report::Refused(r)) => assert!(r.contains(why), "at {t} s: {r}"),
            r => panic!("at {t} s: {r:?}, not a refusal"),
        }
    }

    /// The actions asked for since the last take.
    pub fn take(&mut self) -> Vec<Action> {
        std::mem::take(&mut self.actions)
    }
}

/// A checker that refuses the first bad key, as the scenario's does (without its words).
pub struct FirstBad;

impl super::spec::Checker for FirstBad {
    fn fail(&self, key: &str, reason: String) -> Result<(), crate::error::InputError> {
        Err(crate::error::InputError::new(
            std::path::Path::new("s.toml"),
            key,
            reason,
        ))
    }

    fn positive(&self, key: &str, x: f64) -> Result<(), crate::error::InputError> {
        if x > 0.0 {
            Ok(())
        } else {
            self.fail(key, "must be positive".into())
        }
    }

    fn non_negative(&self, key: &str, x: f64) -> Result<(), crate::error::InputError> {
        if x >= 0.0 {
            Ok(())
        } else {
            self.fail(key, "must not be negative".into())
        }
    }

    fn periods(&self, key: &str, x: f64, period_s: f64) -> Result<(), crate::error::InputError> {
        let n = (x / period_s).round();
        if (n * period_s - x).abs() < 1e-9 {
            Ok(())
        } else {
            self.fail(key, "not a whole number of periods".into())
        }
    }
}

/// The first bad key of manoeuvre `index` among `all`, in a 60 s run at 0.1 s of a platoon
/// 20 m apart whose follower 2 starts 10 m behind its place; None: all good.
pub fn first_bad(all: &[&dyn super::spec::Spec], index: usize) -> Option<(String, String)> {
    let keys = super::spec::Keys {
        checker: &FirstBad,
        index,
        all,
        duration_s: 60.0,
        control_period_s: 0.1,
        spacing_m: 20.0,
        initial_position_m: &[100.0, 80.0, 50.0, 30.0],
    };
    all[index].validate(&keys).err().map(|e| (e.key, e.reason))
}
