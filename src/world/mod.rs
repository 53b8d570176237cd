//! Worlds own the truth: every vehicle's plant and the road. A world measures and applies;
//! nothing else writes vehicle state.

pub mod plants;
pub mod pure;
pub mod sumo;

use crate::core::{Measurement, V2v};

/// What is true of one vehicle at a sample (not what its controller sees).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleTruth {
    pub present: bool,
    /// Distance along the route, m.
    pub position_m: f64,
    pub speed_mps: f64,
    pub accel_mps2: f64,
}

/// The unmodelled dynamics of a follower, split so q = drift + (b - b_hat) u (eq. q_i).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HiddenDynamics {
    pub drift_mps3: f64,
    /// b = 1/(m tau), 1/kg/s.
    pub input_gain: f64,
}

/// A safety event reported by the world.
#[derive(Clone, Debug, PartialEq)]
pub enum WorldEvent {
    Collision {
        collider: String,
        victim: String,
    },
    Teleport {
        vehicle: String,
    },
    Arrived {
        vehicle: String,
    },
    Removed {
        vehicle: String,
    },
    /// The world cannot continue (e.g. a plant would drive backwards on a road).
    Aborted {
        reason: String,
    },
}

/// Everything a world reports at one control instant.
#[derive(Clone, Debug, Default)]
pub struct Observation {
    pub step: u64,
    pub time_s: f64,
    /// Index 0 is the leader, i is follower i.
    pub vehicles: Vec<VehicleTruth>,
    /// Follower i's measurement at index i - 1.
    pub measurements: Vec<Measurement>,
    /// What follower i's predecessor broadcasts, at index i - 1.
    pub v2v: Vec<V2v>,
    pub hidden: Vec<HiddenDynamics>,
    /// Events since the previous observation.
    pub events: Vec<WorldEvent>,
    /// True when the run cannot go on (e.g. the leader left the network).
    pub finished: bool,
}

impl Observation {
    /// Empties every list for a new sample at step k, time t, keeping the allocations.
    pub fn reset(&mut self, step: u64, time_s: f64) {
        self.step = step;
        self.time_s = time_s;
        self.vehicles.clear();
        self.measurements.clear();
        self.v2v.clear();
        self.hidden.clear();
        self.events.clear();
    }
}

/// A simulated world stepped at the control period.
pub trait World {
    /// The state at the current step.
    fn observe(&mut self) -> anyhow::Result<&Observation>;
    /// Holds each follower's force (N) for one control period and advances to the next step.
    fn apply(&mut self, forces_n: &[f64]) -> anyhow::Result<()>;
    /// Short name for summaries ("pure", "sumo").
    fn backend(&self) -> &'static str;
    /// Releases external resources; called once, also after an error or Ctrl-C.
    fn close(&mut self) {}
}
