//! Rajamani's ACC as a scenario names it (`kind = "acc"`): on-board sensors only.

use super::interface::{above_force_step, Law, LawContext, OnCar, Refused};
use crate::acc::{Acc, AccParams};
use crate::controller::AnyController;
use crate::message::{V2vAccel, V2vUse};
use crate::upper_level::UpperLaw;

impl Law for AccParams {
    fn v2v_use(&self) -> V2vUse {
        V2vUse::None
    }

    fn validate(&self, at: &LawContext) -> Result<(), Refused> {
        at.own(AccParams::validate(self))
    }

    fn controller(&self, car: &OnCar) -> Option<AnyController> {
        let law = UpperLaw::Acc(Acc::new(*self));
        Some(above_force_step(law, car, V2vAccel::Desired))
    }
}
