//! Checks `[supervisor]` and fills its defaults from the scenario's car (`core::supervisor`).

use super::Check;
use crate::core::plant::G;
use crate::core::supervisor::SupervisorParams;
use crate::error::InputError;
use crate::scenario::file::supervisor::SupervisorSection;
use crate::scenario::file::ScenarioFile;
use crate::scenario::spec::realism::{ActuatorSpec, ChannelSpec, ForceBound, SensorSpec};

/// The gap the supervisor leaves at a standstill unless told, m.
const DEFAULT_STANDSTILL_GAP_M: f64 = 1.0;

/// `[supervisor]` of `f`, whose actuator and sensors validated to `actuator` and `sensors`.
pub(super) fn check(
    c: &Check,
    s: &SupervisorSection,
    f: &ScenarioFile,
    actuator: Option<&ActuatorSpec>,
    sensors: &SensorSpec,
) -> Result<SupervisorParams, InputError> {
    let braking_mps2 = match s.braking_mps2 {
        Some(b) => b,
        None => default_braking_mps2(f, actuator).ok_or_else(|| {
            c.error(
                "supervisor.braking_mps2",
                "is required: the scenario's [actuator] bounds no braking to take it from",
            )
        })?,
    };
    c.positive("supervisor.braking_mps2", braking_mps2)?;
    let predecessor_braking_mps2 = s.predecessor_braking_mps2.unwrap_or(braking_mps2);
    c.positive(
        "supervisor.predecessor_braking_mps2",
        predecessor_braking_mps2,
    )?;
    let reaction_s = s
        .reaction_s
        .unwrap_or_else(|| default_reaction_s(f, actuator, sensors));
    c.positive("supervisor.reaction_s", reaction_s)?;
    let standstill_gap_m = s.standstill_gap_m.unwrap_or(DEFAULT_STANDSTILL_GAP_M);
    c.non_negative("supervisor.standstill_gap_m", standstill_gap_m)?;
    let v = &f.vehicles;
    let lag_s = match &v.given {
        Some(g) => g.iter().map(|g| g.inertial_delay_s).sum::<f64>() / g.len() as f64,
        None => 0.5 * (v.inertial_delay_s[0] + v.inertial_delay_s[1]),
    };
    let deficit_prior_mps2 = s
        .deficit_prior_mps2
        .unwrap_or_else(|| default_deficit_prior_mps2(f));
    c.non_negative("supervisor.deficit_prior_mps2", deficit_prior_mps2)?;
    Ok(SupervisorParams {
        braking_mps2,
        predecessor_braking_mps2,
        reaction_s,
        standstill_gap_m,
        lag_s,
        delay_periods: actuator.map_or(0, |a| a.delay_steps),
        deficit_prior_mps2,
    })
}

/// The actuator's braking for the heaviest car the scenario may draw, within its tyre friction, m/s^2.
fn default_braking_mps2(f: &ScenarioFile, actuator: Option<&ActuatorSpec>) -> Option<f64> {
    let a = actuator?;
    let v = &f.vehicles;
    let heaviest_kg = match &v.given {
        Some(g) => g.iter().map(|g| g.mass_kg).fold(0.0, f64::max),
        None => v.mass_kg[1],
    };
    let bound = match a.max_braking {
        ForceBound::Unlimited => None,
        ForceBound::Newtons(n) => Some(n / heaviest_kg),
        ForceBound::AccelMps2(b) => Some(b),
    };
    let friction = a.tyre_friction.map(|mu| mu * G);
    match (bound, friction) {
        (Some(b), Some(f)) => Some(b.min(f)),
        (b, f) => b.or(f),
    }
}

/// Input delay + the largest inertial delay + the gap and speed sensors' longest latency plus
/// sample period, s.
fn default_reaction_s(f: &ScenarioFile, actuator: Option<&ActuatorSpec>, s: &SensorSpec) -> f64 {
    let dt = f.run.control_period_s;
    let v = &f.vehicles;
    let lag_s = match &v.given {
        Some(g) => g.iter().map(|g| g.inertial_delay_s).fold(0.0, f64::max),
        None => v.inertial_delay_s[1],
    };
    let sensing = |c: &ChannelSpec| (c.delay_steps as f64 + c.sample_period_steps as f64) * dt;
    let sensing_s = [&s.gap, &s.preceding_speed, &s.speed]
        .into_iter()
        .map(sensing)
        .fold(0.0, f64::max);
    let delay_s = actuator.map_or(0.0, |a| a.delay_steps as f64 * dt);
    delay_s + lag_s + sensing_s
}

/// The largest acceleration `[vehicles.disturbance]` can add at 0 s: tau sigma(0), the largest
/// inertial delay times the largest decaying and sine amplitudes, m/s^2.
fn default_deficit_prior_mps2(f: &ScenarioFile) -> f64 {
    let v = &f.vehicles;
    match &v.given {
        Some(g) => g
            .iter()
            .map(|g| {
                g.inertial_delay_s * (g.decay_amplitude_mps3.abs() + g.sine_amplitude_mps3.abs())
            })
            .fold(0.0, f64::max),
        None => {
            let d = &v.disturbance;
            v.inertial_delay_s[1]
                * (d.decay_amplitude_mps3[1].abs() + d.sine_amplitude_mps3[1].abs())
        }
    }
}
