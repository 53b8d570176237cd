//! A follower's gain edits on board: its law as it stands after the edits so far, each new edit
//! checked by the scenario's validator (`scenario::tuning::check_edit`) and the law rebuilt with it.

use std::sync::Arc;

use super::law;
use crate::core::{AnyController, Gain};
use crate::scenario::tuning::check_edit;
use crate::scenario::{ControllerSection, Scenario};

/// Follower i's law as it stands after the edits so far, and the check every new edit passes.
#[derive(Clone, Debug)]
pub struct Tuner {
    scenario: Arc<Scenario>,
    follower: usize,
    law: ControllerSection,
}

impl Tuner {
    /// Follower `follower` (1-based) of `scenario`, with its law as built.
    pub fn new(scenario: Arc<Scenario>, follower: usize) -> Self {
        let law = scenario.followers[follower - 1].law;
        Self {
            scenario,
            follower,
            law,
        }
    }

    /// The live gains and their values now.
    pub fn gains(&self) -> Vec<(Gain, f64)> {
        self.law.tunable_gains()
    }

    /// The law with `gain` at `value`, if the validator passes it: Err names the bound it breaks.
    pub fn check(&self, gain: Gain, value: f64) -> Result<ControllerSection, String> {
        check_edit(&self.scenario, self.follower, &self.law, gain, value)
    }

    /// Takes `gain` = `value` if the validator passes it, and returns the law rebuilt with it.
    pub fn retune(&mut self, gain: Gain, value: f64) -> Result<AnyController, String> {
        let edited = self.check(gain, value)?;
        let built = law::build(&self.scenario, self.follower, &edited)
            .ok_or_else(|| format!("follower {}'s law runs inside the world", self.follower))?;
        self.law = edited;
        Ok(built)
    }

    /// Takes `gain` = `value` if the validator passes it, without building the law.
    pub fn follow(&mut self, gain: Gain, value: f64) -> Result<(), String> {
        self.law = self.check(gain, value)?;
        Ok(())
    }
}
