//! sumo-gui: how a `--gui` run looks (its options, handed to the SUMO world) and the replay of a
//! recorded trace in it (python_bridge/platoon_bridge/gui.py). Beside sumo/, the only module
//! that imports pyo3; it moves vehicles only in a replay, never in a run.

use std::path::PathBuf;

use anyhow::{anyhow, Context};
use pyo3::prelude::*;

use super::python::{bridge_error, import_bridge};
use crate::scenario::Scenario;

/// Simulated time between two colour updates of the platoon, s: cheap, and smooth to the eye.
pub const PAINT_PERIOD_S: f64 = 0.05;

/// How a sumo-gui run or replay paces itself and what it saves.
#[derive(Clone, Debug, PartialEq)]
pub struct GuiOptions {
    /// Simulated seconds per wall-clock second (1: real time; 0: as fast as SUMO goes).
    pub speed: f64,
    /// Where sumo-gui saves a screenshot, if anywhere.
    pub screenshot: Option<PathBuf>,
    /// The screenshot's simulated time, s; None: at the end.
    pub screenshot_time_s: Option<f64>,
}

impl GuiOptions {
    /// platoon_bridge.gui.GuiOptions as a tuple: (speed, screenshot or "", time or -1).
    pub(super) fn as_tuple(&self) -> (f64, String, f64) {
        (
            self.speed,
            self.screenshot
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            self.screenshot_time_s.unwrap_or(-1.0),
        )
    }
}

/// One recorded step's vehicles, leader first; `errors_m` has the followers' only.
#[derive(Clone, Debug, Default)]
pub struct FrameVehicles {
    pub route_m: Vec<f64>,
    pub speeds_mps: Vec<f64>,
    pub present: Vec<bool>,
    pub errors_m: Vec<Option<f64>>,
}

/// A recorded run in sumo-gui (platoon_bridge.gui.Replay): frames in, nothing controlled.
pub struct Replay {
    player: Py<PyAny>,
    closed: bool,
}

impl Replay {
    /// Opens `scenario`'s SUMO network in sumo-gui with a step of `step_s` and the platoon `ids`
    /// (leader first) to place.
    pub fn open(
        scenario: &Scenario,
        step_s: f64,
        options: &GuiOptions,
        ids: &[String],
    ) -> anyhow::Result<Self> {
        let sumo = scenario
            .sections
            .sumo
            .as_ref()
            .context("a replay needs the scenario's [sumo] section")?;
        let cfg = scenario.dir().join(&sumo.config);
        let player = Python::attach(|py| -> anyhow::Result<Py<PyAny>> {
            let module = import_bridge(py)?;
            let replay = module
                .getattr("gui")?
                .getattr("Replay")?
                .call1((
                    cfg.display().to_string(),
                    step_s,
                    sumo.extra_args.clone(),
                    options.as_tuple(),
                    &sumo.route,
                    &sumo.vehicle_type,
                    sumo.lane,
                    ids.to_vec(),
                ))
                .map_err(|e| bridge_error(py, e, &scenario.path, "sumo"))?;
            Ok(replay.unbind())
        })?;
        Ok(Self {
            player,
            closed: false,
        })
    }

    /// Shows one recorded step: each vehicle's distance along the route (front bumper), speed
    /// and presence, and each follower's spacing error (none recorded: not a member).
    pub fn frame(&mut self, time_s: f64, vehicles: &FrameVehicles) -> anyhow::Result<()> {
        let v = vehicles;
        let args = (time_s, &v.route_m, &v.speeds_mps, &v.present, &v.errors_m);
        Python::attach(|py| {
            self.player
                .bind(py)
                .call_method1("frame", args)
                .map(|_| ())
                .map_err(|e| anyhow!("sumo-gui replay at {time_s} s: {e}"))
        })
    }

    /// Takes the end screenshot (if asked for) and closes sumo-gui.
    pub fn close(&mut self) -> anyhow::Result<()> {
        if std::mem::replace(&mut self.closed, true) {
            return Ok(());
        }
        Python::attach(|py| {
            self.player
                .bind(py)
                .call_method0("close")
                .map(|_| ())
                .map_err(|e| anyhow!("closing sumo-gui: {e}"))
        })
    }
}

impl Drop for Replay {
    fn drop(&mut self) {
        let _ = self.close();
    }
}
