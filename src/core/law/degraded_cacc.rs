//! Degraded CACC as a scenario names it (`kind = "degraded_cacc"`): Ploeg's CACC while the
//! predecessor's broadcast is fresh, radar's estimate of its acceleration when it is not.

use serde::{Deserialize, Serialize};

use super::interface::{above_force_step, default_standstill_m, Law, LawContext, OnCar, Refused};
use super::ploeg::PloegSpec;
use crate::bounds::{non_negative, positive};
use crate::controller::AnyController;
use crate::degraded_cacc::{DegradedCacc, DegradedCaccParams};
use crate::message::{V2vAccel, V2vUse};
use crate::upper_level::UpperLaw;

/// Degraded CACC's table: Ploeg's gains, the broadcast timeout and the radar estimator.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DegradedCaccSpec {
    pub time_gap_s: f64,
    pub kp: f64,
    pub kd: f64,
    #[serde(default = "default_standstill_m")]
    pub standstill_gap_m: f64,
    /// A broadcast older than this is stale, s.
    pub v2v_timeout_s: f64,
    /// Low-pass time constant of the radar acceleration estimate, s.
    pub estimator_time_constant_s: f64,
    /// Which broadcast acceleration is fed forward [default: desired].
    #[serde(default, skip_serializing_if = "V2vAccel::is_desired")]
    pub v2v_accel: V2vAccel,
}

impl DegradedCaccSpec {
    /// The law's Ploeg part.
    pub fn ploeg(&self) -> PloegSpec {
        PloegSpec {
            time_gap_s: self.time_gap_s,
            kp: self.kp,
            kd: self.kd,
            standstill_gap_m: self.standstill_gap_m,
            v2v_accel: self.v2v_accel,
        }
    }
}

impl Law for DegradedCaccSpec {
    fn v2v_use(&self) -> V2vUse {
        V2vUse::Predecessor
    }

    /// Ploeg's bounds, and a timeout of at least one control period.
    fn validate(&self, at: &LawContext) -> Result<(), Refused> {
        self.ploeg().validate(at)?;
        let (timeout_s, dt) = (self.v2v_timeout_s, at.control_period_s);
        at.at(
            "estimator_time_constant_s",
            non_negative(self.estimator_time_constant_s),
        )?;
        at.at("v2v_timeout_s", positive(timeout_s))?;
        if (timeout_s / dt).round() < 1.0 {
            at.refuse(
                "v2v_timeout_s",
                format!("must be at least one control period ({dt} s), got {timeout_s}"),
            )?;
        }
        Ok(())
    }

    fn controller(&self, car: &OnCar) -> Option<AnyController> {
        let params = DegradedCaccParams {
            ploeg: self.ploeg().params(),
            v2v_timeout_steps: (self.v2v_timeout_s / car.control_period_s).round() as u64,
            estimator_time_constant_s: self.estimator_time_constant_s,
        };
        let law = UpperLaw::DegradedCacc(DegradedCacc::new(params));
        Some(above_force_step(law, car, self.v2v_accel))
    }
}
