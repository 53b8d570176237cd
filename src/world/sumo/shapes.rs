//! What platoon_bridge returns, as Rust reads it: rows, events and the loaded files' facts.
//! A "none" of the bridge becomes an Option here, once.

use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::world::sumo_check;

/// What a follower's radar is locked on: SUMO's leader within 200 m, and the bumper gap to it, m.
#[derive(Clone, Debug)]
pub(super) struct RadarTarget {
    pub id: String,
    pub gap_m: f64,
}

/// One watched vehicle after a step: platoon_bridge.VehicleRow.
#[derive(Clone, Debug)]
pub(super) struct VehicleRow {
    pub present: bool,
    pub speed_mps: f64,
    pub accel_mps2: f64,
    pub odometer_m: f64,
    /// None: nothing within 200 m (the bridge's `("", -1.0)`).
    pub leader: Option<RadarTarget>,
}

/// What a radar reads as its gap with nothing ahead, m, as platoon_bridge reports it; the
/// measurement and the links carry it as any other gap.
pub(super) const NO_TARGET_GAP_M: f64 = -1.0;

impl VehicleRow {
    /// The radar target's id, if any.
    pub fn leader_id(&self) -> Option<&str> {
        self.leader.as_ref().map(|l| l.id.as_str())
    }

    /// The radar gap, m (`NO_TARGET_GAP_M` with nothing ahead).
    pub fn gap_m(&self) -> f64 {
        self.leader.as_ref().map_or(NO_TARGET_GAP_M, |l| l.gap_m)
    }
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
        let id: String = t.get_borrowed_item(8)?.extract()?;
        let leader = if id.is_empty() {
            None
        } else {
            let gap_m = t.get_borrowed_item(9)?.extract()?;
            Some(RadarTarget { id, gap_m })
        };
        Ok(Self {
            present: t.get_borrowed_item(0)?.extract()?,
            speed_mps: t.get_borrowed_item(1)?.extract()?,
            accel_mps2: t.get_borrowed_item(2)?.extract()?,
            odometer_m: t.get_borrowed_item(7)?.extract()?,
            leader,
        })
    }
}

/// A collision as platoon_bridge.Collision.
#[derive(Clone, Debug, FromPyObject)]
pub(super) struct Collision {
    pub collider: String,
    pub victim: String,
}

/// platoon_bridge.StepEvents.
#[derive(Clone, Debug, FromPyObject)]
pub(super) struct StepEvents {
    pub collisions: Vec<Collision>,
    pub teleports: Vec<String>,
    pub arrived: Vec<String>,
    pub removed: Vec<String>,
}

/// platoon_bridge.StepResult: what Bridge.step and Bridge.observe return.
#[derive(Clone, Debug, FromPyObject)]
pub(super) struct StepResult {
    pub rows: Vec<VehicleRow>,
    pub events: StepEvents,
    /// Per CC follower (in `SumoWorld::cc` order), the controller acceleration of the last step.
    pub cc_accel_mps2: Vec<f64>,
}

/// platoon_bridge.Bridge.manoeuvre_view: each platoon vehicle's lane (None: not in the
/// network), the speed of each radar target that is not watched (None: watched, or none), each
/// cut-in car's lane, and whether the probed lane has room (None: not asked).
pub(super) type ManoeuvreView = (
    Vec<Option<u32>>,
    Vec<Option<f64>>,
    Vec<Option<u32>>,
    Option<bool>,
);

/// platoon_bridge.Bridge.manoeuvre_view's arguments: the platoon's ids, each follower's radar
/// target, the cut-in cars, and the lane to probe with the vehicles that need room on it.
pub(super) type ViewArgs = (
    Vec<String>,
    Vec<Option<String>>,
    Vec<String>,
    Option<(u32, Vec<String>)>,
);

/// A beacon for platoon_bridge.cc.Broadcast: speed, acceleration, desired acceleration, time.
pub(super) type Beacon = (f64, f64, f64, f64);

/// A CC follower's feed for platoon_bridge: its id and the beacons it holds from its predecessor and leader.
pub(super) type CcFeed = (String, Option<Beacon>, Option<Beacon>);

/// platoon_bridge.VTypeFacts.
pub(super) fn vtype(t: &Bound<'_, PyAny>) -> anyhow::Result<sumo_check::VType> {
    let (id, length_m, min_gap_m, file) = t.extract()?;
    Ok(sumo_check::VType {
        id,
        length_m,
        min_gap_m,
        file,
    })
}

/// platoon_bridge.SumoFacts.
pub(super) fn loaded(f: &Bound<'_, PyAny>) -> anyhow::Result<sumo_check::Loaded> {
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

/// platoon_bridge.RouteStart.
pub(super) fn route_start(r: &Bound<'_, PyAny>) -> anyhow::Result<sumo_check::RouteStart> {
    let (edge, lane_lengths_m) = r.extract()?;
    Ok(sumo_check::RouteStart {
        edge,
        lane_lengths_m,
    })
}
