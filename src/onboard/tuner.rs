//! A follower's gain edits on board: its law's parameters as they stand after the edits so far,
//! each new edit checked against the law's own bounds (`scenario::tuning::check_edit`) and the
//! law rebuilt with it on the follower's car.

use std::path::PathBuf;

use super::law::on_car;
use crate::core::law::{LawContext, OnCar};
use crate::core::{AnyController, Gain, LawSpec};
use crate::scenario::tuning::{check_edit, edit_context};
use crate::scenario::Scenario;

/// Follower i's law as it stands after the edits so far, and the check every new edit passes.
#[derive(Clone, Debug)]
pub struct Tuner {
    /// The scenario file, named by a refusal.
    path: PathBuf,
    follower: usize,
    law: LawSpec,
    /// What the law's bounds are checked against.
    bounds: LawContext,
    car: OnCar,
}

impl Tuner {
    /// Follower `follower` (1-based) of `scenario`, with its law as built.
    pub fn new(scenario: &Scenario, follower: usize) -> Self {
        Self {
            path: scenario.path.clone(),
            follower,
            law: scenario.followers[follower - 1].law,
            bounds: edit_context(scenario, follower),
            car: on_car(scenario, follower),
        }
    }

    /// The live gains and their values now.
    pub fn gains(&self) -> Vec<(Gain, f64)> {
        self.law.tunable_gains()
    }

    /// The law with `gain` at `value`, if its bounds pass it: Err names the bound it breaks.
    pub fn check(&self, gain: Gain, value: f64) -> Result<LawSpec, String> {
        let at = &self.bounds;
        check_edit(&self.path, at, self.follower, &self.law, gain, value)
    }

    /// Takes `gain` = `value` if its bounds pass it, and returns the law rebuilt with it.
    pub fn retune(&mut self, gain: Gain, value: f64) -> Result<AnyController, String> {
        let edited = self.check(gain, value)?;
        let built = edited
            .law()
            .controller(&self.car)
            .ok_or_else(|| format!("follower {}'s law runs inside the world", self.follower))?;
        self.law = edited;
        Ok(built)
    }

    /// Takes `gain` = `value` if its bounds pass it, without building the law.
    pub fn follow(&mut self, gain: Gain, value: f64) -> Result<(), String> {
        self.law = self.check(gain, value)?;
        Ok(())
    }
}
