//! One platoon of the SUMO network: its plants and on-board devices, where its rows are among
//! the bridge's, and its checks against what SUMO loaded before it is put into the network.

use std::path::{Path, PathBuf};

use anyhow::Context;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::shapes::{loaded, route_start, vtype};
use crate::core::lower_level::NominalVehicle;
use crate::core::mailbox::Mailbox;
use crate::scenario::file::SumoSection;
use crate::scenario::{LeaderSpec, Scenario};
use crate::world::actuator::CommandPath;
use crate::world::in_world::{cc_followers, CcFollower};
use crate::world::manoeuvres::Conductor;
use crate::world::plants::Plants;
use crate::world::python::bridge_error;
use crate::world::sensors::Sensors;
use crate::world::sumo_check;

/// Speed at which SUMO's CC cruise controller would take over: above any platoon speed, m/s.
const CC_CRUISE_SPEED_MPS: f64 = 50.0;

/// One platoon of the network: its plants and on-board devices, and where its rows are.
pub(super) struct SumoPlatoon {
    pub(super) plants: Plants,
    pub(super) commands: CommandPath,
    pub(super) sensors: Sensors,
    /// Watched ids: the leader, then followers f1..fN.
    pub(super) ids: Vec<String>,
    /// Indices in `ids` of the vehicles whose speed Rust sets: a virtual leader and every
    /// follower not driven by SUMO's CC model.
    pub(super) driven_index: Vec<usize>,
    /// Followers driven by SUMO's CC model.
    pub(super) cc: Vec<CcFollower>,
    /// Whether follower i (index i - 1) is driven by SUMO's CC model.
    pub(super) in_world: Vec<bool>,
    /// V2V as the CC followers hold it, when the platoon's radio is on.
    pub(super) mailbox: Mailbox,
    pub(super) radio_on: bool,
    pub(super) nominal: NominalVehicle,
    pub(super) initial_position_m: Vec<f64>,
    /// Its `[sumo]` section: where it enters the network and what its accelerometer reads.
    pub(super) sumo: SumoSection,
    pub(super) leader_broadcasts: bool,
    /// Each CC follower's speed and acceleration at the previous sample (its next broadcast's).
    pub(super) cc_previous: Vec<(f64, f64)>,
    /// Each vehicle's row among the bridge's rows (SUMO leaders are watched first); empty
    /// until it departs.
    pub(super) rows: Vec<usize>,
    /// Its first CC follower in the bridge's CC list, once it has departed.
    pub(super) first_cc: usize,
    /// The world step it enters at; before it, its vehicles are not in the network.
    pub(super) depart_step: u64,
    /// Its vehicles for `Bridge.step`, until it departs (None for a platoon in from the start).
    pub(super) departure: Option<Py<PyAny>>,
    /// Its scenario file, for errors.
    pub(super) path: PathBuf,
    /// Its name in the fleet, for errors.
    pub(super) name: Option<String>,
    /// Its manoeuvres, when it has any.
    pub(super) conductor: Option<Conductor>,
    /// Follower i's radar target's speed at index i - 1 when that is a car SUMO drives that is
    /// not watched (a cut-in), m/s; None: watched, or none.
    pub(super) foreign_speed_mps: Vec<Option<f64>>,
}

impl SumoPlatoon {
    pub(super) fn new(s: &Scenario, sumo: &SumoSection) -> Self {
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
        let ids_for_conductor = ids.clone();
        Self {
            cc_previous: vec![(0.0, 0.0); cc.len()],
            cc,
            in_world,
            mailbox: Mailbox::new(n),
            radio_on: s.radio_on(),
            nominal: s.vehicles.nominal,
            ids,
            driven_index,
            plants,
            commands: CommandPath::new(s),
            sensors: Sensors::new(&s.realism.sensors, n, s.run.seed),
            initial_position_m: (0..=n).map(|i| s.initial(i)[0]).collect(),
            sumo: sumo.clone(),
            leader_broadcasts: s.leader_broadcasts,
            rows: Vec::new(),
            first_cc: 0,
            depart_step: s.depart_step,
            departure: None,
            path: s.path.clone(),
            name: s.platoon.clone(),
            conductor: (!s.sections.manoeuvres.is_empty()).then(|| {
                let spacing_m = s.followers.iter().map(|f| f.spacing_m).collect();
                Conductor::new(
                    &s.sections.manoeuvres,
                    ids_for_conductor,
                    spacing_m,
                    s.control_period_s,
                )
            }),
            foreign_speed_mps: vec![None; n],
        }
    }

