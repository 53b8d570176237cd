//! `[supervisor]` as written: the safety supervisor on board every follower (`core::supervisor`).
//! Every key has a default from the scenario's car; an empty table is a supervisor.

use serde::{Deserialize, Serialize};

/// `[supervisor]`: what the supervisor assumes of the car and of the vehicle ahead.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorSection {
    /// The braking the follower counts on, m/s^2 [default: `[actuator]`'s braking bound for the
    /// heaviest car of `[vehicles]`, within its tyre friction].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub braking_mps2: Option<f64>,
    /// The hardest braking assumed of the vehicle ahead, m/s^2 [default: `braking_mps2`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub predecessor_braking_mps2: Option<f64>,
    /// From a command to its full effect, s [default: the actuator's input delay, plus the largest
    /// inertial delay of `[vehicles]`, plus the gap and speed sensors' longest latency plus sample
    /// period (one control period for an exact sensor)].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reaction_s: Option<f64>,
    /// The braking deficit assumed until the car has shown its own, m/s^2 [default: the most
    /// `[vehicles.disturbance]` can add at 0 s, the largest inertial delay x sigma(0)].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deficit_prior_mps2: Option<f64>,
    /// The gap left at a standstill, m [default: 1].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub standstill_gap_m: Option<f64>,
}
