//! The paper's law as a scenario names it (`kind = "et_eso_dsc"`): the gains of eqs. ESO, ET1-ET2,
//! alpha_1i, alpha_2i and u_i, how they are discretised, and what the law knows of its actuator.

use serde::{Deserialize, Serialize};

use super::interface::{Law, LawContext, OnCar, Refused};
use crate::anti_windup::ForceLimits;
use crate::bounds::{non_negative, periods, positive, within_run};
use crate::controller::AnyController;
use crate::discretisation::Discretisation;
use crate::dsc::DscGains;
use crate::eso::EsoGains;
use crate::et_eso_dsc::{ActuatorModel, EtEsoDsc};
use crate::message::V2vUse;
use crate::tuning::Gain;

/// The paper's law's table, with the paper's symbols.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EtEsoDscSpec {
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    pub kappa1: f64,
    pub kappa2: f64,
    pub l: f64,
    pub b_hat: f64,
    pub h1: f64,
    pub h2: f64,
    /// M_i, N [default: 50].
    #[serde(default = "default_trigger_threshold")]
    pub trigger_threshold_n: f64,
    /// How the observer and the surface filters move over a control period.
    #[serde(default, skip_serializing_if = "is_default")]
    pub discretisation: Discretisation,
    /// `[controller.actuator]`: what the law knows of its car's actuator.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuator: Option<LawActuatorSpec>,
}

/// `[controller.actuator]`: the nominal car's limits and input delay, as the law on the car knows
/// them (the true car is `[actuator]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LawActuatorSpec {
    /// The law limits its force to [-max_braking_n, max_traction_n], with anti-windup.
    pub max_traction_n: Option<f64>,
    pub max_braking_n: Option<f64>,
    /// Or per car: these times each follower's mass, m/s^2 (not with the newton limits).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_traction_accel_mps2: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_braking_accel_mps2: Option<f64>,
    /// The observer is fed the command of this long ago, a whole number of control periods, s.
    #[serde(default)]
    pub input_delay_s: f64,
    /// The surface controller acts on the state predicted input_delay_s ahead.
    #[serde(default)]
    pub predictor: bool,
}

fn default_trigger_threshold() -> f64 {
    50.0
}

fn is_default<T: Default + PartialEq>(x: &T) -> bool {
    *x == T::default()
}

impl Law for EtEsoDscSpec {
    fn v2v_use(&self) -> V2vUse {
        V2vUse::None
    }

    /// Positive gains (M_i >= 0), a valid actuator model, and a control period fine enough for
    /// forward Euler of the stiff loop.
    fn validate(&self, at: &LawContext) -> Result<(), Refused> {
        let mut gains = *self;
        for (g, x) in gains.live_gains() {
            match g {
                Gain::TriggerThresholdN => at.at(g.as_str(), non_negative(*x))?,
                _ => at.at(g.as_str(), positive(*x))?,
            }
        }
        if let Some(a) = &self.actuator {
            a.validate(at)?;
        }
        self.check_period(at)
    }

    fn controller(&self, car: &OnCar) -> Option<AnyController> {
        let (eso, dsc) = self.gains(car.control_period_s);
        let actuator = self
            .actuator
            .map_or_else(ActuatorModel::default, |a| a.model(car));
        let law = EtEsoDsc::new(eso, dsc, car.desired_gap_m, car.nominal, actuator);
        Some(AnyController::EtEsoDsc(law))
    }

    fn live_gains(&mut self) -> Vec<(Gain, &mut f64)> {
        vec![
            (Gain::K1, &mut self.k1),
            (Gain::K2, &mut self.k2),
            (Gain::K3, &mut self.k3),
            (Gain::Kappa1, &mut self.kappa1),
            (Gain::Kappa2, &mut self.kappa2),
            (Gain::L, &mut self.l),
            (Gain::BHat, &mut self.b_hat),
            (Gain::H1, &mut self.h1),
            (Gain::H2, &mut self.h2),
            (Gain::TriggerThresholdN, &mut self.trigger_threshold_n),
        ]
    }

    fn input_delay_s(&self) -> f64 {
        self.actuator.map_or(0.0, |a| a.input_delay_s)
    }

    fn b_hat(&self) -> Option<f64> {
        Some(self.b_hat)
    }
}

impl EtEsoDscSpec {
    /// The observer's and the surface controller's gains at control period `t`, s.
    pub fn gains(&self, t: f64) -> (EsoGains, DscGains) {
        let eso = EsoGains {
            l: self.l,
            b_hat: self.b_hat,
            m_threshold: self.trigger_threshold_n,
            t,
            discretisation: self.discretisation,
        };
        let dsc = DscGains {
            k1: self.k1,
            k2: self.k2,
            k3: self.k3,
            kappa1: self.kappa1,
            kappa2: self.kappa2,
            h1: self.h1,
            h2: self.h2,
            b_hat: self.b_hat,
            t,
            discretisation: self.discretisation,
        };
        (eso, dsc)
    }