    /// Checks the platoon against what SUMO loaded and watches its SUMO leader; returns its
    /// vehicles for `add_platoons`.
    pub(super) fn prepare<'py>(
        &self,
        py: Python<'py>,
        bridge: &Bound<'py, PyAny>,
        s: &Scenario,
        cfg: &Path,
    ) -> anyhow::Result<Bound<'py, PyAny>> {
        let sumo = &self.sumo;
        let check = self.check(s, cfg);
        check_network(bridge, s, &check)?;
        let depart = |i: usize| {
            let x = s.initial(i);
            (
                self.ids[i].clone(),
                x[0] + sumo.position_offset_m,
                x[1],
                departure_lane(s, i).unwrap_or(sumo.lane),
            )
        };
        let n = s.follower_count();
        let vehicles: Vec<_> = if self.plants.leader.is_some() {
            (0..=n).map(depart).collect()
        } else {
            self.add_sumo_leader(py, bridge, s, &check)?;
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

    /// Watches the SUMO leader, once it has departed, and checks its vType.
    fn add_sumo_leader(
        &self,
        py: Python<'_>,
        bridge: &Bound<'_, PyAny>,
        s: &Scenario,
        check: &sumo_check::Check,
    ) -> anyhow::Result<()> {
        let fail = |e: PyErr| bridge_error(py, e, &s.path, "leader.vehicle_id");
        let leader_id = &self.ids[0];
        bridge
            .call_method1("add_sumo_leader", (leader_id,))
            .map_err(fail)?;
        let leader = bridge
            .call_method1("vehicle_type_of", (leader_id,))
            .map_err(fail)?;
        check.leader(&vtype(&leader)?)?;
        Ok(())
    }

    /// Once its vehicles are in the network: where its rows are among the `watched` ids, and
    /// where its CC followers' accelerations start among the `cc_count` configured so far.
    pub(super) fn check_in(
        &mut self,
        watched: &[String],
        cc_count: &mut usize,
    ) -> anyhow::Result<()> {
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
    pub(super) fn departed(&self, step: u64) -> bool {
        step >= self.depart_step
    }

    /// Its own step and time at world step `step` (it counts from its departure), s.
    pub(super) fn clock(&self, step: u64, control_period_s: f64) -> (u64, f64) {
        let k = step - self.depart_step;
        (k, k as f64 * control_period_s)
    }

    fn check<'a>(&'a self, s: &'a Scenario, cfg: &'a Path) -> sumo_check::Check<'a> {
        sumo_check::Check {
            scenario: s,
            sumo: &self.sumo,
            config: cfg,
            uses_cc: !self.cc.is_empty(),
        }
    }

    /// Selects SUMO's CC law for each CC follower, once inserted.
    pub(super) fn configure_cc(
        &self,
        py: Python<'_>,
        bridge: &Bound<'_, PyAny>,
    ) -> anyhow::Result<()> {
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

/// Checks what SUMO loaded against the scenario: the route and vTypes, the start of the route,
/// and what its manoeuvres need of the network.
fn check_network(
    bridge: &Bound<'_, PyAny>,
    s: &Scenario,
    check: &sumo_check::Check,
) -> anyhow::Result<()> {
    let sumo = check.sumo;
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
    Ok(())
}

/// The edges the scenario's manoeuvres take vehicles to once they have left.
fn exit_edges(s: &Scenario) -> impl Iterator<Item = String> + '_ {
    let needs = s.sections.manoeuvres.iter().map(|m| m.spec().network());
    needs.filter_map(|n| n.exit_edge.map(str::to_string))
}

/// The lane follower i departs on when a manoeuvre says (a joiner drives on its own lane until
/// it joins).
fn departure_lane(s: &Scenario, i: usize) -> Option<u32> {
    let needs = s.sections.manoeuvres.iter().map(|m| m.spec().network());
    needs
        .filter_map(|n| n.departs_on)
        .find_map(|(f, lane)| (f == i).then_some(lane))
}
