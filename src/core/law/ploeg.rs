//! Ploeg's CACC as a scenario names it (`kind = "ploeg"`): a time gap, the predecessor's
//! broadcast acceleration.

use serde::{Deserialize, Serialize};

use super::interface::{above_force_step, default_standstill_m, Law, LawContext, OnCar, Refused};
use crate::controller::AnyController;
use crate::message::{V2vAccel, V2vUse};
use crate::ploeg::{Ploeg, PloegParams};
use crate::upper_level::UpperLaw;

/// Ploeg's table: the gains of `PloegParams` and the acceleration fed forward.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PloegSpec {
    pub time_gap_s: f64,
    pub kp: f64,
    pub kd: f64,
    #[serde(default = "default_standstill_m")]
    pub standstill_gap_m: f64,
    /// Which broadcast acceleration is fed forward [default: desired].
    #[serde(default, skip_serializing_if = "V2vAccel::is_desired")]
    pub v2v_accel: V2vAccel,
}

impl PloegSpec {
    /// The core's gains.
    pub fn params(&self) -> PloegParams {
        PloegParams {
            time_gap_s: self.time_gap_s,
            kp: self.kp,
            kd: self.kd,
            standstill_gap_m: self.standstill_gap_m,
        }
    }
}

impl Law for PloegSpec {
    fn v2v_use(&self) -> V2vUse {
        V2vUse::Predecessor
    }

    fn validate(&self, at: &LawContext) -> Result<(), Refused> {
        at.own(self.params().validate())
    }

    fn controller(&self, car: &OnCar) -> Option<AnyController> {
        let law = UpperLaw::Ploeg(Ploeg::new(self.params()));
        Some(above_force_step(law, car, self.v2v_accel))
    }
}
