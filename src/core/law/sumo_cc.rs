//! SUMO's own CC car-following model as a scenario names it (`kind = "sumo_cc"`): Plexe's ACC,
//! PATH CACC or Ploeg, driving the vehicle inside SUMO. No controller on board.

use serde::{Deserialize, Serialize};

use super::interface::{Law, LawContext, OnCar, Refused};
use crate::bounds::positive;
use crate::controller::AnyController;
use crate::message::{V2vAccel, V2vUse};

/// Which of SUMO's CC controllers a `sumo_cc` law selects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CcModel {
    Acc,
    PathCacc,
    Ploeg,
}

/// A `sumo_cc` table: the model and exactly the gains it takes.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SumoCcSpec {
    pub model: CcModel,
    pub time_gap_s: Option<f64>,
    pub lambda_per_s: Option<f64>,
    pub c1: Option<f64>,
    pub xi: Option<f64>,
    pub omega_n_rad_per_s: Option<f64>,
    pub kp: Option<f64>,
    pub kd: Option<f64>,
    /// `ccca`: 1 for desired, 0 for measured (PATH CACC and Ploeg).
    #[serde(default, skip_serializing_if = "V2vAccel::is_desired")]
    pub v2v_accel: V2vAccel,
}

impl Law for SumoCcSpec {
    fn v2v_use(&self) -> V2vUse {
        match self.model {
            CcModel::Acc => V2vUse::None,
            CcModel::Ploeg => V2vUse::Predecessor,
            CcModel::PathCacc => V2vUse::PredecessorAndLeader,
        }
    }

    /// Exactly the keys its model takes, each positive.
    fn validate(&self, at: &LawContext) -> Result<(), Refused> {
        let model = self.model;
        if model == CcModel::Acc && !self.v2v_accel.is_desired() {
            at.refuse(
                "v2v_accel",
                "unknown for model Acc: SUMO's ACC reads no V2V acceleration",
            )?;
        }
        let all = [
            ("time_gap_s", self.time_gap_s),
            ("lambda_per_s", self.lambda_per_s),
            ("c1", self.c1),
            ("xi", self.xi),
            ("omega_n_rad_per_s", self.omega_n_rad_per_s),
            ("kp", self.kp),
            ("kd", self.kd),
        ];
        let wanted: &[&str] = match model {
            CcModel::Acc => &["time_gap_s", "lambda_per_s"],
            CcModel::PathCacc => &["c1", "xi", "omega_n_rad_per_s"],
            CcModel::Ploeg => &["time_gap_s", "kp", "kd"],
        };
        for (k, v) in all {
            match (wanted.contains(&k), v) {
                (true, None) => at.refuse(k, format!("missing: model {model:?} needs it"))?,
                (false, Some(_)) => at.refuse(
                    k,
                    format!(
                        "unknown for model {model:?}: it takes {}",
                        wanted.join(", ")
                    ),
                )?,
                (true, Some(x)) => at.at(k, positive(x))?,
                (false, None) => {}
            }
        }
        Ok(())
    }

    fn controller(&self, _car: &OnCar) -> Option<AnyController> {
        None
    }
}
