//! trace.csv: one row per vehicle per step, with the measurement as sent and the command as applied.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use anyhow::Context;
use serde::{Deserialize, Serialize};

use crate::core::controller::LawKind;
use crate::core::{Command, CommandStatus};
use crate::error::InputError;
use crate::world::Observation;

/// One CSV row. Follower-only columns are empty for the leader.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceRow {
    pub step: u64,
    pub time_s: f64,
    /// 0 is the leader, i is follower i.
    pub vehicle: u32,
    /// The follower's law.
    pub law: Option<LawKind>,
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
}

/// One follower's time series, as summaries, plots and envelopes use them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FollowerSeries {
    pub law: Option<LawKind>,
    pub time_s: Vec<f64>,
    pub spacing_error_m: Vec<f64>,
    pub constant_spacing_error_m: Vec<f64>,
    pub gap_m: Vec<f64>,
    pub force_n: Vec<f64>,
    pub desired_accel_mps2: Vec<f64>,
    pub q_mps3: Vec<Option<f64>>,
    pub q_hat_mps3: Vec<Option<f64>>,
    pub triggered: Vec<bool>,
    pub held_commands: u64,
}

/// A run's followers in memory, built while recording or read back from trace.csv.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    pub followers: Vec<FollowerSeries>,
    pub steps: u64,
}

impl Trace {
    /// An empty trace for `n` followers.
    pub fn new(n: usize) -> Self {
        Self {
            followers: vec![FollowerSeries::default(); n],
            steps: 0,
        }
    }

    fn push(&mut self, r: &TraceRow) {
        if r.vehicle == 0 || !r.present {
            return;
        }
        let (Some(e), Some(e_c), Some(gap), Some(u), Some(a_des)) = (
            r.spacing_error_m,
            r.constant_spacing_error_m,
            r.gap_m,
            r.force_n,
            r.desired_accel_mps2,
        ) else {
            return;
        };
        let s = &mut self.followers[r.vehicle as usize - 1];
        s.law = r.law;
        s.time_s.push(r.time_s);
        s.spacing_error_m.push(e);
        s.constant_spacing_error_m.push(e_c);
        s.gap_m.push(gap);
        s.force_n.push(u);
        s.desired_accel_mps2.push(a_des);
        s.q_mps3.push(r.q_mps3);
        s.q_hat_mps3.push(r.q_hat_mps3);
        s.triggered.push(r.triggered.unwrap_or(false));
        if r.command_status.is_some_and(|c| c != CommandStatus::Ok) {
            s.held_commands += 1;
        }
    }

    /// Reads trace.csv; a malformed or truncated file is an input error.
    pub fn from_csv(path: &Path) -> Result<Self, InputError> {
        let mut reader = csv::Reader::from_path(path)
            .map_err(|e| InputError::new(path, "(file)", format!("cannot read: {e}")))?;
        let mut rows = Vec::new();
        for (i, row) in reader.deserialize::<TraceRow>().enumerate() {
            let row = row.map_err(|e| {
                InputError::new(path, format!("row {}", i + 2), format!("malformed: {e}"))
            })?;
            let numbers = [row.time_s, row.position_m, row.speed_mps, row.accel_mps2];
            if numbers.iter().any(|x| !x.is_finite()) {
                return Err(InputError::new(
                    path,
                    format!("row {}", i + 2),
                    "non-finite value",
                ));
            }
            rows.push(row);
        }
        let n = rows.iter().map(|r| r.vehicle).max().ok_or_else(|| {
            InputError::new(path, "(file)", "has no rows: the run recorded nothing")
        })? as usize;
        let vehicles = n as u64 + 1;
        if !(rows.len() as u64).is_multiple_of(vehicles) {
            return Err(InputError::new(
                path,
                "(file)",
                format!(
                    "truncated: {} rows is not a whole number of steps of {vehicles} vehicles",
                    rows.len()
                ),
            ));
        }
        let mut trace = Trace::new(n);
        for (i, r) in rows.iter().enumerate() {
            let (step, vehicle) = (i as u64 / vehicles, i as u64 % vehicles);
            if r.step != step || r.vehicle as u64 != vehicle {
                return Err(InputError::new(
                    path,
                    format!("row {}", i + 2),
                    format!(
                        "expected step {step} vehicle {vehicle}, found step {} vehicle {}: rows missing or out of order",
                        r.step, r.vehicle
                    ),
                ));
            }
            trace.push(r);
        }
        trace.steps = rows.len() as u64 / vehicles;
        Ok(trace)
    }
}

