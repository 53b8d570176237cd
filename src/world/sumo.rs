//! The SUMO world: libsumo embedded through PyO3 (python_bridge/platoon_bridge). SUMO owns the
//! road, the gaps and the other traffic; the followers' (and a virtual leader's) speeds come from
//! the Rust plants, integrated under each command and pushed with setSpeed.
//! The only module that imports pyo3.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use super::actuator::CommandPath;
use super::in_world::{cc_followers, CcFollower};
use super::plants::Plants;
use super::sensors::Sensors;
use super::sumo_check;
use super::{leader_broadcast, Observation, VehicleRef, VehicleTruth, World, WorldEvent};
use crate::core::lower_level::NominalVehicle;
use crate::core::mailbox::Mailbox;
use crate::core::{Command, Measurement, Missing, V2v};
use crate::error::InputError;
use crate::scenario::file::AccelSensor;
use crate::scenario::{LeaderSpec, Scenario};

/// One watched vehicle after a step: platoon_bridge.VehicleRow.
#[derive(Clone, Debug)]
struct VehicleRow {
    present: bool,
    speed_mps: f64,
    accel_mps2: f64,
    odometer_m: f64,
    leader_id: String,
    leader_gap_m: f64,
}

impl<'a, 'py> FromPyObject<'a, 'py> for VehicleRow {
    type Error = PyErr;

    /// By position, as the NamedTuple orders its fields (present, speed_mps, accel_mps2,
    /// lane_pos_m, road_id, x_m, y_m, odometer_m, leader_id, leader_gap_m): a tuple index is
    /// several times cheaper than a look-up by name, nine times a step.
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let t = obj.cast::<PyTuple>()?;
        if t.len() != 10 {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "VehicleRow has {} fields, expected 10",
                t.len()
            )));
        }
        Ok(Self {
            present: t.get_borrowed_item(0)?.extract()?,
            speed_mps: t.get_borrowed_item(1)?.extract()?,
            accel_mps2: t.get_borrowed_item(2)?.extract()?,
            odometer_m: t.get_borrowed_item(7)?.extract()?,
            leader_id: t.get_borrowed_item(8)?.extract()?,
            leader_gap_m: t.get_borrowed_item(9)?.extract()?,
        })
    }
}

/// A collision as platoon_bridge.Collision.
#[derive(Clone, Debug, FromPyObject)]
struct Collision {
    collider: String,
    victim: String,
}

/// platoon_bridge.StepEvents.
#[derive(Clone, Debug, FromPyObject)]
struct StepEvents {
    collisions: Vec<Collision>,
    teleports: Vec<String>,
    arrived: Vec<String>,
    removed: Vec<String>,
}

/// platoon_bridge.StepResult: what Bridge.step and Bridge.observe return.
#[derive(Clone, Debug, FromPyObject)]
struct StepResult {
    rows: Vec<VehicleRow>,
    events: StepEvents,
    /// Per CC follower (in `SumoWorld::cc` order), the controller acceleration of the last step.
    cc_accel_mps2: Vec<f64>,
}

/// A beacon for platoon_bridge.cc.Broadcast: speed, acceleration, desired acceleration, time.
type Beacon = (f64, f64, f64, f64);

/// Speed at which SUMO's CC cruise controller would take over: above any platoon speed, m/s.
const CC_CRUISE_SPEED_MPS: f64 = 50.0;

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

/// platoon_bridge.VTypeFacts.
fn vtype(t: &Bound<'_, PyAny>) -> anyhow::Result<sumo_check::VType> {
    let (id, length_m, min_gap_m, file) = t.extract()?;
    Ok(sumo_check::VType {
        id,
        length_m,
        min_gap_m,
        file,
    })
}

/// platoon_bridge.SumoFacts.
fn loaded(f: &Bound<'_, PyAny>) -> anyhow::Result<sumo_check::Loaded> {
    let vtypes = f.getattr("vtypes")?.try_iter()?;
    Ok(sumo_check::Loaded {
        routes: f.getattr("routes")?.extract()?,
        vtypes: vtypes.map(|t| vtype(&t?)).collect::<anyhow::Result<_>>()?,
    })
}

/// platoon_bridge.RouteStart.
fn route_start(r: &Bound<'_, PyAny>) -> anyhow::Result<sumo_check::RouteStart> {
    let (edge, lane_lengths_m) = r.extract()?;
    Ok(sumo_check::RouteStart {
        edge,
        lane_lengths_m,
    })
}

