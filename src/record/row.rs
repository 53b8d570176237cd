//! One trace row, and the encoder every trace file format implements: what trace.csv
//! (record/trace.rs) and trace.parquet (record/parquet.rs) share.

use serde::{Deserialize, Serialize};

use crate::core::law::LawName;
use crate::core::{CommandStatus, Mode};

/// One CSV row. Follower-only columns are empty for the leader.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceRow {
    pub step: u64,
    pub time_s: f64,
    /// 0 is the leader, i is follower i.
    pub vehicle: u32,
    /// The follower's law.
    pub law: Option<LawName>,
    pub present: bool,
    pub position_m: f64,
    pub speed_mps: f64,
    pub accel_mps2: f64,
    pub preceding_speed_mps: Option<f64>,
    pub gap_m: Option<f64>,
    /// The error the law acts on, under its own spacing policy (as its command reports it).
    pub spacing_error_m: Option<f64>,
    /// gap minus (r_i minus the predecessor's length): the same figure for every law.
    pub constant_spacing_error_m: Option<f64>,
    pub force_n: Option<f64>,
    pub desired_accel_mps2: Option<f64>,
    /// True unmodelled dynamics q (eq. q_i), m/s^3.
    pub q_mps3: Option<f64>,
    /// The ESO's estimate q_hat, m/s^3.
    pub q_hat_mps3: Option<f64>,
    pub triggered: Option<bool>,
    pub command_status: Option<CommandStatus>,
    /// What the controller received from its sensors (empty: no sample), next to the truth above.
    pub received_gap_m: Option<f64>,
    pub received_preceding_speed_mps: Option<f64>,
    pub received_speed_mps: Option<f64>,
    pub received_accel_mps2: Option<f64>,
    /// The force the actuator gave the plant (the command's, delayed and limited), N.
    pub applied_force_n: Option<f64>,
    /// Whether an actuator limit changed the force.
    pub saturated: Option<bool>,
    /// Age of the predecessor's broadcast the law held, s (laws that read it, once one is held).
    pub v2v_age_s: Option<f64>,
    /// The law's mode, or the fallback while the controller is down.
    pub mode: Option<Mode>,
    /// The law's force the safety supervisor replaced, N (summary figures only: not a column).
    #[serde(skip)]
    pub supervised_from_n: Option<f64>,
}

impl TraceRow {
    /// The leader's row at step 0 with every follower-only column empty: a base to fill in.
    pub const BLANK: TraceRow = TraceRow {
        step: 0,
        time_s: 0.0,
        vehicle: 0,
        law: None,
        present: true,
        position_m: 0.0,
        speed_mps: 0.0,
        accel_mps2: 0.0,
        preceding_speed_mps: None,
        gap_m: None,
        spacing_error_m: None,
        constant_spacing_error_m: None,
        force_n: None,
        desired_accel_mps2: None,
        q_mps3: None,
        q_hat_mps3: None,
        triggered: None,
        command_status: None,
        received_gap_m: None,
        received_preceding_speed_mps: None,
        received_speed_mps: None,
        received_accel_mps2: None,
        applied_force_n: None,
        saturated: None,
        v2v_age_s: None,
        mode: None,
        supervised_from_n: None,
    };
}

/// One trace file's encoder, on the writer thread: it is handed the rows batch by batch.
pub(super) trait Encoder: Send {
    /// Encodes and writes `rows`.
    fn rows(&mut self, rows: &[TraceRow]) -> anyhow::Result<()>;
    /// Completes the file and returns the SHA-256 of its bytes, hex.
    fn finish(self: Box<Self>) -> anyhow::Result<String>;
}
