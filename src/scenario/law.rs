//! What a law section means beside its gains: its kind, the broadcasts it reads, its live gains,
//! and its parameters for the core (`LawParams`).

use crate::core::acc::AccParams;
use crate::core::anti_windup::ForceLimits;
use crate::core::controller::LawKind;
use crate::core::degraded_cacc::DegradedCaccParams;
use crate::core::dsc::DscGains;
use crate::core::eso::EsoGains;
use crate::core::et_eso_dsc::ActuatorModel;
use crate::core::linear::LinearGains;
use crate::core::path_cacc::PathCaccParams;
use crate::core::ploeg::PloegParams;
use crate::core::{Gain, LawParams, UpperParams, V2vUse};
use crate::scenario::file::{self, CcModel, ControllerSection, ScenarioFile, V2vAccel};

/// The core's parameters of `law` for a follower of mass `car_mass_kg` keeping `desired_gap_m` at
/// control period `t`, s; None for a law that runs inside the world (sumo_cc).
pub fn params(
    law: &ControllerSection,
    car_mass_kg: f64,
    desired_gap_m: f64,
    t: f64,
) -> Option<LawParams> {
    let upper = |params| LawParams::Accel {
        law: params,
        v2v_accel: v2v_accel(law),
    };
    Some(match *law {
        ControllerSection::EtEsoDsc {
            k1,
            k2,
            k3,
            kappa1,
            kappa2,
            l,
            b_hat,
            h1,
            h2,
            trigger_threshold_n,
            discretisation,
            actuator,
        } => LawParams::EtEsoDsc {
            eso: EsoGains {
                l,
                b_hat,
                m_threshold: trigger_threshold_n,
                t,
                discretisation,
            },
            dsc: DscGains {
                k1,
                k2,
                k3,
                kappa1,
                kappa2,
                h1,
                h2,
                b_hat,
                t,
                discretisation,
            },
            actuator: actuator
                .map_or_else(ActuatorModel::default, |a| law_actuator(&a, car_mass_kg, t)),
        },
        ControllerSection::Linear { kp, kv, ka, kd } => {
            LawParams::Linear(LinearGains { kp, kv, ka, kd })
        }
        ControllerSection::Acc {
            time_gap_s,
            lambda_per_s,
            standstill_gap_m,
        } => upper(UpperParams::Acc(AccParams {
            time_gap_s,
            lambda_per_s,
            standstill_gap_m,
        })),
        ControllerSection::PathCacc {
            c1,
            xi,
            omega_n_rad_per_s,
            ..
        } => upper(UpperParams::PathCacc(PathCaccParams {
            c1,
            xi,
            omega_n_rad_per_s,
            desired_gap_m,
        })),
        ControllerSection::Ploeg { .. } => {
            upper(UpperParams::Ploeg(ploeg_params(law).expect("a Ploeg law")))
        }
        ControllerSection::DegradedCacc {
            v2v_timeout_s,
            estimator_time_constant_s,
            ..
        } => upper(UpperParams::DegradedCacc(DegradedCaccParams {
            ploeg: ploeg_params(law).expect("a Ploeg law"),
            v2v_timeout_steps: (v2v_timeout_s / t).round() as u64,
            estimator_time_constant_s,
        })),
        ControllerSection::SumoCc { .. } => return None,
    })
}

/// The law's actuator model from a validated `[controller.actuator]`, per-car limits on a car of
/// mass `car_mass_kg`.
fn law_actuator(a: &file::LawActuatorSection, car_mass_kg: f64, period_s: f64) -> ActuatorModel {
    let per_car = a
        .max_traction_accel_mps2
        .zip(a.max_braking_accel_mps2)
        .map(|(t, b)| (t * car_mass_kg, b * car_mass_kg));
    ActuatorModel {
        limits: a
            .max_traction_n
            .zip(a.max_braking_n)
            .or(per_car)
            .map(|(t, b)| ForceLimits {
                max_traction_n: t,
                max_braking_n: b,
            }),
        delay_periods: (a.input_delay_s / period_s).round() as usize,
        predictor: a.predictor,
    }
}

/// The kind of a law section.
pub fn law_kind(law: &ControllerSection) -> LawKind {
    match law {
        ControllerSection::EtEsoDsc { .. } => LawKind::EtEsoDsc,
        ControllerSection::Linear { .. } => LawKind::Linear,
        ControllerSection::Acc { .. } => LawKind::Acc,
        ControllerSection::PathCacc { .. } => LawKind::PathCacc,
        ControllerSection::Ploeg { .. } => LawKind::Ploeg,
        ControllerSection::DegradedCacc { .. } => LawKind::DegradedCacc,
        ControllerSection::SumoCc { .. } => LawKind::SumoCc,
    }
}

