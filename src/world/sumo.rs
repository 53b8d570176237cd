//! The SUMO world: libsumo embedded through PyO3 (python_bridge/platoon_bridge). SUMO owns the
//! road, the gaps and the other traffic; the followers' (and a virtual leader's) speeds come from
//! the Rust plants, integrated under each command and pushed with setSpeed.
//! The only module that imports pyo3.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::plants::Plants;
use super::{Observation, VehicleTruth, World, WorldEvent};
use crate::core::{Measurement, V2v};
use crate::error::InputError;
use crate::scenario::file::AccelSensor;
use crate::scenario::{LeaderSpec, Scenario};

/// One watched vehicle's row from `Bridge.step`/`Bridge.observe` (see the package docstring).
type Row = (bool, f64, f64, f64, String, f64, f64, f64, String, f64);
type Events = (
    Vec<(String, String, String)>,
    Vec<String>,
    Vec<String>,
    Vec<String>,
);

/// Where the Python side lives: PLATOON_HOME, or the source tree this binary was built from.
pub fn project_root() -> PathBuf {
    std::env::var_os("PLATOON_HOME")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")))
}

const FIX: &str = "run `make venv` in the repository (it creates .venv with the pinned libsumo)";

fn venv_site_packages(root: &Path) -> anyhow::Result<PathBuf> {
    let lib = root.join(".venv").join("lib");
    let entries = std::fs::read_dir(&lib).map_err(|_| {
        anyhow!(
            "the project venv {} is missing: {FIX}",
            root.join(".venv").display()
        )
    })?;
    entries
        .filter_map(Result::ok)
        .map(|e| e.path().join("site-packages"))
        .find(|p| p.is_dir())
        .ok_or_else(|| anyhow!("no site-packages under {}: {FIX}", lib.display()))
}