/// The platoon in a SUMO network.
pub struct SumoWorld {
    bridge: Py<PyAny>,
    plants: Plants,
    commands: CommandPath,
    sensors: Sensors,
    /// Watched ids: the leader, then followers f1..fN.
    ids: Vec<String>,
    /// Ids whose speed Rust sets: a virtual leader and every follower not driven by SUMO's CC model.
    driven: Vec<String>,
    /// Their indices in `ids`.
    driven_index: Vec<usize>,
    driven_speeds: Vec<f64>,
    /// Followers driven by SUMO's CC model.
    cc: Vec<CcFollower>,
    /// Whether follower i (index i - 1) is driven by SUMO's CC model.
    in_world: Vec<bool>,
    /// V2V as the CC followers hold it, when the platoon's radio is on.
    mailbox: Mailbox,
    radio_on: bool,
    nominal: NominalVehicle,
    initial_position_m: Vec<f64>,
    control_period_s: f64,
    accel_sensor: AccelSensor,
    leader_broadcasts: bool,
    step: u64,
    obs: Observation,
    /// What the last `apply` stepped to, for the next `observe`.
    pending: Option<StepResult>,
    /// Why the last `apply` could not step, for the next `observe`.
    aborted: Option<String>,
    /// Each CC follower's speed and acceleration at the previous sample (its next broadcast's).
    cc_previous: Vec<(f64, f64)>,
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
        let cc = cc_followers(s);
        let mut in_world = vec![false; n];
        for c in &cc {
            in_world[c.follower - 1] = true;
        }
        let driven_index: Vec<usize> = (usize::from(!virtual_leader)..=n)
            .filter(|&i| i == 0 || !in_world[i - 1])
            .collect();
        let driven: Vec<String> = driven_index.iter().map(|&i| ids[i].clone()).collect();
        let cc_ids: Vec<String> = cc.iter().map(|c| ids[c.follower].clone()).collect();
        let depart = |i: usize| {
            let x = s.initial(i);
            (
                ids[i].clone(),
                x[0] + sumo.position_offset_m,
                x[1],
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
            let fail = |e: PyErr, key: &str| bridge_error(py, e, &s.path, key);
            let check = sumo_check::Check {
                scenario: s,
                sumo,
                config: &cfg,
                uses_cc: !cc.is_empty(),
            };
            // Everything SUMO knows is checked before a vehicle is inserted; on error SUMO is closed.
            let set_up = || -> anyhow::Result<()> {
                let loaded = loaded(&bridge.call_method0("facts")?)?;
                let car = check.loaded(&loaded)?;
                let start = bridge.call_method1("route_start", (&sumo.route,))?;
                check.start(&route_start(&start)?, car)?;
                let platoon: Vec<_> = if virtual_leader {
                    (0..=n).map(depart).collect()
                } else {
                    bridge
                        .call_method1("add_sumo_leader", (leader_id.clone(),))
                        .map_err(|e| fail(e, "leader.vehicle_id"))?;
                    let leader = bridge
                        .call_method1("vehicle_type_of", (&leader_id,))
                        .map_err(|e| fail(e, "leader.vehicle_id"))?;
                    check.leader(&vtype(&leader)?)?;
                    (1..=n).map(depart).collect()
                };
                bridge
                    .call_method1(
                        "add_platoon",
                        (
                            sumo.route.clone(),
                            sumo.vehicle_type.clone(),
                            platoon,
                            sumo.cc_vehicle_type.clone(),
                            cc_ids.clone(),
                        ),
                    )
                    .map_err(|e| fail(e, "platoon.initial_position_m"))?;
                for (c, id) in cc.iter().zip(&cc_ids) {
                    let params = PyDict::new(py);
                    for (k, v) in &c.params {
                        params.set_item(k, v)?;
                    }
                    bridge
                        .call_method1(
                            "configure_cc",
                            (id, c.law_name(), params, CC_CRUISE_SPEED_MPS),
                        )
                        .map_err(|e| fail(e, &c.key))?;
                }
                Ok(())
            };
            if let Err(e) = set_up() {
                let _ = bridge.call_method0("close");
                return Err(e);
            }
            Ok(bridge.unbind())
        })?;
        Ok(Self {
            bridge,
            driven_speeds: vec![0.0; driven.len()],
            driven,
            driven_index,
            cc_previous: vec![(0.0, 0.0); cc.len()],
            cc,
            in_world,
            mailbox: Mailbox::new(n),
            radio_on: s.radio_on(),
            nominal: s.nominal,
            ids,
            plants,
            commands: CommandPath::new(s),
            sensors: Sensors::new(&s.realism.sensors, s.follower_count(), s.file.run.seed),
            initial_position_m: (0..=n).map(|i| s.initial(i)[0]).collect(),
            control_period_s: s.control_period_s,
            accel_sensor: sumo.accel_sensor,
            leader_broadcasts: s.leader_broadcasts,
            step: 0,
            obs: Observation::default(),
            pending: None,
            aborted: None,
            closed: false,
            python_s: 0.0,
        })
    }

    fn time(&self) -> f64 {
        self.step as f64 * self.control_period_s
    }

    /// The platoon vehicle a SUMO id names, or other traffic.
    fn vehicle_ref(&self, id: String) -> VehicleRef {
        match self.ids.iter().position(|x| *x == id) {
            Some(i) => VehicleRef::Platoon(i as u32),
            None => VehicleRef::Other(id),
        }
    }

    /// Turns the bridge's rows and events into the observation of the current step.
    fn fill(&mut self, out: StepResult) -> anyhow::Result<()> {
        let t = self.time();
        let StepResult {
            rows,
            events,
            cc_accel_mps2,
        } = out;
        anyhow::ensure!(
            rows.len() == self.ids.len(),
            "bridge returned {} rows",
            rows.len()
        );
        let mut world_events = Vec::new();
        for c in events.collisions {
            world_events.push(WorldEvent::Collision {
                collider: self.vehicle_ref(c.collider),
                victim: self.vehicle_ref(c.victim),
            });
        }
        for id in events.teleports {
            let vehicle = self.vehicle_ref(id);
            world_events.push(WorldEvent::Teleport { vehicle });
        }
        for id in events.arrived {
            let vehicle = self.vehicle_ref(id);
            world_events.push(WorldEvent::Arrived { vehicle });
        }
        for id in events.removed {
            let vehicle = self.vehicle_ref(id);
            world_events.push(WorldEvent::Removed { vehicle });
        }
        let o = &mut self.obs;
        o.reset(self.step, t);
        o.events = world_events;
        o.truth
            .vehicles
            .extend(
                rows.iter()
                    .zip(&self.initial_position_m)
                    .map(|(r, p0)| VehicleTruth {
                        present: r.present,
                        position_m: p0 + r.odometer_m,
                        speed_mps: r.speed_mps,
                        accel_mps2: r.accel_mps2,
                    }),
            );
        o.finished = rows.iter().any(|r| !r.present);
        // An on-board accelerometer reads the plant; SUMO's value is the mean over the last step.
        // A follower that SUMO's CC model drives has no plant of ours: SUMO's value it is.
        let plant_accel = std::iter::once(self.plants.leader.as_ref().map(|l| l.state[2])).chain(
            self.plants
                .followers
                .iter()
                .zip(&self.in_world)
                .map(|(f, cc)| (!cc).then_some(f.state[2])),
        );
        let accel: Vec<f64> = rows
            .iter()
            .zip(plant_accel)
            .map(|(r, plant)| match (self.accel_sensor, plant) {
                (AccelSensor::Plant, Some(a)) => a,
                _ => r.accel_mps2,
            })
            .collect();
        if self.leader_broadcasts {
            let b = leader_broadcast(self.step, rows[0].speed_mps, accel[0]);
            o.sensed.broadcasts.push(b);
        }
        // A CC follower's controller acceleration of step k - 1 is known only now: its broadcast
        // carries the step-(k - 1) data, stamped k - 1, so receivers hold it from step k on.
        anyhow::ensure!(
            cc_accel_mps2.len() == self.cc.len(),
            "bridge returned {} CC accelerations for {} CC followers",
            cc_accel_mps2.len(),
            self.cc.len()
        );
        for ((c, prev), u) in self
            .cc
            .iter()
            .zip(&mut self.cc_previous)
            .zip(&cc_accel_mps2)
        {
            if self.radio_on && self.step > 0 {
                o.sensed.broadcasts.push(V2v {
                    vehicle: c.follower as u32,
                    seq: self.step - 1,
                    speed_mps: prev.0,
                    accel_mps2: prev.1,
                    desired_accel_mps2: *u,
                });
            }
            *prev = (rows[c.follower].speed_mps, accel[c.follower]);
        }
        for (i, f) in self.plants.followers.iter().enumerate() {
            let (pre, own) = (&rows[i], &rows[i + 1]);
            if own.leader_id != self.ids[i] && own.present && pre.present {
                o.events.push(WorldEvent::LostPredecessor {
                    follower: i as u32 + 1,
                    seen: (!own.leader_id.is_empty()).then(|| own.leader_id.clone()),
                });
                o.finished = true;
            }
            o.truth.measurements.push(Measurement {
                seq: self.step,
                time_s: t,
                speed_mps: own.speed_mps,
                accel_mps2: accel[i + 1],
                preceding_speed_mps: pre.speed_mps,
                gap_m: own.leader_gap_m,
                missing: Missing::NONE,
            });
            o.truth.hidden.push(f.hidden(t));
        }
        self.sensors
            .read(&o.truth.measurements, &mut o.sensed.measurements);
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

impl SumoWorld {
    /// The beacons each CC follower is fed before the step: what it holds from the senders it reads.
    fn cc_feeds(&mut self, commands: &[Command]) -> Vec<(String, Option<Beacon>, Option<Beacon>)> {
        if !self.radio_on {
            return Vec::new();
        }
        let k = self.step;
        let sensed = &self.obs.sensed;
        self.mailbox.receive_before_step(k, &sensed.broadcasts);
        let t = self.control_period_s;
        let beacon = |v: V2v| {
            (
                v.speed_mps,
                v.accel_mps2,
                v.desired_accel_mps2,
                v.seq as f64 * t,
            )
        };
        let feeds = self
            .cc
            .iter()
            .map(|c| {
                let inbox = self.mailbox.inbox(c.follower, c.v2v);
                let id = self.ids[c.follower].clone();
                (id, inbox.predecessor.map(beacon), inbox.leader.map(beacon))
            })
            .collect();
        let in_world = &self.in_world;
        self.mailbox.receive_after_step(
            k,
            &sensed.broadcasts,
            &sensed.measurements,
            commands,
            |i| !in_world[i - 1],
        );
        feeds
    }
}

impl World for SumoWorld {
    fn observe(&mut self) -> anyhow::Result<()> {
        if let Some(reason) = self.aborted.take() {
            let t = self.time();
            self.obs.reset(self.step, t);
            self.obs.events.push(WorldEvent::Aborted { reason });
            self.obs.finished = true;
            return Ok(());
        }
        let out = match self.pending.take() {
            Some(out) => out,
            None if self.step == 0 && self.obs.truth.vehicles.is_empty() => {
                self.call("observe", ())?
            }
            None => return Ok(()),
        };
        self.fill(out)
    }

    fn observation(&self) -> &Observation {
        &self.obs
    }

    fn apply(&mut self, commands: &mut [Command]) -> anyhow::Result<()> {
        let t = self.time();
        let forces = self.commands.forces(commands, &mut self.obs.applied);
        self.plants.advance(forces, t)?;
        for (slot, (&i, id)) in self
            .driven_speeds
            .iter_mut()
            .zip(self.driven_index.iter().zip(&self.driven))
        {
            // Index 0 is the leader, which is driven only when it is virtual (it has a plant).
            let v = match i {
                0 => {
                    self.plants
                        .leader
                        .as_ref()
                        .expect("a driven leader is virtual")
                        .state[1]
                }
                i => self.plants.followers[i - 1].state[1],
            };
            if v < 0.0 {
                self.aborted = Some(format!(
                    "{id}'s plant speed went negative ({v:.4} m/s); SUMO cannot drive it backwards"
                ));
                return Ok(());
            }
            *slot = v;
        }
        let feeds = self.cc_feeds(commands);
        let out = self.call(
            "step",
            (self.driven_speeds.clone(), self.driven.clone(), feeds),
        )?;
        for (c, u) in self.cc.iter().zip(&out.cc_accel_mps2) {
            let m = &self.obs.truth.measurements[c.follower - 1];
            let command = c.command(m, *u, &self.nominal);
            self.obs.applied[c.follower - 1].force_n = command.force_n;
            commands[c.follower - 1] = command;
        }
        self.pending = Some(out);
        self.step += 1;
        Ok(())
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
