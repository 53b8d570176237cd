//! The SUMO world: libsumo embedded through PyO3 (python_bridge/platoon_bridge). SUMO owns the
//! road, the gaps and the other traffic; the followers' (and a virtual leader's) speeds come from
//! the Rust plants, integrated under each command and pushed with setSpeed.
//! With python.rs (the embedded bridge) and sumo_gui.rs (sumo-gui's options and replays), the only
//! modules that import pyo3.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use super::actuator::CommandPath;
use super::in_world::{cc_followers, CcFollower};
use super::manoeuvres::{Action, Conductor, Target, View};
use super::plants::Plants;
use super::python::{bridge_error, import_bridge};
use super::sensors::Sensors;
use super::sumo_check;
use super::sumo_gui::{GuiOptions, PAINT_PERIOD_S};
use super::{leader_broadcast, Observation, VehicleRef, VehicleTruth, World, WorldEvent};
use crate::core::lower_level::NominalVehicle;
use crate::core::mailbox::Mailbox;
use crate::core::{Command, CommandStatus, Measurement, Missing, V2v};
use crate::error::InputError;
use crate::scenario::file::manoeuvre::ManoeuvreSection;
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

/// platoon_bridge.Bridge.manoeuvre_view: lanes, unwatched radar targets' speeds, cut-in cars'
/// lanes and whether the probed lane has room.
type ManoeuvreView = (Vec<i64>, Vec<f64>, Vec<i64>, Option<bool>);

/// platoon_bridge.Bridge.manoeuvre_view's arguments: the platoon's ids, each follower's radar
/// target, the cut-in cars, and the lane to probe with the vehicles that need room on it.
type ViewArgs = (
    Vec<String>,
    Vec<String>,
    Vec<String>,
    Option<(u32, Vec<String>)>,
);