/// Which broadcasts a law section reads.
pub fn v2v_use(law: &ControllerSection) -> V2vUse {
    match law {
        ControllerSection::EtEsoDsc { .. } | ControllerSection::Acc { .. } => V2vUse::None,
        ControllerSection::Linear { .. }
        | ControllerSection::Ploeg { .. }
        | ControllerSection::DegradedCacc { .. } => V2vUse::Predecessor,
        ControllerSection::PathCacc { .. } => V2vUse::PredecessorAndLeader,
        ControllerSection::SumoCc { model, .. } => match model {
            CcModel::Acc => V2vUse::None,
            CcModel::Ploeg => V2vUse::Predecessor,
            CcModel::PathCacc => V2vUse::PredecessorAndLeader,
        },
    }
}

/// Which broadcast acceleration a law section feeds forward (`desired` for laws without the key).
pub fn v2v_accel(law: &ControllerSection) -> V2vAccel {
    match *law {
        ControllerSection::PathCacc { v2v_accel, .. }
        | ControllerSection::Ploeg { v2v_accel, .. }
        | ControllerSection::DegradedCacc { v2v_accel, .. }
        | ControllerSection::SumoCc { v2v_accel, .. } => v2v_accel,
        _ => V2vAccel::Desired,
    }
}

/// The Ploeg gains of a Ploeg or degraded-CACC law.
pub fn ploeg_params(law: &ControllerSection) -> Option<PloegParams> {
    match *law {
        ControllerSection::Ploeg {
            time_gap_s,
            kp,
            kd,
            standstill_gap_m,
            ..
        }
        | ControllerSection::DegradedCacc {
            time_gap_s,
            kp,
            kd,
            standstill_gap_m,
            ..
        } => Some(PloegParams {
            time_gap_s,
            kp,
            kd,
            standstill_gap_m,
        }),
        _ => None,
    }
}

/// Follower i's law (1-based): its override, or the default.
pub fn law_of(file: &ScenarioFile, i: usize) -> ControllerSection {
    file.controller_override
        .iter()
        .rev()
        .find(|o| o.followers.contains(&i))
        .map_or(file.controller, |o| o.law)
}

/// The table follower `follower`'s law comes from (1-based), as the validator names it:
/// `controller_override[k].law` or `controller`.
pub fn law_table(f: &ScenarioFile, follower: usize) -> String {
    match f
        .controller_override
        .iter()
        .rposition(|o| o.followers.contains(&follower))
    {
        Some(k) => format!("controller_override[{}].law", k + 1),
        None => "controller".into(),
    }
}

impl ControllerSection {
    /// The gains that can change live, with their values; empty for laws that cannot be retuned.
    pub fn tunable_gains(&self) -> Vec<(Gain, f64)> {
        match *self {
            ControllerSection::EtEsoDsc {
                k1,
                k2,
                k3,
                kappa1,
                kappa2,
                l,
                b_hat,
                h1,
                h2,
                trigger_threshold_n,
                ..
            } => vec![
                (Gain::K1, k1),
                (Gain::K2, k2),
                (Gain::K3, k3),
                (Gain::Kappa1, kappa1),
                (Gain::Kappa2, kappa2),
                (Gain::L, l),
                (Gain::BHat, b_hat),
                (Gain::H1, h1),
                (Gain::H2, h2),
                (Gain::TriggerThresholdN, trigger_threshold_n),
            ],
            ControllerSection::Linear { kp, kv, ka, kd } => vec![
                (Gain::Kp, kp),
                (Gain::Kv, kv),
                (Gain::Ka, ka),
                (Gain::Kd, kd),
            ],
            _ => Vec::new(),
        }
    }

    /// The same law with `gain` set to `value`; None when the law has no such live gain.
    pub fn with_gain(&self, gain: Gain, value: f64) -> Option<Self> {
        let mut law = *self;
        let slot = match (&mut law, gain) {
            (ControllerSection::EtEsoDsc { k1, .. }, Gain::K1) => k1,
            (ControllerSection::EtEsoDsc { k2, .. }, Gain::K2) => k2,
            (ControllerSection::EtEsoDsc { k3, .. }, Gain::K3) => k3,
            (ControllerSection::EtEsoDsc { kappa1, .. }, Gain::Kappa1) => kappa1,
            (ControllerSection::EtEsoDsc { kappa2, .. }, Gain::Kappa2) => kappa2,
            (ControllerSection::EtEsoDsc { l, .. }, Gain::L) => l,
            (ControllerSection::EtEsoDsc { b_hat, .. }, Gain::BHat) => b_hat,
            (ControllerSection::EtEsoDsc { h1, .. }, Gain::H1) => h1,
            (ControllerSection::EtEsoDsc { h2, .. }, Gain::H2) => h2,
            (
                ControllerSection::EtEsoDsc {
                    trigger_threshold_n,
                    ..
                },
                Gain::TriggerThresholdN,
            ) => trigger_threshold_n,
            (ControllerSection::Linear { kp, .. }, Gain::Kp) => kp,
            (ControllerSection::Linear { kv, .. }, Gain::Kv) => kv,
            (ControllerSection::Linear { ka, .. }, Gain::Ka) => ka,
            (ControllerSection::Linear { kd, .. }, Gain::Kd) => kd,
            _ => return None,
        };
        *slot = value;
        Some(law)
    }
}
