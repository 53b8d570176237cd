//! One interface for every controller: a measurement in, a command out, stepped at period T.

use super::et_eso_dsc::EtEsoDsc;
use super::linear::Linear;
use super::message::{Command, Measurement, V2v};

/// A discrete-time follower controller; its command is held between steps.
pub trait Controller {
    /// One control period: the step-k measurement (and V2V data, if the law uses it) to the step-k command.
    fn step(&mut self, measurement: &Measurement, v2v: Option<&V2v>) -> Command;
    /// Whether the law needs communicated data (V2V) beside the on-board measurement.
    fn needs_v2v(&self) -> bool;
    /// Number of event-triggered observer updates so far (0 for laws without one).
    fn triggers(&self) -> u64;
}

/// The controllers a scenario can name, dispatched without allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnyController {
    EtEsoDsc(EtEsoDsc),
    Linear(Linear),
}

impl Controller for AnyController {
    fn step(&mut self, measurement: &Measurement, v2v: Option<&V2v>) -> Command {
        match self {
            AnyController::EtEsoDsc(c) => c.step(measurement),
            AnyController::Linear(c) => c.step(measurement, v2v),
        }
    }

    fn needs_v2v(&self) -> bool {
        matches!(self, AnyController::Linear(_))
    }

    fn triggers(&self) -> u64 {
        match self {
            AnyController::EtEsoDsc(c) => c.eso.triggers,
            AnyController::Linear(_) => 0,
        }
    }
}
