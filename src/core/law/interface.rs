//! What every law gives (`Law`) and what it is given: the bounds it is checked against
//! (`LawContext`) and the car it is built for (`OnCar`). Pure.

use crate::bounds::Refusal;
use crate::controller::AnyController;
use crate::lower_level::NominalVehicle;
use crate::message::{V2vAccel, V2vUse};
use crate::tuning::Gain;
use crate::upper_level::{AccelLaw, UpperLaw};

/// One law as a scenario names it: its parameters and what they mean.
pub trait Law {
    /// Which broadcasts the law reads beside the on-board measurement.
    fn v2v_use(&self) -> V2vUse;
    /// All the law's bounds, checked in `at`; the refusal names the key and the reason.
    fn validate(&self, at: &LawContext) -> Result<(), Refused>;
    /// A fresh controller on `car`; None for a law that runs inside the world (sumo_cc).
    fn controller(&self, car: &OnCar) -> Option<AnyController>;
    /// The gains that can change live and where they are; empty for laws that cannot be retuned.
    fn live_gains(&mut self) -> Vec<(Gain, &mut f64)> {
        Vec::new()
    }
    /// How long after it is issued the law knows its command acts, s.
    fn input_delay_s(&self) -> f64 {
        0.0
    }
    /// b_hat, the input gain the law's design assumes, if it has one.
    fn b_hat(&self) -> Option<f64> {
        None
    }
}

/// What a law's bounds are checked against beside its own parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct LawContext {
    /// The scenario table of the law, e.g. `controller` or `controller_override[1].law`.
    pub table: String,
    /// T, the control period, s.
    pub control_period_s: f64,
    /// The run's length, s.
    pub run_duration_s: f64,
    /// b_max, the largest true input gain 1/(m tau) of the scenario's cars.
    pub max_input_gain: f64,
    /// The gap a constant-spacing law keeps, m.
    pub desired_gap_m: f64,
}

impl LawContext {
    /// The full key of the law's own key `k`.
    pub fn key(&self, k: &str) -> String {
        format!("{}.{k}", self.table)
    }

    /// `r` from one of `bounds`' checks, refused under the law's key `k`.
    pub fn at(&self, k: &str, r: Result<(), String>) -> Result<(), Refused> {
        r.map_err(|reason| Refused::new(self.key(k), reason))
    }

    /// A refusal of the law's own key `k`.
    pub fn refuse(&self, k: &str, reason: impl Into<String>) -> Result<(), Refused> {
        Err(Refused::new(self.key(k), reason))
    }

    /// A parameter struct's own refusal (its key in the law's table).
    pub fn own(&self, r: Result<(), Refusal>) -> Result<(), Refused> {
        r.map_err(|(k, reason)| Refused::new(self.key(k), reason))
    }
}

/// A law's parameter refused: the scenario key and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Refused {
    pub key: String,
    pub reason: String,
}

impl Refused {
    /// `key` refused for `reason`.
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// What a law is built for: its car, its place in the platoon and the control period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OnCar {
    /// The follower's own mass, kg (per-car limits of the law's actuator model).
    pub mass_kg: f64,
    /// r_i minus the preceding vehicle's length: the gap a constant-spacing law keeps, m.
    pub desired_gap_m: f64,
    /// T, s.
    pub control_period_s: f64,
    /// What the lower-level step believes of the car.
    pub nominal: NominalVehicle,
}

/// The gap a time-gap law keeps at standstill when its table does not say, m.
pub fn default_standstill_m() -> f64 {
    2.0
}

/// A desired-acceleration law above the lower-level force step on `car`, feeding forward the
/// broadcast acceleration `v2v_accel`.
pub fn above_force_step(law: UpperLaw, car: &OnCar, v2v_accel: V2vAccel) -> AnyController {
    let c = AccelLaw::new(law, car.nominal, car.control_period_s);
    AnyController::Accel(c.with_v2v_accel(v2v_accel))
}
