//! One interface for every controller: a measurement and the V2V data it holds in, a command out,
//! stepped at period T.

use super::anti_windup::ForceLimits;
use super::et_eso_dsc::EtEsoDsc;
use super::linear::Linear;
use super::lower_level::NominalVehicle;
use super::message::{Command, Inbox, Measurement, V2vUse};
use super::spacing::SpacingPolicy;
use super::upper_level::{AccelLaw, UpperLaw};

/// A discrete-time follower controller; its command is held between steps.
pub trait Controller {
    /// One control period: the step-k measurement and the broadcasts held at step k to the step-k command.
    fn step(&mut self, measurement: &Measurement, inbox: &Inbox) -> Command;
    /// Which broadcasts the law reads beside the on-board measurement.
    fn v2v_use(&self) -> V2vUse;
    /// Number of event-triggered observer updates so far (0 for laws without one).
    fn triggers(&self) -> u64;
}

impl AnyController {
    /// The law's spacing policy.
    pub fn spacing(&self) -> SpacingPolicy {
        match self {
            AnyController::EtEsoDsc(c) => SpacingPolicy::ConstantSpacing {
                desired_gap_m: c.desired_gap_m,
            },
            AnyController::Linear(c) => SpacingPolicy::ConstantSpacing {
                desired_gap_m: c.desired_gap_m,
            },
            AnyController::Accel(c) => c.law.spacing(),
        }
    }

    /// Before the first step of a law that takes over a car already moving (a joiner): the
    /// ESO starts with q_hat = 0 at measured acceleration `accel_mps2` (s = -l a, eq. ESO; at
    /// t = 0 the paper's s(0) = 0 is that for a(0) = 0). The other laws start from rest as at t = 0.
    pub fn take_over(&mut self, accel_mps2: f64) {
        if let AnyController::EtEsoDsc(c) = self {
            c.eso.s = -c.eso.gains.l * accel_mps2;
        }
    }

    /// Takes the gains of `tuned` (the same law, built with the new gains) and keeps this
    /// controller's state. False when the laws differ or the law cannot be retuned live.
    pub fn retune(&mut self, tuned: &AnyController) -> bool {
        match (self, tuned) {
            (AnyController::EtEsoDsc(c), AnyController::EtEsoDsc(t)) => {
                // eq. ESO, ET1-ET2 and eq. alpha_1i, alpha_2i, u_i: new gains, the states carried on.
                c.eso.set_gains(t.eso.gains);
                c.dsc.set_gains(t.dsc.gains);
                true
            }
            (AnyController::Linear(c), AnyController::Linear(t)) => {
                c.gains = t.gains;
                true
            }
            // Laws that differ, or a law without live gains.
            (
                AnyController::EtEsoDsc(_) | AnyController::Linear(_) | AnyController::Accel(_),
                _,
            ) => false,
        }
    }
}

/// The controllers a scenario can name, dispatched without allocation.
#[derive(Clone, Debug, PartialEq)]
pub enum AnyController {
    EtEsoDsc(EtEsoDsc),
    Linear(Linear),
    /// A desired-acceleration law (ACC, PATH CACC, Ploeg) above the lower-level force step.
    Accel(AccelLaw<UpperLaw>),
}

impl AnyController {
    /// One control period under the safety supervisor's force ceiling `ceiling_n`, N, which the
    /// law's state takes in: the ET-ESO's observer and anti-windup are fed the supervised force
    /// and Ploeg's integrator carries the supervised acceleration (`nominal` converts it). With
    /// None, `step`.
    pub fn step_within(
        &mut self,
        m: &Measurement,
        inbox: &Inbox,
        ceiling_n: Option<f64>,
        nominal: &NominalVehicle,
    ) -> Command {
        if let AnyController::EtEsoDsc(c) = self {
            return c.step_within(m, ceiling_n);
        }
        let command = self.step(m, inbox);
        match ceiling_n.filter(|&c| c < command.force_n) {
            Some(c) => {
                let a = nominal.accel_equivalent_mps2(c, m.speed_mps);
                if let AnyController::Accel(l) = self {
                    l.law.carry_accel(a);
                }
                command.supervised(c, a)
            }
            None => command,
        }
    }

    /// The law's own bounds on its force, if it limits it.
    pub fn force_limits(&self) -> Option<ForceLimits> {
        match self {
            AnyController::EtEsoDsc(c) => c.limits,
            AnyController::Linear(_) | AnyController::Accel(_) => None,
        }
    }
}

impl Controller for AnyController {
    fn step(&mut self, measurement: &Measurement, inbox: &Inbox) -> Command {
        match self {
            AnyController::EtEsoDsc(c) => c.step(measurement),
            AnyController::Linear(c) => c.step(measurement, inbox),
            AnyController::Accel(c) => c.step(measurement, inbox),
        }
    }

    fn v2v_use(&self) -> V2vUse {
        match self {
            AnyController::EtEsoDsc(_) => V2vUse::None,
            AnyController::Linear(_) => V2vUse::Predecessor,
            AnyController::Accel(c) => c.law.v2v_use(),
        }
    }

    fn triggers(&self) -> u64 {
        match self {
            AnyController::EtEsoDsc(c) => c.eso.triggers,
            AnyController::Linear(_) | AnyController::Accel(_) => 0,
        }
    }
}
