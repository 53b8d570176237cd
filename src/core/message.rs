//! The messages shared by core, transport and recorder: one definition each.

use serde::{Deserialize, Serialize};

/// One follower's on-board measurement at a control instant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measurement {
    /// Control step index k; the command for this measurement carries the same number.
    pub seq: u64,
    /// Simulation time of the sample, s.
    pub time_s: f64,
    /// Own speed, m/s.
    pub speed_mps: f64,
    /// Own acceleration, m/s^2.
    pub accel_mps2: f64,
    /// Speed of the preceding vehicle (radar), m/s.
    pub preceding_speed_mps: f64,
    /// Bumper-to-bumper gap to the preceding vehicle (radar), m.
    pub gap_m: f64,
}

impl Measurement {
    /// True when every field is a finite number.
    pub fn is_finite(&self) -> bool {
        [
            self.time_s,
            self.speed_mps,
            self.accel_mps2,
            self.preceding_speed_mps,
            self.gap_m,
        ]
        .iter()
        .all(|x| x.is_finite())
    }
}

/// Data the preceding vehicle communicates over V2V (not an on-board sensor).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct V2v {
    /// Control step index k of the sender's sample.
    pub seq: u64,
    /// The preceding vehicle's acceleration, m/s^2.
    pub accel_mps2: f64,
}

/// What became of a command: computed, held after a rejected input, or a transport fallback.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandStatus {
    /// Computed from this step's measurement.
    Ok,
    /// The input was non-finite or incomplete; the previous force is held.
    HeldBadInput,
    /// The command missed the transport deadline; the previous force is held.
    HeldLate,
}

impl CommandStatus {
    /// Name used in traces.
    pub fn as_str(self) -> &'static str {
        match self {
            CommandStatus::Ok => "ok",
            CommandStatus::HeldBadInput => "held_bad_input",
            CommandStatus::HeldLate => "held_late",
        }
    }
}

/// A follower's command with its diagnostics.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Command {
    /// Step index of the measurement this answers.
    pub seq: u64,
    /// Traction force command u, N.
    pub force_n: f64,
    /// The observer's estimate of the unmodelled dynamics, m/s^3 (ESO controllers only).
    pub unmodelled_estimate_mps3: Option<f64>,
    /// Whether the event trigger fired at this step (ESO controllers only).
    pub triggered: bool,
    /// How the command came about.
    pub status: CommandStatus,
}
