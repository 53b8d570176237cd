//! The scenario file's TOML shape, exactly as written by users. Validation is in `validate.rs`.

use serde::{Deserialize, Serialize};

pub mod manoeuvre;
pub mod realism;
pub mod supervisor;

use crate::core::law::LawSpec;
pub use crate::core::message::V2vAccel;
use crate::core::Gain;

/// A closed interval [lo, hi] for a randomly drawn parameter.
pub type Bounds = [f64; 2];

/// The whole scenario file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(in crate::scenario) struct ScenarioFile {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub run: RunSection,
    pub platoon: PlatoonSection,
    pub vehicles: VehicleSection,
    pub leader: LeaderSection,
    /// The default law of every follower.
    pub controller: LawSpec,
    /// Followers that run another law than the default.
    #[serde(default)]
    pub controller_override: Vec<ControllerOverride>,
    /// Laws `platoon compare` may name, each replacing the default law of every follower.
    #[serde(default)]
    pub comparison: Option<ComparisonSection>,
    pub objectives: ObjectivesSection,
    pub sumo: Option<SumoSection>,
    /// Realism: actuator limits and delay, sensor imperfections, the radio and controller faults.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuator: Option<realism::ActuatorSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<realism::SensorsSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radio: Option<realism::RadioSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<realism::EstimatorSection>,
    /// The safety supervisor between every follower's law and its car.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub supervisor: Option<supervisor::SupervisorSection>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<realism::FaultSection>,
    /// Gains that change during the run, at given steps (a live run's edits, replayed).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gain_edits: Vec<GainEditSpec>,
    /// Changes of the platoon during the run (SUMO only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub manoeuvres: Vec<manoeuvre::ManoeuvreSection>,
    /// The grid `platoon sweep` runs by default; it does not shape a run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<SweepSection>,
}

/// `[sweep]`: the default grid of `platoon sweep`, in its command-line syntax.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSection {
    /// e.g. "1..1000" (inclusive) or "1,2,5".
    pub seeds: Option<String>,
    /// e.g. ["controller.k3=100,300,1000"].
    #[serde(default)]
    pub set: Vec<String>,
}

/// `[run]`: timing and seed.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    pub duration_s: f64,
    pub control_period_s: f64,
    pub plant_step_s: f64,
    pub seed: u64,
}

/// `[platoon]`: size, spacing and initial states (leader first).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PlatoonSection {
    pub followers: usize,
    /// r_i, desired front-to-front spacing, the same for every follower unless `spacing_per_follower_m` is given.
    pub spacing_m: f64,
    pub spacing_per_follower_m: Option<Vec<f64>>,
    pub vehicle_length_m: f64,
    pub initial_position_m: Vec<f64>,
    pub initial_speed_mps: Vec<f64>,
    pub initial_accel_mps2: Vec<f64>,
    /// Seeded random initial errors added to the followers' initial states.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub random_initial: Option<RandomInitial>,
}

/// `[platoon.random_initial]`: each follower's initial spacing error, speed and acceleration
/// are shifted by uniform draws on [-max, max] with the seed (positions move so that the
/// spacing error changes by exactly the draw).
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RandomInitial {
    #[serde(default)]
    pub max_spacing_error_m: f64,
    #[serde(default)]
    pub max_speed_error_mps: f64,
    #[serde(default)]
    pub max_accel_mps2: f64,
}

/// `[vehicles]`: bounds for seeded draws, or every follower's parameters given.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSection {
    pub mass_kg: Bounds,
    pub air_drag_kg_per_m: Bounds,
    pub rolling_resistance: Bounds,
    pub inertial_delay_s: Bounds,
    pub disturbance: DisturbanceBounds,
    /// A road load in force terms, drawn per follower beside `disturbance`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub road_load: Option<RoadLoadBounds>,
    pub given: Option<Vec<GivenVehicle>>,
    /// What the lower-level controllers believe of every vehicle [default: the middle of the bounds].
    pub nominal: Option<NominalSection>,
    /// The plausibility bound on a command: |force_n| <= mass_kg * max_accel_mps2
    /// [default: `DEFAULT_MAX_ACCEL_MPS2`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_accel_mps2: Option<f64>,
}

/// Above the largest |force_n|/mass any shipped scenario's law commands (5622 m/s^2: the paper's
/// eps = 0.01 gains in their first milliseconds, which the engine lag filters), m/s^2.
pub const DEFAULT_MAX_ACCEL_MPS2: f64 = 1e4;

/// `[vehicles.nominal]`: the nominal vehicle of the lower-level force step.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct NominalSection {
    pub mass_kg: f64,
    pub air_drag_kg_per_m: f64,
    pub rolling_resistance: f64,
}

/// `[vehicles.disturbance]`: bounds of sigma(t) = A exp(-r t) + B sin(w t), in m/s^3.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceBounds {
    pub decay_amplitude_mps3: Bounds,
    pub decay_rate_per_s: Bounds,
    pub sine_amplitude_mps3: Bounds,
    pub sine_freq_rad_per_s: Bounds,
}

