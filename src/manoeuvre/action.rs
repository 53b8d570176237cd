//! What SUMO must do for the manoeuvres before the next step, typed: the SUMO world turns each
//! into the platoon_bridge class of its kind (src/world/sumo/act.rs, one conversion).

/// What SUMO must do before the next step.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Put car `vehicle_id` on `lane` beside the gap between platoon vehicles `ahead` and `behind`.
    Insert {
        vehicle_id: String,
        vehicle_type: String,
        lane: u32,
        ahead: usize,
        behind: usize,
    },
    /// Platoon vehicle or cut-in car to `lane`.
    ChangeLane { vehicle: Target, lane: u32 },
    /// Hand platoon vehicle i to SUMO's driver model, bound for `exit_edge` if given.
    Release {
        vehicle: usize,
        exit_edge: Option<String>,
    },
    /// SUMO's driver model drives platoon vehicle i (a joiner, the leader of a part) at
    /// `speed_mps`, safely, in lane.
    Drive { vehicle: usize, speed_mps: f64 },
    /// Platoon vehicle i (a joiner or a merging leader that is in) is driven by its plant from now on.
    Capture { vehicle: usize },
}

/// A vehicle an action concerns.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    Platoon(usize),
    Car(String),
}