/// Imports platoon_bridge into the embedded interpreter, with the venv's packages on its path.
fn import_bridge(py: Python<'_>) -> anyhow::Result<Bound<'_, PyModule>> {
    let root = project_root();
    let site_packages = venv_site_packages(&root)?;
    let path = py.import("sys")?.getattr("path")?;
    path.call_method1(
        "insert",
        (0, root.join("python_bridge").display().to_string()),
    )?;
    py.import("site")?
        .call_method1("addsitedir", (site_packages.display().to_string(),))?;
    py.import("libsumo")
        .map_err(|e| anyhow!("cannot import libsumo ({e}): {FIX}"))?;
    Ok(py.import("platoon_bridge")?)
}

/// A ValueError from the bridge is bad input (exit 2); anything else is a failure.
fn bridge_error(py: Python<'_>, e: PyErr, file: &Path, key: &str) -> anyhow::Error {
    if e.is_instance_of::<pyo3::exceptions::PyValueError>(py) {
        let msg = e.value(py).to_string();
        InputError::new(file, key, msg).into()
    } else {
        anyhow!("SUMO bridge: {e}")
    }
}

/// The platoon in a SUMO network.
pub struct SumoWorld {
    bridge: Py<PyAny>,
    plants: Plants,
    /// Watched ids: the leader, then followers f1..fN.
    ids: Vec<String>,
    /// Ids whose speed Rust sets: a virtual leader and every follower.
    driven: Vec<String>,
    driven_speeds: Vec<f64>,
    initial_position_m: Vec<f64>,
    control_period_s: f64,
    accel_sensor: AccelSensor,
    step: u64,
    obs: Observation,
    closed: bool,
    /// Wall time spent in calls into Python (PyO3 crossing, bridge code and libsumo), s.
    python_s: f64,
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
    /// Starts SUMO on the scenario's .sumocfg and inserts the platoon.
    pub fn new(s: &Scenario) -> anyhow::Result<Self> {
        let sumo = s.file.sumo.as_ref().ok_or_else(|| {
            InputError::new(
                &s.path,
                "sumo",
                "missing: `platoon run` needs a [sumo] section",
            )
        })?;
        let cfg = s.dir().join(&sumo.config);
        let n = s.follower_count();
        let plants = Plants::new(s);
        let leader_id = match &s.leader {
            LeaderSpec::Virtual { .. } => "leader".to_string(),
            LeaderSpec::Sumo { vehicle_id } => vehicle_id.clone(),
        };
        let ids: Vec<String> = std::iter::once(leader_id.clone())
            .chain((1..=n).map(|i| format!("f{i}")))
            .collect();
        let virtual_leader = plants.leader.is_some();
        let driven: Vec<String> = ids[usize::from(!virtual_leader)..].to_vec();
        let p = &s.file.platoon;
        let depart = |i: usize| {
            (
                ids[i].clone(),
                p.initial_position_m[i] + sumo.position_offset_m,
                p.initial_speed_mps[i],
                sumo.lane,
            )
        };
        let bridge = Python::attach(|py| -> anyhow::Result<Py<PyAny>> {
            let module = import_bridge(py)?;
            let bridge = module
                .getattr("Bridge")?
                .call1((
                    cfg.display().to_string(),
                    s.control_period_s,
                    sumo.extra_args.clone(),
                ))
                .map_err(|e| bridge_error(py, e, &cfg, "sumo.config"))?;
            let fail = |e: PyErr, key: &str| {
                let _ = bridge.call_method0("close");
                bridge_error(py, e, &s.path, key)
            };
            let platoon: Vec<_> = if virtual_leader {
                (0..=n).map(depart).collect()
            } else {
                bridge
                    .call_method1("add_sumo_leader", (leader_id.clone(),))
                    .map_err(|e| fail(e, "leader.vehicle_id"))?;
                (1..=n).map(depart).collect()
            };
            bridge
                .call_method1(
                    "add_platoon",
                    (sumo.route.clone(), sumo.vehicle_type.clone(), platoon),
                )
                .map_err(|e| fail(e, "platoon.initial_position_m"))?;
            Ok(bridge.unbind())
        })?;
        Ok(Self {
            bridge,
            driven_speeds: vec![0.0; driven.len()],
            driven,
            ids,
            plants,
            initial_position_m: p.initial_position_m.clone(),
            control_period_s: s.control_period_s,
            accel_sensor: sumo.accel_sensor,
            step: 0,
            obs: Observation::default(),
            closed: false,
            python_s: 0.0,
        })
    }

    fn time(&self) -> f64 {
        self.step as f64 * self.control_period_s
    }

    /// Turns the bridge's rows and events into the observation of the current step.
    fn fill(&mut self, rows: &[Row], events: Events) -> anyhow::Result<()> {
        let t = self.time();
        let o = &mut self.obs;
        o.reset(self.step, t);
        anyhow::ensure!(
            rows.len() == self.ids.len(),
            "bridge returned {} rows",
            rows.len()
        );
        let (collisions, teleports, arrived, removed) = events;
        o.events.extend(
            collisions
                .into_iter()
                .map(|(collider, victim, _)| WorldEvent::Collision { collider, victim }),
        );
        o.events.extend(
            teleports
                .into_iter()
                .map(|vehicle| WorldEvent::Teleport { vehicle }),
        );
        o.events.extend(
            arrived
                .into_iter()
                .map(|vehicle| WorldEvent::Arrived { vehicle }),
        );
        o.events.extend(
            removed
                .into_iter()
                .map(|vehicle| WorldEvent::Removed { vehicle }),
        );
        o.vehicles.extend(
            rows.iter()
                .zip(&self.initial_position_m)
                .map(|(r, p0)| VehicleTruth {
                    present: r.0,
                    position_m: p0 + r.7,
                    speed_mps: r.1,
                    accel_mps2: r.2,
                }),
        );
        o.finished = rows.iter().any(|r| !r.0);
        // An on-board accelerometer reads the plant; SUMO's value is the mean over the last step.
        let plant_accel = std::iter::once(self.plants.leader.as_ref().map(|l| l.state[2]))
            .chain(self.plants.followers.iter().map(|f| Some(f.state[2])));
        let accel: Vec<f64> = rows
            .iter()
            .zip(plant_accel)
            .map(|(r, plant)| match (self.accel_sensor, plant) {
                (AccelSensor::Plant, Some(a)) => a,
                _ => r.2,
            })
            .collect();
        for (i, f) in self.plants.followers.iter().enumerate() {
            let (pre, own) = (&rows[i], &rows[i + 1]);
            if own.8 != self.ids[i] && own.0 && pre.0 {
                let seen = if own.8.is_empty() {
                    "nothing within 200 m"
                } else {
                    &own.8
                };
                o.events.push(WorldEvent::Removed {
                    vehicle: format!(
                        "{} lost its predecessor {} (radar sees {seen})",
                        self.ids[i + 1],
                        self.ids[i]
                    ),
                });
                o.finished = true;
            }
            o.measurements.push(Measurement {
                seq: self.step,
                time_s: t,
                speed_mps: own.1,
                accel_mps2: accel[i + 1],
                preceding_speed_mps: pre.1,
                gap_m: own.9,
            });
            o.v2v.push(V2v {
                seq: self.step,
                accel_mps2: accel[i],
            });
            o.hidden.push(f.hidden(t));
        }
        Ok(())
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

    fn call<A: for<'py> pyo3::call::PyCallArgs<'py>>(
        &mut self,
        method: &str,
        args: A,
    ) -> anyhow::Result<(Vec<Row>, Events)> {
        let start = std::time::Instant::now();
        let out = self.call_inner(method, args);
        self.python_s += start.elapsed().as_secs_f64();
        out
    }

    fn call_inner<A: for<'py> pyo3::call::PyCallArgs<'py>>(
        &self,
        method: &str,
        args: A,
    ) -> anyhow::Result<(Vec<Row>, Events)> {
        Python::attach(|py| {
            let out = self
                .bridge
                .bind(py)
                .call_method1(method, args)
                .with_context(|| format!("SUMO bridge {method}"))?;
            let (_, rows, events): (f64, Vec<Row>, Bound<'_, PyDict>) = out.extract()?;
            let get = |k: &str| -> anyhow::Result<Bound<'_, PyAny>> {
                events
                    .get_item(k)?
                    .ok_or_else(|| anyhow!("bridge events lack {k}"))
            };
            let events: Events = (
                get("collisions")?.extract()?,
                get("teleports")?.extract()?,
                get("arrived")?.extract()?,
                get("removed")?.extract()?,
            );
            Ok((rows, events))
        })
    }
}

impl World for SumoWorld {
    fn observe(&mut self) -> anyhow::Result<&Observation> {
        if self.step == 0 && self.obs.vehicles.is_empty() {
            let (rows, events) = self.call("observe", ())?;
            self.fill(&rows, events)?;
        }
        Ok(&self.obs)
    }

    fn apply(&mut self, forces_n: &[f64]) -> anyhow::Result<()> {
        self.plants.advance(forces_n, self.time())?;
        let speeds = self
            .plants
            .leader
            .iter()
            .map(|l| l.state[1])
            .chain(self.plants.followers.iter().map(|f| f.state[1]));
        for (slot, (v, id)) in self.driven_speeds.iter_mut().zip(speeds.zip(&self.driven)) {
            if v < 0.0 {
                self.obs.events = vec![WorldEvent::Aborted {
                    reason: format!(
                        "{id}'s plant speed went negative ({v:.4} m/s); SUMO cannot drive it backwards"
                    ),
                }];
                self.obs.finished = true;
                return Ok(());
            }
            *slot = v;
        }
        let (rows, events) =
            self.call("step", (self.driven_speeds.clone(), self.driven.clone()))?;
        self.step += 1;
        self.fill(&rows, events)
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
