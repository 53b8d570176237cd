//! PATH's CACC as a scenario names it (`kind = "path_cacc"`): constant spacing, the
//! predecessor's and the leader's broadcasts.

use serde::{Deserialize, Serialize};

use super::interface::{above_force_step, Law, LawContext, OnCar, Refused};
use crate::controller::AnyController;
use crate::message::{V2vAccel, V2vUse};
use crate::path_cacc::{PathCacc, PathCaccParams};
use crate::upper_level::UpperLaw;

/// PATH CACC's table: its gains; the gap it keeps is the platoon's.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PathCaccSpec {
    pub c1: f64,
    pub xi: f64,
    pub omega_n_rad_per_s: f64,
    /// Which broadcast acceleration is fed forward [default: desired].
    #[serde(default, skip_serializing_if = "V2vAccel::is_desired")]
    pub v2v_accel: V2vAccel,
}

impl PathCaccSpec {
    /// The core's parameters keeping `desired_gap_m`.
    pub fn params(&self, desired_gap_m: f64) -> PathCaccParams {
        PathCaccParams {
            c1: self.c1,
            xi: self.xi,
            omega_n_rad_per_s: self.omega_n_rad_per_s,
            desired_gap_m,
        }
    }
}

impl Law for PathCaccSpec {
    fn v2v_use(&self) -> V2vUse {
        V2vUse::PredecessorAndLeader
    }

    fn validate(&self, at: &LawContext) -> Result<(), Refused> {
        at.own(self.params(at.desired_gap_m).validate())
    }

    fn controller(&self, car: &OnCar) -> Option<AnyController> {
        let law = UpperLaw::PathCacc(PathCacc::new(self.params(car.desired_gap_m)));
        Some(above_force_step(law, car, self.v2v_accel))
    }
}
