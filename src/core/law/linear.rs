//! The paper's linear comparison law as a scenario names it (`kind = "linear"`, eq. su_i).

use super::interface::{Law, LawContext, OnCar, Refused};
use crate::bounds::finite;
use crate::controller::AnyController;
use crate::linear::{Linear, LinearGains};
use crate::message::V2vUse;
use crate::tuning::Gain;

impl Law for LinearGains {
    fn v2v_use(&self) -> V2vUse {
        V2vUse::Predecessor
    }

    /// Any finite gains.
    fn validate(&self, at: &LawContext) -> Result<(), Refused> {
        for (k, x) in [
            ("kp", self.kp),
            ("kv", self.kv),
            ("ka", self.ka),
            ("kd", self.kd),
        ] {
            at.at(k, finite(x))?;
        }
        Ok(())
    }

    fn controller(&self, car: &OnCar) -> Option<AnyController> {
        let law = Linear::new(*self, car.desired_gap_m, car.nominal);
        Some(AnyController::Linear(law))
    }

    fn live_gains(&mut self) -> Vec<(Gain, &mut f64)> {
        vec![
            (Gain::Kp, &mut self.kp),
            (Gain::Kv, &mut self.kv),
            (Gain::Ka, &mut self.ka),
            (Gain::Kd, &mut self.kd),
        ]
    }
}