/// `[vehicles.road_load]`: bounds of each follower's road grade and head wind, drawn per seed
/// (also for given vehicles: the road is not the car).
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RoadLoadBounds {
    /// Rise over run x 100, uphill positive [default: level].
    #[serde(default)]
    pub grade_percent: Bounds,
    /// Wind along the road against the car, tail wind negative [default: still air], m/s.
    #[serde(default)]
    pub head_wind_mps: Bounds,
}

/// Steeper than any public road a platoon would drive (motorways are designed to 4-6 %), %.
pub const MAX_GRADE_PERCENT: f64 = 30.0;
/// Beaufort 12, hurricane force, m/s.
pub const MAX_WIND_MPS: f64 = 33.0;

/// One `[[vehicles.given]]` entry: a follower's parameters, not drawn.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GivenVehicle {
    pub mass_kg: f64,
    pub air_drag_kg_per_m: f64,
    pub rolling_resistance: f64,
    pub inertial_delay_s: f64,
    pub decay_amplitude_mps3: f64,
    pub decay_rate_per_s: f64,
    pub sine_amplitude_mps3: f64,
    pub sine_freq_rad_per_s: f64,
}

/// `[leader]`: a virtual leader model (manoeuvres or a recorded drive) or a SUMO-driven vehicle.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum LeaderSection {
    /// The virtual leader of eq. Model0, driven by sin^2 manoeuvres.
    Virtual {
        inertial_delay_s: f64,
        #[serde(default)]
        manoeuvres: Vec<Manoeuvre>,
        /// Whether the leader has a radio and broadcasts its speed and acceleration.
        #[serde(default)]
        broadcasts: bool,
    },
    /// The leader of eq. Model0 driven through a recorded drive: a CSV of time and speed or
    /// acceleration (see `recording.rs`).
    Recorded {
        /// The CSV, relative to the scenario file.
        file: String,
        inertial_delay_s: f64,
        /// The recording's time at the run's t = 0 [default: its first row's], s.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        start_s: Option<f64>,
        #[serde(default)]
        broadcasts: bool,
    },
    /// A vehicle of the SUMO route file, driven by SUMO's own car-following model.
    Sumo {
        vehicle_id: String,
        #[serde(default)]
        broadcasts: bool,
    },
}

impl LeaderSection {
    /// Whether the leader broadcasts.
    pub fn broadcasts(&self) -> bool {
        match self {
            LeaderSection::Virtual { broadcasts, .. }
            | LeaderSection::Recorded { broadcasts, .. }
            | LeaderSection::Sumo { broadcasts, .. } => *broadcasts,
        }
    }
}

/// One `[[leader.manoeuvres]]`: a_des = peak sin^2(pi (t - start)/duration).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Manoeuvre {
    pub start_s: f64,
    pub duration_s: f64,
    pub peak_accel_mps2: f64,
}

/// One `[[controller_override]]`: followers that run `law` instead of the default.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerOverride {
    pub followers: Vec<usize>,
    pub law: LawSpec,
}

/// `[comparison]`: named laws for `platoon compare`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ComparisonSection {
    pub laws: std::collections::BTreeMap<String, LawSpec>,
}

/// `[objectives]`: the paper's delta and eps and the summary windows.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectivesSection {
    pub delta_m: f64,
    pub eps_m: f64,
    pub settle_window_s: [f64; 2],
    #[serde(default)]
    pub windows_s: Vec<[f64; 2]>,
    /// Inter-event times are reported after this instant, s.
    #[serde(default = "default_transient")]
    pub transient_s: f64,
}

fn default_transient() -> f64 {
    1.0
}

/// `[sumo]`: how the platoon enters the SUMO network.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SumoSection {
    /// The .sumocfg, relative to the scenario file.
    pub config: String,
    pub route: String,
    pub vehicle_type: String,
    /// The vType (carFollowModel="CC") of followers whose law is sumo_cc.
    pub cc_vehicle_type: Option<String>,
    #[serde(default)]
    pub lane: u32,
    /// Added to `initial_position_m` to give the depart position on the route's first edge, m.
    #[serde(default)]
    pub position_offset_m: f64,
    #[serde(default)]
    pub extra_args: Vec<String>,
    /// What a follower's own accelerometer reads.
    #[serde(default)]
    pub accel_sensor: AccelSensor,
}

/// The source of a vehicle's own acceleration measurement in SUMO.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AccelSensor {
    /// The vehicle's own plant at the sample instant, as an on-board accelerometer reads it.
    #[default]
    Plant,
    /// SUMO's reported acceleration: (v_k - v_{k-1})/T, the mean over the last step.
    Sumo,
}

/// `[[gain_edits]]`: follower `follower`'s gain `gain` becomes `value` from step `step` on.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GainEditSpec {
    pub step: u64,
    pub follower: usize,
    pub gain: Gain,
    pub value: f64,
}
