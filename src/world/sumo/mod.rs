//! The SUMO world: libsumo embedded through PyO3 (python_bridge/platoon_bridge). SUMO owns the
//! road, the gaps and the other traffic; the followers' (and a virtual leader's) speeds come from
//! the Rust plants, integrated under each command and pushed with setSpeed.
//!
//! By concern: open.rs (SUMO started, checked against the scenarios, the platoons put in),
//! step.rs (the plants under the commands, one SUMO step, the CC followers' commands), read.rs
//! (the bridge's rows and events as each platoon's observation), manoeuvres.rs (what the
//! manoeuvres see, and their actions carried out), act.rs (the actions as platoon_bridge's
//! classes), platoon.rs (one platoon of the network), shapes.rs (what the bridge returns).
//! With python.rs (the embedded bridge) and sumo_gui.rs (sumo-gui's options and replays), the
//! only modules that import pyo3.

mod act;
mod manoeuvres;
mod open;
mod platoon;
mod read;
mod shapes;
mod step;

use std::collections::HashMap;

use anyhow::{anyhow, Context};
use pyo3::prelude::*;

use super::{Observation, World};
use crate::core::Command;
use act::ActionClasses;
use platoon::SumoPlatoon;
use shapes::StepResult;

pub use act::ACTION_KINDS;

/// The platoons in one SUMO network.
pub struct SumoWorld {
    bridge: Py<PyAny>,
    /// platoon_bridge.actions' classes, for the manoeuvres' actions.
    actions: ActionClasses,
    platoons: Vec<SumoPlatoon>,
    /// Platoon p's last sample at index p.
    obs: Vec<Observation>,
    /// Every platoon's ids whose speed Rust sets, platoon by platoon, and the speed each is set
    /// to before the next step (None: it is not in the network, or SUMO's driver has it).
    driven: Vec<String>,
    driven_speeds: Vec<Option<f64>>,
    /// Which platoon, and which of its vehicles, a SUMO id is.
    owner: HashMap<String, (usize, u32)>,
    control_period_s: f64,
    step: u64,
    /// CC followers configured so far (SUMO reports their accelerations in this order).
    cc_count: usize,
    /// What the last `apply` stepped to, for the next `observe`.
    pending: Option<StepResult>,
    /// Why the last `apply` could not step, for the next `observe`.
    aborted: Option<String>,
    closed: bool,
    /// Wall time spent in calls into Python (PyO3 crossing, bridge code and libsumo), s.
    python_s: f64,
    /// In sumo-gui: the platoons are coloured by spacing error every this many steps.
    paint_every: Option<u64>,
}

/// Where a SUMO run's time went, for the benchmark.
#[derive(Clone, Copy, Debug, Default)]
pub struct TimeSplit {
    /// Inside libsumo calls (setSpeed, simulationStep, subscription results), s.
    pub libsumo_s: f64,
    /// In calls into Python minus libsumo: PyO3 conversion and the bridge's Python glue, s.
    pub pyo3_and_glue_s: f64,
}

impl SumoWorld {
    fn time(&self) -> f64 {
        self.step as f64 * self.control_period_s
    }

    /// Time spent in libsumo and in crossing into Python so far.
    pub fn time_split(&self) -> anyhow::Result<TimeSplit> {
        let libsumo_s: f64 =
            Python::attach(|py| self.bridge.bind(py).getattr("libsumo_s")?.extract())?;
        Ok(TimeSplit {
            libsumo_s,
            pyo3_and_glue_s: self.python_s - libsumo_s,
        })
    }

    /// Bridge `method` on `args`, which returns a step's result.
    fn call<A: for<'py> pyo3::call::PyCallArgs<'py>>(
        &mut self,
        method: &str,
        args: A,
    ) -> anyhow::Result<StepResult> {
        let start = std::time::Instant::now();
        let out = Python::attach(|py| -> anyhow::Result<StepResult> {
            let out = self
                .bridge
                .bind(py)
                .call_method1(method, args)
                .with_context(|| format!("SUMO bridge {method}"))?;
            out.extract()
                .map_err(|e| anyhow!("SUMO bridge {method} returned an unexpected shape: {e}"))
        });
        self.python_s += start.elapsed().as_secs_f64();
        out
    }
}

impl World for SumoWorld {
    fn observe(&mut self) -> anyhow::Result<()> {
        if let Some(reason) = self.aborted.take() {
            self.abort(reason);
            return Ok(());
        }
        let out = match self.pending.take() {
            Some(out) => out,
            None if self.step == 0 && self.obs[0].truth.vehicles.is_empty() => {
                self.call("observe", ())?
            }
            None => return Ok(()),
        };
        self.fill(out)
    }

    fn observations(&self) -> &[Observation] {
        &self.obs
    }

    fn apply(&mut self, commands: &mut [Vec<Command>]) -> anyhow::Result<()> {
        self.step_with(commands)
    }

    fn backend(&self) -> &'static str {
        "sumo"
    }

    fn close(&mut self) {
        if !std::mem::replace(&mut self.closed, true) {
            Python::attach(|py| {
                let _ = self.bridge.bind(py).call_method0("close");
            });
        }
    }
}

impl Drop for SumoWorld {
    fn drop(&mut self) {
        self.close();
    }
}