/// A manoeuvre action as platoon_bridge.Bridge.act takes it.
enum ActionArgs {
    Insert((&'static str, String, String, u32, String, String)),
    Lane((&'static str, String, u32)),
    Release((&'static str, String, String)),
    Drive((&'static str, String, f64)),
    Capture((&'static str, String)),
}

/// A beacon for platoon_bridge.cc.Broadcast: speed, acceleration, desired acceleration, time.
type Beacon = (f64, f64, f64, f64);

/// Speed at which SUMO's CC cruise controller would take over: above any platoon speed, m/s.
const CC_CRUISE_SPEED_MPS: f64 = 50.0;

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
        edges: f.getattr("edges")?.extract()?,
        flows: f.getattr("flows")?.extract()?,
        vehicles: f.getattr("vehicles")?.extract()?,
        reachable_exits: Vec::new(),
    })
}

/// The edges the scenario's leaves exit to.
fn exit_edges(s: &Scenario) -> impl Iterator<Item = String> + '_ {
    s.file.manoeuvres.iter().filter_map(|m| match m {
        ManoeuvreSection::Leave { exit_edge, .. } => exit_edge.clone(),
        _ => None,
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

/// The platoons in one SUMO network.
pub struct SumoWorld {
    bridge: Py<PyAny>,
    platoons: Vec<SumoPlatoon>,
    /// Platoon p's last sample at index p.
    obs: Vec<Observation>,
    /// Every platoon's ids whose speed Rust sets, platoon by platoon.
    driven: Vec<String>,
    driven_speeds: Vec<f64>,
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

/// One platoon of the network: its plants and on-board devices, and where its rows are.
struct SumoPlatoon {
    plants: Plants,
    commands: CommandPath,
    sensors: Sensors,
    /// Watched ids: the leader, then followers f1..fN.
    ids: Vec<String>,
    /// Indices in `ids` of the vehicles whose speed Rust sets: a virtual leader and every
    /// follower not driven by SUMO's CC model.
    driven_index: Vec<usize>,
    /// Followers driven by SUMO's CC model.
    cc: Vec<CcFollower>,
    /// Whether follower i (index i - 1) is driven by SUMO's CC model.
    in_world: Vec<bool>,
    /// V2V as the CC followers hold it, when the platoon's radio is on.
    mailbox: Mailbox,
    radio_on: bool,
    nominal: NominalVehicle,
    initial_position_m: Vec<f64>,
    accel_sensor: AccelSensor,
    leader_broadcasts: bool,
    /// Each CC follower's speed and acceleration at the previous sample (its next broadcast's).
    cc_previous: Vec<(f64, f64)>,
    /// Each vehicle's row among the bridge's rows (SUMO leaders are watched first); empty
    /// until it departs.
    rows: Vec<usize>,
    /// Its first CC follower in the bridge's CC list, once it has departed.
    first_cc: usize,
    /// The world step it enters at; before it, its vehicles are not in the network.
    depart_step: u64,
    /// Its vehicles for `Bridge.step`, until it departs (None for a platoon in from the start).
    departure: Option<Py<PyAny>>,
    /// Its scenario file, for errors.
    path: PathBuf,
    /// Its name in the fleet, for errors.
    name: Option<String>,
    /// Its manoeuvres, when it has any.
    conductor: Option<Conductor>,
    /// Follower i's radar target's speed at index i - 1 when that is a car SUMO drives that is
    /// not watched (a cut-in), m/s; negative: watched or none.
    foreign_speed_mps: Vec<f64>,
}

/// Where a SUMO run's time went, for the benchmark.
#[derive(Clone, Copy, Debug, Default)]
pub struct TimeSplit {
    /// Inside libsumo calls (setSpeed, simulationStep, subscription results), s.
    pub libsumo_s: f64,
    /// In calls into Python minus libsumo: PyO3 conversion and the bridge's Python glue, s.
    pub pyo3_and_glue_s: f64,
}

impl SumoPlatoon {
    fn new(s: &Scenario) -> Self {
        let n = s.follower_count();
        let plants = Plants::new(s);
        let ids: Vec<String> = std::iter::once(match &s.leader {
            LeaderSpec::Virtual { .. } | LeaderSpec::Recorded { .. } => s.vehicle_id(0),
            LeaderSpec::Sumo { vehicle_id } => vehicle_id.clone(),
        })
        .chain((1..=n).map(|i| s.vehicle_id(i)))
        .collect();
        let cc = cc_followers(s);
        let mut in_world = vec![false; n];
        for c in &cc {
            in_world[c.follower - 1] = true;
        }
        let virtual_leader = plants.leader.is_some();
        let driven_index = (usize::from(!virtual_leader)..=n)
            .filter(|&i| i == 0 || !in_world[i - 1])
            .collect();
        let accel_sensor = s
            .file
            .sumo
            .as_ref()
            .map_or(AccelSensor::Plant, |x| x.accel_sensor);
        let ids_for_conductor = ids.clone();
        Self {
            cc_previous: vec![(0.0, 0.0); cc.len()],
            cc,
            in_world,
            mailbox: Mailbox::new(n),
            radio_on: s.radio_on(),
            nominal: s.nominal,
            ids,
            driven_index,
            plants,
            commands: CommandPath::new(s),
            sensors: Sensors::new(&s.realism.sensors, n, s.file.run.seed),
            initial_position_m: (0..=n).map(|i| s.initial(i)[0]).collect(),
            accel_sensor,
            leader_broadcasts: s.leader_broadcasts,
            rows: Vec::new(),
            first_cc: 0,
            depart_step: s.depart_step,
            departure: None,
            path: s.path.clone(),
            name: s.platoon.clone(),
            conductor: (!s.file.manoeuvres.is_empty()).then(|| {
                let spacing_m = s.followers.iter().map(|f| f.spacing_m).collect();
                Conductor::new(
                    &s.file.manoeuvres,
                    ids_for_conductor,
                    spacing_m,
                    s.control_period_s,
                )
            }),
            foreign_speed_mps: vec![-1.0; n],
        }
    }

    /// Checks the platoon against what SUMO loaded and watches its SUMO leader; returns its
    /// vehicles for `add_platoons`.
    fn prepare<'py>(
        &self,
        py: Python<'py>,
        bridge: &Bound<'py, PyAny>,
        s: &Scenario,
        cfg: &Path,
    ) -> anyhow::Result<Bound<'py, PyAny>> {
        let sumo = s.file.sumo.as_ref().expect("checked by SumoWorld::new");
        let fail = |e: PyErr, key: &str| bridge_error(py, e, &s.path, key);
        let check = self.check(s, cfg);
        let mut loaded = loaded(&bridge.call_method0("facts")?)?;
        let car = check.loaded(&loaded)?.clone();
        let exits: Vec<String> = exit_edges(s).filter(|e| loaded.edges.contains(e)).collect();
        for edge in exits {
            let reaches = bridge.call_method1("reaches", (&sumo.route, &edge, &car.id))?;
            if reaches.extract()? {
                loaded.reachable_exits.push(edge);
            }
        }
        let start = bridge.call_method1("route_start", (&sumo.route,))?;
        let start = route_start(&start)?;
        check.start(&start, &car)?;
        check.manoeuvres(&start, &loaded)?;
        // A joiner drives on its own lane until it joins.
        let lane = |i: usize| {
            s.file.manoeuvres.iter().find_map(|m| match m {
                ManoeuvreSection::Join {
                    follower,
                    from_lane,
                    ..
                } if *follower == i => Some(*from_lane),
                _ => None,
            })
        };
        let depart = |i: usize| {
            let x = s.initial(i);
            (
                self.ids[i].clone(),
                x[0] + sumo.position_offset_m,
                x[1],
                lane(i).unwrap_or(sumo.lane),
            )
        };
        let n = s.follower_count();
        let vehicles: Vec<_> = if self.plants.leader.is_some() {
            (0..=n).map(depart).collect()
        } else {
            let leader_id = &self.ids[0];
            bridge
                .call_method1("add_sumo_leader", (leader_id,))
                .map_err(|e| fail(e, "leader.vehicle_id"))?;
            let leader = bridge
                .call_method1("vehicle_type_of", (leader_id,))
                .map_err(|e| fail(e, "leader.vehicle_id"))?;
            check.leader(&vtype(&leader)?)?;
            (1..=n).map(depart).collect()
        };
        let cc_ids: Vec<String> = self
            .cc
            .iter()
            .map(|c| self.ids[c.follower].clone())
            .collect();
        let spec = (
            sumo.route.clone(),
            sumo.vehicle_type.clone(),
            vehicles,
            sumo.cc_vehicle_type.clone(),
            cc_ids,
        );
        Ok(spec.into_pyobject(py)?.into_any())
    }

    /// Once its vehicles are in the network: where its rows are among the `watched` ids, and
    /// where its CC followers' accelerations start among the `cc_count` configured so far.
    fn check_in(&mut self, watched: &[String], cc_count: &mut usize) -> anyhow::Result<()> {
        self.rows = self
            .ids
            .iter()
            .map(|id| watched.iter().position(|w| w == id))
            .collect::<Option<_>>()
            .context("SUMO bridge: a platoon vehicle is not watched")?;
        self.first_cc = *cc_count;
        *cc_count += self.cc.len();
        Ok(())
    }

    /// Whether it is in the network at world step `step`.
    fn departed(&self, step: u64) -> bool {
        step >= self.depart_step
    }

    /// Its own step and time at world step `step` (it counts from its departure), s.
    fn clock(&self, step: u64, control_period_s: f64) -> (u64, f64) {
        let k = step - self.depart_step;
        (k, k as f64 * control_period_s)
    }

    fn check<'a>(&self, s: &'a Scenario, cfg: &'a Path) -> sumo_check::Check<'a> {
        sumo_check::Check {
            scenario: s,
            sumo: s.file.sumo.as_ref().expect("checked by SumoWorld::new"),
            config: cfg,
            uses_cc: !self.cc.is_empty(),
        }
    }

    /// Selects SUMO's CC law for each CC follower, once inserted.
    fn configure_cc(&self, py: Python<'_>, bridge: &Bound<'_, PyAny>) -> anyhow::Result<()> {
        for c in &self.cc {
            let params = PyDict::new(py);
            for (k, v) in &c.params {
                params.set_item(k, v)?;
            }
            bridge
                .call_method1(
                    "configure_cc",
                    (
                        &self.ids[c.follower],
                        c.law_name(),
                        params,
                        CC_CRUISE_SPEED_MPS,
                        c.v2v_accel.as_str(),
                    ),
                )
                .map_err(|e| bridge_error(py, e, &self.path, &c.key))?;
        }
        Ok(())
    }
}

impl SumoWorld {
    /// Starts SUMO on the platoons' .sumocfg (one for all, checked by `Fleet`) and inserts them in order.
    pub fn new(platoons: &[Scenario]) -> anyhow::Result<Self> {
        Self::open(platoons, None)
    }

    /// As `new`, in sumo-gui: the view follows the first platoon, whose vehicles are coloured by
    /// spacing error as the run goes (the dynamics are those of `new`).
    pub fn with_gui(platoons: &[Scenario], gui: &GuiOptions) -> anyhow::Result<Self> {
        Self::open(platoons, Some(gui))
    }

    fn open(platoons: &[Scenario], gui: Option<&GuiOptions>) -> anyhow::Result<Self> {
        let first = platoons.first().context("a SUMO world needs a platoon")?;
        for s in platoons {
            if s.file.sumo.is_none() {
                return Err(InputError::new(
                    &s.path,
                    "sumo",
                    "missing: `platoon run` needs a [sumo] section",
                )
                .into());
            }
        }
        let sumo = first.file.sumo.as_ref().expect("checked above");
        let cfg = first.dir().join(&sumo.config);
        let mut members: Vec<SumoPlatoon> = platoons.iter().map(SumoPlatoon::new).collect();
        let mut owner = HashMap::new();
        for (p, m) in members.iter().enumerate() {
            for (i, id) in m.ids.iter().enumerate() {
                if owner.insert(id.clone(), (p, i as u32)).is_some() {
                    return Err(InputError::new(
                        &platoons[p].path,
                        "leader.vehicle_id",
                        format!("SUMO vehicle {id:?} belongs to two platoons"),
                    )
                    .into());
                }
            }
        }
        for (p, s) in platoons.iter().enumerate() {
            for (k, m) in s.file.manoeuvres.iter().enumerate() {
                let ManoeuvreSection::CutIn { vehicle_id, .. } = m else {
                    continue;
                };
                if let Some(&(q, i)) = owner.get(vehicle_id) {
                    let whose = if q == p { "this" } else { "another" };
                    return Err(InputError::new(
                        &s.path,
                        format!("manoeuvres[{}].vehicle_id", k + 1),
                        format!("{vehicle_id:?} is vehicle {i} of {whose} platoon: name a new car"),
                    )
                    .into());
                }
            }
        }
        // The watched ids and, for each platoon that departs later, its vehicles.
        type Later = (Vec<String>, Vec<Option<Py<PyAny>>>);
        type SetUp = (Py<PyAny>, Vec<String>, Vec<Option<Py<PyAny>>>);
        let (bridge, watched, departures) = Python::attach(|py| -> anyhow::Result<SetUp> {
            let module = import_bridge(py)?;
            let bridge = module
                .getattr("Bridge")?
                .call1((
                    cfg.display().to_string(),
                    first.control_period_s,
                    sumo.extra_args.clone(),
                    false, // rows without lane position, road and x/y: nothing here reads them
                    gui.map(GuiOptions::as_tuple),
                ))
                .map_err(|e| bridge_error(py, e, &cfg, "sumo.config"))?;
            // Everything SUMO knows is checked before a vehicle is inserted, and every platoon in
            // from the start is inserted in one step, so none moves before the last is in; a later
            // one keeps its vehicles for the step it departs in. On error SUMO is closed.
            let named = |s: &Scenario, e: anyhow::Error| match &s.platoon {
                Some(p) => e.context(format!("inserting platoon {p}")),
                None => e,
            };
            let set_up = || -> anyhow::Result<Later> {
                let mut now = Vec::with_capacity(members.len());
                let mut later = Vec::with_capacity(members.len());
                for (m, s) in members.iter().zip(platoons) {
                    let spec = m.prepare(py, &bridge, s, &cfg).map_err(|e| named(s, e))?;
                    if m.depart_step == 0 {
                        now.push(spec);
                        later.push(None);
                    } else {
                        later.push(Some(spec.unbind()));
                    }
                }
                bridge
                    .call_method1("add_platoons", (now,))
                    .map_err(|e| bridge_error(py, e, &first.path, "platoon.initial_position_m"))?;
                for (m, s) in members.iter().zip(platoons) {
                    if m.depart_step == 0 {
                        m.configure_cc(py, &bridge).map_err(|e| named(s, e))?;
                    }
                }
                if gui.is_some() {
                    bridge.call_method1("follow", (members[0].ids.clone(),))?;
                }
                Ok((bridge.getattr("watch")?.extract()?, later))
            };
            match set_up() {
                Ok((watched, later)) => Ok((bridge.unbind(), watched, later)),
                Err(e) => {
                    let _ = bridge.call_method0("close");
                    Err(e)
                }
            }
        })?;
        let mut cc_count = 0;
        for (m, departure) in members.iter_mut().zip(departures) {
            m.departure = departure;
            if m.departure.is_none() {
                m.check_in(&watched, &mut cc_count)?;
            }
        }
        let driven: Vec<String> = members
            .iter()
            .flat_map(|m| m.driven_index.iter().map(|&i| m.ids[i].clone()))
            .collect();
        Ok(Self {
            bridge,
            driven_speeds: vec![0.0; driven.len()],
            driven,
            owner,
            obs: vec![Observation::default(); members.len()],
            platoons: members,
            control_period_s: first.control_period_s,
            step: 0,
            cc_count,
            pending: None,
            aborted: None,
            closed: false,
            python_s: 0.0,
            paint_every: gui
                .map(|_| ((PAINT_PERIOD_S / first.control_period_s).round() as u64).max(1)),
        })
    }

    fn time(&self) -> f64 {
        self.step as f64 * self.control_period_s
    }

    /// The platoon an event concerns (the first platoon when none of its vehicles is a platoon's,
    /// e.g. a background vehicle's teleport), and the vehicles as that platoon names them.
    fn attribute(&self, ids: &[String]) -> (usize, Vec<VehicleRef>) {
        let p = ids
            .iter()
            .find_map(|id| self.owner.get(id).map(|o| o.0))
            .unwrap_or(0);
        let refs = ids
            .iter()
            .map(|id| match self.owner.get(id) {
                Some(&(q, i)) if q == p => VehicleRef::Platoon(i),
                _ => VehicleRef::Other(id.clone()),
            })
            .collect();
        (p, refs)
    }

    /// Turns the bridge's rows and events into each platoon's observation of the current step.
    fn fill(&mut self, out: StepResult) -> anyhow::Result<()> {
        let (step, dt) = (self.step, self.control_period_s);
        let StepResult {
            rows,
            events,
            cc_accel_mps2,
        } = out;
        let departed = |m: &&SumoPlatoon| m.departed(step);
        let watched: usize = self
            .platoons
            .iter()
            .filter(departed)
            .map(|m| m.ids.len())
            .sum();
        anyhow::ensure!(rows.len() == watched, "bridge returned {} rows", rows.len());
        // A platoon that departed in this step had its CC followers configured after it.
        let reported = |m: &&SumoPlatoon| m.depart_step == 0 || m.depart_step < step;
        let ccs: usize = self
            .platoons
            .iter()
            .filter(reported)
            .map(|m| m.cc.len())
            .sum();
        anyhow::ensure!(
            cc_accel_mps2.len() == ccs,
            "bridge returned {} CC accelerations for {ccs} CC followers",
            cc_accel_mps2.len(),
        );
        for (m, o) in self.platoons.iter().zip(&mut self.obs) {
            if m.departed(step) {
                let (k, t) = m.clock(step, dt);
                o.reset(k, t);
            } else {
                o.reset(0, 0.0);
                o.waiting = true;
                o.finished = false;
            }
        }
        for c in events.collisions {
            let (p, refs) = self.attribute(&[c.collider, c.victim]);
            let [collider, victim]: [VehicleRef; 2] = refs.try_into().expect("two vehicles");
            self.obs[p].events.push(WorldEvent::Collision {
                collider,
                victim,
                avoidable_by_ideal_brake: None,
            });
        }
        type Event = fn(VehicleRef) -> WorldEvent;
        let singles: [(Vec<String>, Event); 3] = [
            (events.teleports, |vehicle| WorldEvent::Teleport { vehicle }),
            (events.arrived, |vehicle| WorldEvent::Arrived { vehicle }),
            (events.removed, |vehicle| WorldEvent::Removed { vehicle }),
        ];
        for (ids, event) in singles {
            for id in ids {
                let (p, mut refs) = self.attribute(std::slice::from_ref(&id));
                self.obs[p].events.push(event(refs.remove(0)));
            }
        }
        for p in 0..self.platoons.len() {
            if self.platoons[p].departed(step) {
                let (_, t) = self.platoons[p].clock(step, dt);
                self.conduct(p, t, &rows)?;
            }
        }
        for (m, o) in self.platoons.iter_mut().zip(&mut self.obs) {
            if !m.departed(step) {
                continue;
            }
            let own_cc = cc_accel_mps2
                .get(m.first_cc..m.first_cc + m.cc.len())
                .unwrap_or_default();
            let (k, t) = m.clock(step, dt);
            m.fill(k, t, &rows, own_cc, o);
        }
        Ok(())
    }

    /// Platoon p's manoeuvres after a step: what the network shows them, and their state.
    fn conduct(&mut self, p: usize, t: f64, all: &[VehicleRow]) -> anyhow::Result<()> {
        let m = &self.platoons[p];
        let Some(c) = &m.conductor else {
            return Ok(());
        };
        let ahead: Vec<String> = m.rows[1..]
            .iter()
            .map(|&r| all[r].leader_id.clone())
            .collect();
        let probe = c
            .probe()
            .map(|(lane, who)| (lane, who.iter().map(|&i| m.ids[i].clone()).collect()));
        let args: ViewArgs = (m.ids.clone(), ahead.clone(), c.cutters(), probe);
        let start = std::time::Instant::now();
        let seen = Python::attach(|py| -> anyhow::Result<ManoeuvreView> {
            let out = self
                .bridge
                .bind(py)
                .call_method1("manoeuvre_view", args)
                .context("SUMO bridge manoeuvre_view")?;
            Ok(out.extract()?)
        });
        self.python_s += start.elapsed().as_secs_f64();
        let (lanes, speeds, cutters, lane_clear) = seen?;
        let lane = |l: i64| u32::try_from(l).ok();
        let lanes: Vec<Option<u32>> = lanes.into_iter().map(lane).collect();
        let cutters: Vec<Option<u32>> = cutters.into_iter().map(lane).collect();
        let m = &mut self.platoons[p];
        let gaps_m: Vec<f64> = m.rows[1..].iter().map(|&r| all[r].leader_gap_m).collect();
        let positions_m: Vec<f64> = m
            .rows
            .iter()
            .zip(&m.initial_position_m)
            .map(|(&r, p0)| p0 + all[r].odometer_m)
            .collect();
        let speeds_mps: Vec<f64> = m.rows.iter().map(|&r| all[r].speed_mps).collect();
        let accels_mps2: Vec<f64> = m.rows.iter().map(|&r| all[r].accel_mps2).collect();
        let target_speeds_mps: Vec<f64> = ahead
            .iter()
            .zip(&speeds)
            .map(|(a, &foreign)| match m.ids.iter().position(|id| id == a) {
                Some(j) => all[m.rows[j]].speed_mps,
                None => foreign,
            })
            .collect();
        m.foreign_speed_mps = speeds;
        let c = m.conductor.as_mut().expect("checked above");
        c.observe(&View {
            time_s: t,
            ahead: &ahead,
            gaps_m: &gaps_m,
            target_speeds_mps: &target_speeds_mps,
            lanes: &lanes,
            positions_m: &positions_m,
            speeds_mps: &speeds_mps,
            accels_mps2: &accels_mps2,
            cutters: &cutters,
            lane_clear,
        });
        // A joiner that is in: its plant starts where SUMO's driver left the car, and its
        // actuator's delay line holds the force that keeps the car's acceleration (eq. Model).
        for i in c.captured() {
            let r = &all[m.rows[i]];
            let plant = &mut m.plants.followers[i - 1];
            plant.state = [positions_m[i], r.speed_mps, r.accel_mps2].into();
            let hidden = plant.hidden(t);
            m.commands
                .hold(i - 1, -hidden.drift_mps3 / hidden.input_gain);
        }
        Ok(())
    }

    /// Carries out every platoon's manoeuvre actions before the next step.
    fn act(&mut self) -> anyhow::Result<()> {
        let mut todo = Vec::new();
        for m in &mut self.platoons {
            let Some(c) = &mut m.conductor else { continue };
            for a in c.take_actions() {
                let id = |i: usize| m.ids[i].clone();
                todo.push(match a {
                    Action::Insert {
                        vehicle_id,
                        vehicle_type,
                        lane,
                        ahead,
                        behind,
                    } => ActionArgs::Insert((
                        "insert",
                        vehicle_id,
                        vehicle_type,
                        lane,
                        id(ahead),
                        id(behind),
                    )),
                    Action::ChangeLane { vehicle, lane } => {
                        let vid = match vehicle {
                            Target::Platoon(i) => id(i),
                            Target::Car(c) => c,
                        };
                        ActionArgs::Lane(("change_lane", vid, lane))
                    }
                    Action::Release { vehicle, exit_edge } => {
                        ActionArgs::Release(("release", id(vehicle), exit_edge.unwrap_or_default()))
                    }
                    Action::Drive { vehicle, speed_mps } => {
                        ActionArgs::Drive(("drive", id(vehicle), speed_mps))
                    }
                    Action::Capture { vehicle } => ActionArgs::Capture(("capture", id(vehicle))),
                });
            }
        }
        if todo.is_empty() {
            return Ok(());
        }
        let start = std::time::Instant::now();
        let done = Python::attach(|py| -> anyhow::Result<()> {
            let list = pyo3::types::PyList::empty(py);
            for a in todo {
                match a {
                    ActionArgs::Insert(t) => list.append(t)?,
                    ActionArgs::Lane(t) => list.append(t)?,
                    ActionArgs::Release(t) => list.append(t)?,
                    ActionArgs::Drive(t) => list.append(t)?,
                    ActionArgs::Capture(t) => list.append(t)?,
                }
            }
            self.bridge
                .bind(py)
                .call_method1("act", (list,))
                .map_err(|e| anyhow!("SUMO bridge act: {e}"))?;
            Ok(())
        });
        self.python_s += start.elapsed().as_secs_f64();
        done
    }

    /// In sumo-gui: colours every follower by the spacing error its command reports (none for a
    /// vehicle that is not a member).
    fn paint(&mut self, commands: &[Vec<Command>]) -> anyhow::Result<()> {
        let step = self.step;
        for (m, c) in self.platoons.iter().zip(commands) {
            if !m.departed(step) {
                continue;
            }
            let errors: Vec<Option<f64>> = c
                .iter()
                .map(|c| (c.status != CommandStatus::NotMember).then_some(c.spacing_error_m))
                .collect();
            let args = (m.ids[1..].to_vec(), errors);
            Python::attach(|py| self.bridge.bind(py).call_method1("paint", args).map(|_| ()))
                .context("SUMO bridge paint")?;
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

    /// One SUMO step, inserting the platoons that depart in it (they are in from the next
    /// step on): their CC laws are selected and their rows found once they are in.
    fn step_and_depart(
        &mut self,
        speeds: Vec<f64>,
        ids: Vec<String>,
        feeds: Vec<CcFeed>,
    ) -> anyhow::Result<StepResult> {
        let next = self.step + 1;
        let departing: Vec<usize> = (0..self.platoons.len())
            .filter(|&p| self.platoons[p].depart_step == next)
            .collect();
        if departing.is_empty() {
            return self.call("step", (speeds, ids, feeds));
        }
        let specs: Vec<Py<PyAny>> = Python::attach(|py| {
            departing
                .iter()
                .filter_map(|&p| self.platoons[p].departure.as_ref().map(|d| d.clone_ref(py)))
                .collect()
        });
        let names: Vec<&str> = departing
            .iter()
            .map(|&p| self.platoons[p].name.as_deref().unwrap_or("?"))
            .collect();
        let at = next as f64 * self.control_period_s;
        let context = format!("platoon {} departing at {at} s", names.join(", "));
        let out = self
            .call("step", (speeds, ids, feeds, specs))
            .context(context.clone())?;
        let watched: Vec<String> = Python::attach(|py| -> anyhow::Result<_> {
            let bridge = self.bridge.bind(py);
            for &p in &departing {
                self.platoons[p].configure_cc(py, bridge)?;
            }
            Ok(bridge.getattr("watch")?.extract()?)
        })
        .context(context)?;
        for &p in &departing {
            let m = &mut self.platoons[p];
            m.departure = None;
            m.check_in(&watched, &mut self.cc_count)?;
        }
        Ok(out)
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

impl SumoPlatoon {
    /// This platoon's observation from its rows among `all` (the bridge's) and its CC followers'
    /// accelerations.
    fn fill(
        &mut self,
        step: u64,
        t: f64,
        all: &[VehicleRow],
        cc_accel_mps2: &[f64],
        o: &mut Observation,
    ) {
        let own = &self.rows;
        let row = |i: usize| &all[own[i]];
        let rows = || own.iter().map(|&r| &all[r]);
        o.truth.vehicles.extend(
            rows()
                .zip(&self.initial_position_m)
                .map(|(r, p0)| VehicleTruth {
                    present: r.present,
                    position_m: p0 + r.odometer_m,
                    speed_mps: r.speed_mps,
                    accel_mps2: r.accel_mps2,
                }),
        );
        let member = |i: usize| i == 0 || self.conductor.as_ref().is_none_or(|c| c.member(i));
        o.finished = rows().enumerate().any(|(i, r)| !r.present && member(i));
        // An on-board accelerometer reads the plant; SUMO's value is the mean over the last step.
        // A follower that SUMO's CC model drives has no plant of ours: SUMO's value it is.
        let plant_accel = std::iter::once(self.plants.leader.as_ref().map(|l| l.state[2])).chain(
            self.plants
                .followers
                .iter()
                .zip(&self.in_world)
                .zip(1..)
                .map(|((f, cc), i)| (!cc && member(i)).then_some(f.state[2])),
        );
        let accel: Vec<f64> = rows()
            .zip(plant_accel)
            .map(|(r, plant)| match (self.accel_sensor, plant) {
                (AccelSensor::Plant, Some(a)) => a,
                _ => r.accel_mps2,
            })
            .collect();
        if self.leader_broadcasts {
            let b = leader_broadcast(step, row(0).speed_mps, accel[0]);
            o.sensed.broadcasts.push(b);
        }
        // A CC follower's controller acceleration of step k - 1 is known only now: its broadcast
        // carries the step-(k - 1) data, stamped k - 1, so receivers hold it from step k on.
        // At its first step (k = 0) a platoon's CC accelerations are not reported yet: none is read.
        for (j, (c, prev)) in self.cc.iter().zip(&mut self.cc_previous).enumerate() {
            if self.radio_on && step > 0 {
                o.sensed.broadcasts.push(V2v {
                    vehicle: c.follower as u32,
                    seq: step - 1,
                    speed_mps: prev.0,
                    accel_mps2: prev.1,
                    desired_accel_mps2: cc_accel_mps2[j],
                });
            }
            *prev = (row(c.follower).speed_mps, accel[c.follower]);
        }
        for (i, f) in self.plants.followers.iter().enumerate() {
            let own = row(i + 1);
            let preceding_speed_mps = match self.radar_target_speed(i + 1, all) {
                Some(v) => v,
                None => {
                    if own.present && member(i + 1) && (row(i).present || self.conductor.is_some())
                    {
                        o.events.push(WorldEvent::LostPredecessor {
                            follower: i as u32 + 1,
                            seen: (!own.leader_id.is_empty()).then(|| own.leader_id.clone()),
                        });
                        o.finished = true;
                    }
                    row(i).speed_mps
                }
            };
            o.truth.measurements.push(Measurement {
                seq: step,
                time_s: t,
                speed_mps: own.speed_mps,
                accel_mps2: accel[i + 1],
                preceding_speed_mps,
                gap_m: own.leader_gap_m,
                missing: Missing::NONE,
            });
            o.truth.hidden.push(f.hidden(t));
        }
        self.sensors
            .read(&o.truth.measurements, &mut o.sensed.measurements);
        if let Some(c) = &mut self.conductor {
            o.sensed.links.extend_from_slice(c.links());
            o.events.extend(c.take_events());
        }
    }

    /// The speed of what follower i's radar is locked on: its predecessor in a fixed platoon;
    /// with manoeuvres, whatever SUMO says is ahead (a member, or a car of the traffic). None
    /// when the radar sees something else, or nothing.
    fn radar_target_speed(&self, i: usize, all: &[VehicleRow]) -> Option<f64> {
        let target = &all[self.rows[i]].leader_id;
        if *target == self.ids[i - 1] {
            return Some(all[self.rows[i - 1]].speed_mps);
        }
        self.conductor.as_ref()?;
        if target.is_empty() {
            return None;
        }
        if let Some(j) = self.ids.iter().position(|id| id == target) {
            return Some(all[self.rows[j]].speed_mps);
        }
        let v = self.foreign_speed_mps[i - 1];
        (v >= 0.0).then_some(v)
    }

    /// The beacons each CC follower is fed before the step: what it holds from the senders it reads.
    fn cc_feeds(
        &mut self,
        step: u64,
        control_period_s: f64,
        commands: &[Command],
        sensed: &super::Sensed,
        out: &mut Vec<CcFeed>,
    ) {
        if !self.radio_on {
            return;
        }
        self.mailbox.receive_before_step(step, &sensed.broadcasts);
        let beacon = |v: V2v| {
            (
                v.speed_mps,
                v.accel_mps2,
                v.desired_accel_mps2,
                v.seq as f64 * control_period_s,
            )
        };
        for c in &self.cc {
            let inbox = self.mailbox.inbox(c.follower, c.v2v);
            let id = self.ids[c.follower].clone();
            out.push((id, inbox.predecessor.map(beacon), inbox.leader.map(beacon)));
        }
        let in_world = &self.in_world;
        self.mailbox.receive_after_step(
            step,
            &sensed.broadcasts,
            &sensed.measurements,
            commands,
            |i| !in_world[i - 1],
        );
    }
}

/// A CC follower's feed for platoon_bridge: its id and the beacons it holds from its predecessor and leader.
type CcFeed = (String, Option<Beacon>, Option<Beacon>);

impl World for SumoWorld {
    fn observe(&mut self) -> anyhow::Result<()> {
        if let Some(reason) = self.aborted.take() {
            let t = self.time();
            for o in &mut self.obs {
                o.reset(self.step, t);
                o.finished = true;
            }
            self.obs[0].events.push(WorldEvent::Aborted { reason });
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
        let step = self.step;
        let mut slot = 0;
        let mut feeds = Vec::new();
        for (p, (m, o)) in self.platoons.iter_mut().zip(&mut self.obs).enumerate() {
            if !m.departed(step) {
                // Not in the network yet: SUMO is given none of its speeds.
                for _ in &m.driven_index {
                    self.driven_speeds[slot] = -1.0;
                    slot += 1;
                }
                continue;
            }
            let (k, t) = m.clock(step, self.control_period_s);
            let c = &mut commands[p];
            let forces = m.commands.forces(c, &mut o.applied);
            m.plants.advance(forces, t)?;
            for &i in &m.driven_index {
                // Index 0 is the leader, which is driven only when it is virtual (it has a plant).
                let v = match i {
                    0 => {
                        m.plants
                            .leader
                            .as_ref()
                            .expect("a driven leader is virtual")
                            .state[1]
                    }
                    i => m.plants.followers[i - 1].state[1],
                };
                let released = i > 0 && m.conductor.as_ref().is_some_and(|c| !c.member(i));
                if released {
                    self.driven_speeds[slot] = -1.0;
                    slot += 1;
                    continue;
                }
                if v < 0.0 {
                    self.aborted = Some(format!(
                        "{}'s plant speed went negative ({v:.4} m/s); SUMO cannot drive it backwards",
                        m.ids[i]
                    ));
                    return Ok(());
                }
                self.driven_speeds[slot] = v;
                slot += 1;
            }
            m.cc_feeds(k, self.control_period_s, c, &o.sensed, &mut feeds);
        }
        self.act()?;
        // A vehicle handed to SUMO's driver (-1.0 above) is not set any more.
        let (speeds, ids): (Vec<f64>, Vec<String>) = if self.driven_speeds.contains(&-1.0) {
            self.driven_speeds
                .iter()
                .zip(&self.driven)
                .filter(|(v, _)| **v >= 0.0)
                .map(|(v, id)| (*v, id.clone()))
                .unzip()
        } else {
            (self.driven_speeds.clone(), self.driven.clone())
        };
        let out = self.step_and_depart(speeds, ids, feeds)?;
        for (p, (m, o)) in self.platoons.iter().zip(&mut self.obs).enumerate() {
            if !m.departed(step) {
                continue;
            }
            let own_cc = &out.cc_accel_mps2[m.first_cc..m.first_cc + m.cc.len()];
            for (c, u) in m.cc.iter().zip(own_cc) {
                let meas = &o.truth.measurements[c.follower - 1];
                let command = c.command(meas, *u, &m.nominal);
                o.applied[c.follower - 1].force_n = command.force_n;
                // What the transport said about gain requests for this follower stays.
                let placeholder = commands[p][c.follower - 1];
                commands[p][c.follower - 1] = Command {
                    gain_edit: placeholder.gain_edit,
                    gain_requests_overflowed: placeholder.gain_requests_overflowed,
                    ..command
                };
            }
        }
        self.pending = Some(out);
        if self.paint_every.is_some_and(|k| step.is_multiple_of(k)) {
            self.paint(commands)?;
        }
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
