//! Followers whose law runs inside the world: SUMO's own CC car-following model (Plexe's
//! controllers). What they are configured with and the V2V they are fed; no I/O here.

use crate::core::law::sumo_cc::{CcModel, SumoCcSpec};
use crate::core::lower_level::NominalVehicle;
use crate::core::{Command, Measurement, SpacingPolicy, V2vAccel, V2vUse};
use crate::core::{Law, LawSpec};
use crate::scenario::Scenario;

/// SUMO's hard-coded standstill gap of its ACC and Ploeg controllers, m.
pub const CC_STANDSTILL_M: f64 = 2.0;

/// One follower driven by SUMO's CC model.
#[derive(Clone, Debug, PartialEq)]
pub struct CcFollower {
    /// Follower number, 1..=N.
    pub follower: usize,
    pub model: CcModel,
    pub v2v: V2vUse,
    pub spacing: SpacingPolicy,
    /// The scenario table of its law, for error messages.
    pub key: String,
    /// Parameters for platoon_bridge.cc.configure, with the follower's engine lag.
    pub params: Vec<(&'static str, f64)>,
    /// Which fed acceleration the model reads (`ccca`).
    pub v2v_accel: V2vAccel,
}

impl CcFollower {
    /// The model's name in platoon_bridge.cc.
    pub fn law_name(&self) -> &'static str {
        match self.model {
            CcModel::Acc => "acc",
            CcModel::PathCacc => "path_cacc",
            CcModel::Ploeg => "ploeg",
        }
    }

    /// The command the CC model applied at a step, given its controller acceleration `u`; the
    /// force is what the nominal vehicle would need for it.
    pub fn command(&self, m: &Measurement, u: f64, nominal: &NominalVehicle) -> Command {
        Command::computed(
            m.seq,
            nominal.force_n(u, m.speed_mps),
            u,
            self.spacing.error_m(m.gap_m, m.speed_mps),
        )
    }
}

/// Every follower of the scenario whose law is sumo_cc.
pub fn cc_followers(s: &Scenario) -> Vec<CcFollower> {
    let mut out = Vec::new();
    for (i, f) in s.followers.iter().enumerate() {
        let LawSpec::SumoCc(
            cc @ SumoCcSpec {
                model,
                time_gap_s,
                lambda_per_s,
                c1,
                xi,
                omega_n_rad_per_s,
                kp,
                kd,
                v2v_accel,
            },
        ) = f.law
        else {
            continue;
        };
        let get = |x: Option<f64>| x.expect("validated: the model's keys are present");
        let desired_gap_m = f.spacing_m - s.vehicles.length_m;
        let (spacing, mut params) = match model {
            CcModel::Acc => (
                SpacingPolicy::ConstantTimeGap {
                    standstill_gap_m: CC_STANDSTILL_M,
                    time_gap_s: get(time_gap_s),
                },
                vec![
                    ("time_gap_s", get(time_gap_s)),
                    ("lambda_per_s", get(lambda_per_s)),
                ],
            ),
            CcModel::PathCacc => (
                SpacingPolicy::ConstantSpacing { desired_gap_m },
                vec![
                    ("c1", get(c1)),
                    ("xi", get(xi)),
                    ("omega_n_rad_per_s", get(omega_n_rad_per_s)),
                    ("desired_gap_m", desired_gap_m),
                ],
            ),
            CcModel::Ploeg => (
                SpacingPolicy::ConstantTimeGap {
                    standstill_gap_m: CC_STANDSTILL_M,
                    time_gap_s: get(time_gap_s),
                },
                vec![
                    ("time_gap_s", get(time_gap_s)),
                    ("kp", get(kp)),
                    ("kd", get(kd)),
                ],
            ),
        };
        params.push(("engine_tau_s", f.params.tau));
        out.push(CcFollower {
            follower: i + 1,
            model,
            v2v: cc.v2v_use(),
            spacing,
            key: s.law_key(i + 1),
            params,
            v2v_accel,
        });
    }
    out
}
