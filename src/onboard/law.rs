//! A follower's law built from its scenario section: the section's parameters for the core
//! (`scenario::law::params`) and the core's constructor.

use crate::core::AnyController;
use crate::scenario::law::params;
use crate::scenario::{ControllerSection, Scenario};

/// Follower `follower` (1-based) of `s` under `law`, fresh; None for a law that runs inside the
/// world (sumo_cc).
pub fn build(s: &Scenario, follower: usize, law: &ControllerSection) -> Option<AnyController> {
    let desired_gap_m = s.followers[follower - 1].spacing_m - s.vehicle_length_m;
    let t = s.control_period_s;
    let mass_kg = s.followers[follower - 1].params.m;
    params(law, mass_kg, desired_gap_m, t)
        .map(|p| AnyController::new(&p, desired_gap_m, s.nominal, t))
}
