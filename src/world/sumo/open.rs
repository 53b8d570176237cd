//! Opening the SUMO world: every platoon checked against the others, SUMO started on their
//! .sumocfg, each platoon checked against what SUMO loaded, and those in from the start put in.

use std::collections::HashMap;
use std::path::Path;

use anyhow::Context;
use pyo3::prelude::*;

use super::act::ActionClasses;
use super::platoon::SumoPlatoon;
use super::SumoWorld;
use crate::error::InputError;
use crate::scenario::Scenario;
use crate::world::python::{bridge_error, import_bridge};
use crate::world::sumo_gui::{GuiOptions, PAINT_PERIOD_S};
use crate::world::Observation;

/// Which platoon, and which of its vehicles, a SUMO id is.
type Owners = HashMap<String, (usize, u32)>;

/// The watched ids and, for each platoon that departs later, its vehicles.
type SetUp = (Vec<String>, Vec<Option<Py<PyAny>>>);

/// The bridge, the action classes, and what `set_up` returned.
type Started = (
    Py<PyAny>,
    ActionClasses,
    Vec<String>,
    Vec<Option<Py<PyAny>>>,
);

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
        let mut members = Vec::with_capacity(platoons.len());
        for s in platoons {
            let Some(sumo) = &s.sections.sumo else {
                return Err(InputError::new(
                    &s.path,
                    "sumo",
                    "missing: `platoon run` needs a [sumo] section",
                )
                .into());
            };
            members.push(SumoPlatoon::new(s, sumo));
        }
        let owner = owners(platoons, &members)?;
        let (bridge, actions, watched, departures) = start(platoons, &members, gui)?;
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
            actions,
            driven_speeds: vec![None; driven.len()],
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
}

/// Each SUMO id's platoon and vehicle: no id in two platoons, and no cut-in car that is a
/// platoon's vehicle.
fn owners(platoons: &[Scenario], members: &[SumoPlatoon]) -> anyhow::Result<Owners> {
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
        for (k, m) in s.sections.manoeuvres.iter().enumerate() {
            let Some(car) = m.spec().network().car else {
                continue;
            };
            if let Some(&(q, i)) = owner.get(car.id) {
                let whose = if q == p { "this" } else { "another" };
                return Err(InputError::new(
                    &s.path,
                    format!("manoeuvres[{}].vehicle_id", k + 1),
                    format!(
                        "{:?} is vehicle {i} of {whose} platoon: name a new car",
                        car.id
                    ),
                )
                .into());
            }
        }
    }
    Ok(owner)
}

/// SUMO started on the first platoon's .sumocfg, with every platoon checked and those in from
/// the start inserted; on error SUMO is closed again.
fn start(
    platoons: &[Scenario],
    members: &[SumoPlatoon],
    gui: Option<&GuiOptions>,
) -> anyhow::Result<Started> {
    let (first, sumo) = (&platoons[0], &members[0].sumo);
    let cfg = first.dir().join(&sumo.config);
    Python::attach(|py| -> anyhow::Result<Started> {
        let module = import_bridge(py)?;
        let actions = ActionClasses::load(&module)?;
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
        match set_up(py, &bridge, platoons, members, gui, &cfg) {
            Ok((watched, later)) => Ok((bridge.unbind(), actions, watched, later)),
            Err(e) => {
                let _ = bridge.call_method0("close");
                Err(e)
            }
        }
    })
}

/// Everything SUMO knows is checked before a vehicle is inserted, and every platoon in from the
/// start is inserted in one step, so none moves before the last is in; a later one keeps its
/// vehicles for the step it departs in. Returns the watched ids and those vehicles.
fn set_up(
    py: Python<'_>,
    bridge: &Bound<'_, PyAny>,
    platoons: &[Scenario],
    members: &[SumoPlatoon],
    gui: Option<&GuiOptions>,
    cfg: &Path,
) -> anyhow::Result<SetUp> {
    let named = |s: &Scenario, e: anyhow::Error| match &s.platoon {
        Some(p) => e.context(format!("inserting platoon {p}")),
        None => e,
    };
    let mut now = Vec::with_capacity(members.len());
    let mut later = Vec::with_capacity(members.len());
    for (m, s) in members.iter().zip(platoons) {
        let spec = m.prepare(py, bridge, s, cfg).map_err(|e| named(s, e))?;
        if m.depart_step == 0 {
            now.push(spec);
            later.push(None);
        } else {
            later.push(Some(spec.unbind()));
        }
    }
    bridge
        .call_method1("add_platoons", (now,))
        .map_err(|e| bridge_error(py, e, &platoons[0].path, "platoon.initial_position_m"))?;
    for (m, s) in members.iter().zip(platoons) {
        if m.depart_step == 0 {
            m.configure_cc(py, bridge).map_err(|e| named(s, e))?;
        }
    }
    if gui.is_some() {
        bridge.call_method1("follow", (members[0].ids.clone(),))?;
    }
    Ok((bridge.getattr("watch")?.extract()?, later))
}