    /// Under forward Euler: l T b_max / b_hat < 2 (eq. ESO) and T / kappa < 2 (the surface
    /// filters); k3 T < 2 under either discretisation.
    fn check_period(&self, at: &LawContext) -> Result<(), Refused> {
        let (t, table, b_max) = (at.control_period_s, &at.table, at.max_input_gain);
        let (l, b_hat, k3) = (self.l, self.b_hat, self.k3);
        let coarse = |reason: String| Err(Refused::new("run.control_period_s", reason));
        let margin = l * t * b_max / b_hat;
        let euler = self.discretisation == Discretisation::ForwardEuler;
        if euler && margin >= 2.0 {
            coarse(format!(
                "too coarse for the ESO gains of {table}: l*T*b_max/b_hat = {margin:.3} must be < 2 \
                 (l = {l}, T = {t} s, b_max = {b_max:.3e}, b_hat = {b_hat}); use a smaller period \
                 or discretisation = \"zero_order_hold\""
            ))?;
        }
        for (k, kappa) in [("kappa1", self.kappa1), ("kappa2", self.kappa2)] {
            if euler && t / kappa >= 2.0 {
                coarse(format!(
                    "too coarse for {} = {kappa} s: T/kappa must be < 2 under forward Euler",
                    at.key(k)
                ))?;
            }
        }
        if k3 * t >= 2.0 {
            coarse(format!(
                "too coarse for {} = {k3}: k3*T must be < 2",
                at.key("k3")
            ))?;
        }
        Ok(())
    }
}

impl LawActuatorSpec {
    /// The law's actuator model on `car`: per-car limits times its mass.
    fn model(&self, car: &OnCar) -> ActuatorModel {
        let per_car = self
            .max_traction_accel_mps2
            .zip(self.max_braking_accel_mps2)
            .map(|(t, b)| (t * car.mass_kg, b * car.mass_kg));
        ActuatorModel {
            limits: self
                .max_traction_n
                .zip(self.max_braking_n)
                .or(per_car)
                .map(|(t, b)| ForceLimits {
                    max_traction_n: t,
                    max_braking_n: b,
                }),
            delay_periods: (self.input_delay_s / car.control_period_s).round() as usize,
            predictor: self.predictor,
        }
    }

    /// Both limits in newtons or both per car, each positive; then the delay.
    fn validate(&self, law: &LawContext) -> Result<(), Refused> {
        let at = LawContext {
            table: law.key("actuator"),
            ..law.clone()
        };
        let newtons = self.max_traction_n.is_some() || self.max_braking_n.is_some();
        let per_car = [
            ("max_traction_accel_mps2", self.max_traction_accel_mps2),
            ("max_braking_accel_mps2", self.max_braking_accel_mps2),
        ];
        if let Some((k, _)) = per_car.iter().find(|(_, x)| x.is_some()) {
            if newtons {
                at.refuse(
                    k,
                    "give the law's limits in newtons (max_traction_n, max_braking_n) or per car (max_traction_accel_mps2, max_braking_accel_mps2), not both",
                )?;
            }
            for (k, x) in per_car {
                match x {
                    Some(x) => at.at(k, positive(x))?,
                    None => at.refuse(
                        k,
                        "missing: the law limits its force only with both max_traction_accel_mps2 and max_braking_accel_mps2",
                    )?,
                }
            }
            return self.validate_delay(&at);
        }
        let both =
            "missing: the law limits its force only with both max_traction_n and max_braking_n";
        match (self.max_traction_n, self.max_braking_n) {
            (Some(traction), Some(braking)) => {
                at.at("max_traction_n", positive(traction))?;
                at.at("max_braking_n", positive(braking))?;
            }
            (None, None) => {}
            (Some(_), None) => at.refuse("max_braking_n", both)?,
            (None, Some(_)) => at.refuse("max_traction_n", both)?,
        }
        self.validate_delay(&at)
    }

    /// The delay: a whole number of periods within the run, and set when the law predicts.
    fn validate_delay(&self, at: &LawContext) -> Result<(), Refused> {
        let x = self.input_delay_s;
        let d = periods(x, at.control_period_s)
            .map_err(|reason| Refused::new(at.key("input_delay_s"), reason))?;
        at.at("input_delay_s", within_run(x, at.run_duration_s))?;
        if self.predictor && d == 0 {
            at.refuse(
                "predictor",
                "predicts the state input_delay_s ahead, but input_delay_s is 0: set a delay or drop the predictor",
            )?;
        }
        Ok(())
    }
}
