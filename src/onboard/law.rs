//! A follower's law built from its scenario section, on the follower's car (`Law::controller`).

use crate::core::law::OnCar;
use crate::core::AnyController;
use crate::core::LawSpec;
use crate::scenario::Scenario;

/// Follower `follower` (1-based) of `s` under `law`, fresh; None for a law that runs inside the
/// world (sumo_cc).
pub fn build(s: &Scenario, follower: usize, law: &LawSpec) -> Option<AnyController> {
    law.law().controller(&on_car(s, follower))
}

/// What follower `follower`'s (1-based) law is built for.
pub fn on_car(s: &Scenario, follower: usize) -> OnCar {
    let f = &s.followers[follower - 1];
    OnCar {
        mass_kg: f.params.m,
        desired_gap_m: f.spacing_m - s.vehicles.length_m,
        control_period_s: s.control_period_s,
        nominal: s.vehicles.nominal,
    }
}
