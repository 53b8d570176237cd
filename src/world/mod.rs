//! Worlds own the truth: every vehicle's plant and the road. A world measures and applies;
//! nothing else writes vehicle state. What controllers may see (`Sensed`) is kept apart from the
//! truth, which goes to the recorder alone.

pub mod actuator;
pub mod event;
pub mod guard;
pub mod ideal_brake;
pub mod in_world;
pub mod manoeuvres;
pub mod plants;
pub mod pure;
pub mod python;
pub mod sensors;
pub mod sumo;
pub mod sumo_check;
pub mod sumo_gui;

use crate::core::{Link, Measurement, V2v};
pub use crate::manoeuvre::ManoeuvreState;
pub use event::{EventRecord, VehicleRef, WorldEvent};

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

/// What the vehicles' sensors and the world-side radios produce at one step: all a transport carries.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sensed {
    pub step: u64,
    pub time_s: f64,
    /// Follower i's measurement at index i - 1.
    pub measurements: Vec<Measurement>,
    /// Broadcasts sent on behalf of vehicles without a controller of ours, when the radio is on:
    /// the leader's of this step (its own sensor values) and those of followers whose law runs
    /// inside the world (stamped with the step whose command they carry).
    pub broadcasts: Vec<V2v>,
    /// Follower i's place in the platoon at index i - 1, when manoeuvres change it (else empty).
    pub links: Vec<Link>,
}

/// The truth at one step, for the recorder only.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Truth {
    /// Index 0 is the leader, i is follower i.
    pub vehicles: Vec<VehicleTruth>,
    /// What exact sensors would read: follower i's at index i - 1.
    pub measurements: Vec<Measurement>,
    /// Follower i's hidden dynamics at index i - 1.
    pub hidden: Vec<HiddenDynamics>,
}

/// Everything a world reports at one control instant.
#[derive(Clone, Debug, Default)]
pub struct Observation {
    pub sensed: Sensed,
    pub truth: Truth,
    /// Events since the previous observation.
    pub events: Vec<WorldEvent>,
    /// What each follower's actuator applied for this step's command, written by `apply`.
    pub applied: Vec<actuator::Applied>,
    /// True when the run cannot go on (e.g. the leader left the network).
    pub finished: bool,
    /// True before the platoon's departure (`Scenario::depart_step`): it is not in the world yet,
    /// nothing is measured, and it takes no commands. Its step and time count from its departure.
    pub waiting: bool,
}

impl Observation {
    /// Empties every list for a new sample at step k, time t, keeping the allocations.
    pub fn reset(&mut self, step: u64, time_s: f64) {
        self.sensed.step = step;
        self.sensed.time_s = time_s;
        self.sensed.measurements.clear();
        self.sensed.broadcasts.clear();
        self.sensed.links.clear();
        self.truth.vehicles.clear();
        self.truth.measurements.clear();
        self.truth.hidden.clear();
        self.applied.clear();
        self.events.clear();
        self.waiting = false;
    }

    /// Step index k.
    pub fn step(&self) -> u64 {
        self.sensed.step
    }

    /// Simulation time, s.
    pub fn time_s(&self) -> f64 {
        self.sensed.time_s
    }
}

/// The leader's broadcast at a step: its on-board speed and acceleration, sent on its behalf.
pub fn leader_broadcast(step: u64, speed_mps: f64, accel_mps2: f64) -> V2v {
    V2v {
        vehicle: 0,
        seq: step,
        speed_mps,
        accel_mps2,
        desired_accel_mps2: accel_mps2,
    }
}

/// A simulated world holding one or more platoons, stepped together at the control period.
pub trait World {
    /// Samples the current step of every platoon.
    fn observe(&mut self) -> anyhow::Result<()>;
    /// Each platoon's last sample, in fleet order; `apply` adds only what the actuators applied.
    fn observations(&self) -> &[Observation];
    /// Applies each platoon's commands (`commands[p]`, one per follower) for one control period
    /// and advances every platoon to the next step; an implausible command is replaced by the
    /// held one applied instead (`guard::CommandGuard`), the actuators act on the rest
    /// (`actuator::Actuators`), and for a follower whose law runs inside the world, the command
    /// that law applied is written.
    fn apply(&mut self, commands: &mut [Vec<crate::core::Command>]) -> anyhow::Result<()>;
    /// Short name for summaries ("pure", "sumo").
    fn backend(&self) -> &'static str;
    /// Releases external resources; called once, also after an error or Ctrl-C.
    fn close(&mut self) {}
}