/// What the recorder needs to know of each follower beyond its measurement and command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowerRecord {
    pub law: LawKind,
    /// The law's b_hat, when it has an ESO: the recorder then reports q = drift + (b - b_hat) u.
    pub b_hat: Option<f64>,
    /// r_i minus the predecessor's length, m: the reference of the constant-spacing error.
    pub constant_gap_m: f64,
}

/// Writes trace.csv as the run goes and keeps the in-memory trace; a write error fails the run.
pub struct Recorder {
    writer: csv::Writer<BufWriter<File>>,
    followers: Vec<FollowerRecord>,
    pub trace: Trace,
    row: TraceRow,
}

impl Recorder {
    /// Creates `path` for the given followers, in follower order.
    pub fn create(path: &Path, followers: Vec<FollowerRecord>) -> anyhow::Result<Self> {
        let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
        Ok(Self {
            // Every field is a number, a bool or a snake_case name: nothing ever needs quoting.
            writer: csv::WriterBuilder::new()
                .quote_style(csv::QuoteStyle::Never)
                .from_writer(BufWriter::with_capacity(1 << 20, file)),
            trace: Trace::new(followers.len()),
            followers,
            row: TraceRow {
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
            },
        })
    }

    /// Records step k: every vehicle's truth, every follower's measurement and applied command.
    pub fn record(&mut self, obs: &Observation, commands: &[Command]) -> anyhow::Result<()> {
        for (v, truth) in obs.truth.vehicles.iter().enumerate() {
            let r = &mut self.row;
            r.step = obs.step();
            r.time_s = obs.time_s();
            r.vehicle = v as u32;
            r.present = truth.present;
            r.position_m = truth.position_m;
            r.speed_mps = truth.speed_mps;
            r.accel_mps2 = truth.accel_mps2;
            if v > 0 {
                let (m, c, h, f) = (
                    &obs.sensed.measurements[v - 1],
                    &commands[v - 1],
                    &obs.truth.hidden[v - 1],
                    &self.followers[v - 1],
                );
                r.law = Some(f.law);
                r.speed_mps = m.speed_mps;
                r.accel_mps2 = m.accel_mps2;
                r.preceding_speed_mps = Some(m.preceding_speed_mps);
                r.gap_m = Some(m.gap_m);
                r.spacing_error_m = Some(c.spacing_error_m);
                r.constant_spacing_error_m = Some(m.gap_m - f.constant_gap_m);
                r.force_n = Some(c.force_n);
                r.desired_accel_mps2 = Some(c.desired_accel_mps2);
                r.q_mps3 = f
                    .b_hat
                    .map(|b_hat| h.drift_mps3 + (h.input_gain - b_hat) * c.force_n);
                r.q_hat_mps3 = c.unmodelled_estimate_mps3;
                r.triggered = Some(c.triggered);
                r.command_status = Some(c.status);
            } else {
                r.law = None;
                r.preceding_speed_mps = None;
                r.gap_m = None;
                r.spacing_error_m = None;
                r.constant_spacing_error_m = None;
                r.force_n = None;
                r.desired_accel_mps2 = None;
                r.q_mps3 = None;
                r.q_hat_mps3 = None;
                r.triggered = None;
                r.command_status = None;
            }
            self.writer.serialize(&*r).context("writing trace.csv")?;
            self.trace.push(r);
        }
        self.trace.steps += 1;
        Ok(())
    }

    /// Flushes trace.csv to disk.
    pub fn finish(&mut self) -> anyhow::Result<()> {
        self.writer.flush().context("flushing trace.csv")?;
        self.writer
            .get_ref()
            .get_ref()
            .sync_all()
            .context("syncing trace.csv")
    }
}
