//! Every follower's ideal-brake shadow (`core::ideal_brake`) in lockstep with a pure-model run:
//! its own actuator (delay, rate limit, limits) asked for full braking at every step.

use super::actuator::{full_braking_n, Actuators, Applied};
use crate::core::ideal_brake::IdealBrake;
use crate::core::Command;
use crate::scenario::Scenario;

/// The shadows of one platoon's followers.
#[derive(Clone, Debug)]
pub struct IdealBrakes {
    shadows: Vec<IdealBrake>,
    actuators: Actuators,
    asked: Vec<Command>,
    applied: Vec<Applied>,
}

impl IdealBrakes {
    /// Shadows of the scenario's followers from their initial states.
    pub fn new(s: &Scenario) -> Self {
        let masses: Vec<f64> = s.followers.iter().map(|f| f.params.m).collect();
        Self {
            shadows: s
                .followers
                .iter()
                .map(|f| IdealBrake::new(f.params, f.initial))
                .collect(),
            actuators: Actuators::new(s.realism.actuator.as_ref(), &masses, s.control_period_s),
            asked: full_braking_n(s)
                .into_iter()
                .map(|f| Command::computed(0, -f, 0.0, 0.0))
                .collect(),
            applied: Vec::with_capacity(masses.len()),
        }
    }

    /// Samples follower i's (index i - 1) shadow against its predecessor's rear; whether the
    /// shadow has met it by now.
    pub fn observe(&mut self, index: usize, predecessor_rear_m: f64) -> bool {
        self.shadows[index].observe(predecessor_rear_m)
    }

    /// Advances every shadow over one control period from t0 in n plant steps of h.
    pub fn advance(&mut self, t0: f64, h: f64, n: u32) {
        self.actuators.apply(&self.asked, &mut self.applied);
        for (s, a) in self.shadows.iter_mut().zip(&self.applied) {
            s.advance(a.force_n, t0, h, n);
        }
    }
}
