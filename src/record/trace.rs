//! trace.csv: one row per vehicle per step, with the measurement as sent and the command as applied.
//! Written as the run goes (every K-th step and the last) and streamed back; never held whole.

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::Path;

use anyhow::Context;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::core::controller::LawKind;
use crate::core::{Command, CommandStatus, Mode, SpacingPolicy};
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
    };
}

/// trace.csv as read back by streaming: its shape and digest, not its rows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Followers per step (0 for a trace without rows).
    pub followers: usize,
    /// Steps in the file.
    pub steps: u64,
    /// The last step's number.
    pub last_step: Option<u64>,
    /// SHA-256 of the file's bytes, hex.
    pub sha256: String,
}

/// Passes every byte read through SHA-256.
struct HashingReader<R> {
    inner: R,
    hasher: Sha256,
}

impl<R: Read> Read for HashingReader<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }
}

/// Checks that rows come as whole steps of every vehicle, in order, on the step grid.
struct Order {
    every: u64,
    vehicles: Option<u64>,
    step: Option<u64>,
    next_vehicle: u64,
    steps: u64,
    off_grid: bool,
}

impl Order {
    fn next(&mut self, path: &Path, line: usize, r: &TraceRow) -> Result<(), InputError> {
        let v = r.vehicle as u64;
        let expected = |step: u64, vehicle: u64| {
            InputError::new(
                path,
                format!("row {line}"),
                format!(
                    "expected step {step} vehicle {vehicle}, found step {} vehicle {}: rows missing or out of order",
                    r.step, r.vehicle
                ),
            )
        };
        match self.step {
            Some(step)
                if v == self.next_vehicle
                    && r.step == step
                    && self.vehicles.is_none_or(|n| v < n) => {}
            Some(step) if v == 0 && self.vehicles.is_none_or(|n| self.next_vehicle == n) => {
                self.vehicles = Some(self.next_vehicle);
                // Every `every`-th step, and the last step recorded wherever it falls.
                let grid = step + self.every;
                if self.off_grid || r.step <= step || r.step > grid {
                    return Err(expected(grid, 0));
                }
                self.off_grid = r.step != grid;
                self.step = Some(r.step);
                self.steps += 1;
            }
            Some(step) => {
                let full = self.vehicles.is_some_and(|n| self.next_vehicle == n);
                return Err(if full {
                    expected(step + self.every, 0)
                } else {
                    expected(step, self.next_vehicle)
                });
            }
            None if r.step == 0 && v == 0 => {
                self.step = Some(0);
                self.steps = 1;
            }
            None => return Err(expected(0, 0)),
        }
        self.next_vehicle = v + 1;
        Ok(())
    }
}

impl Trace {
    /// Reads trace.csv, checking its shape; a malformed or truncated file is an input error.
    pub fn from_csv(path: &Path) -> Result<Self, InputError> {
        Self::read(path, 1, |_| {})
    }

    /// Streams trace.csv row by row into `on_row`, checking that it holds whole steps 0,
    /// `every`, 2 `every`, ... (and the last step recorded); a malformed or truncated file is an
    /// input error. An empty file is a trace of no steps.
    pub fn read(
        path: &Path,
        every: u64,
        mut on_row: impl FnMut(&TraceRow),
    ) -> Result<Self, InputError> {
        let file = File::open(path)
            .map_err(|e| InputError::new(path, "(file)", format!("cannot read: {e}")))?;
        let mut hashing = HashingReader {
            inner: file,
            hasher: Sha256::new(),
        };
        let mut order = Order {
            every: every.max(1),
            vehicles: None,
            step: None,
            next_vehicle: 0,
            steps: 0,
            off_grid: false,
        };
        {
            let mut reader = csv::Reader::from_reader(&mut hashing);
            let mut row = csv::StringRecord::new();
            let headers = reader
                .headers()
                .map_err(|e| InputError::new(path, "(file)", format!("cannot read: {e}")))?
                .clone();
            let mut line = 1;
            loop {
                line += 1;
                let more = reader.read_record(&mut row).map_err(|e| {
                    InputError::new(path, format!("row {line}"), format!("malformed: {e}"))
                })?;
                if !more {
                    break;
                }
                let r: TraceRow = row.deserialize(Some(&headers)).map_err(|e| {
                    InputError::new(path, format!("row {line}"), format!("malformed: {e}"))
                })?;
                let numbers = [r.time_s, r.position_m, r.speed_mps, r.accel_mps2];
                if numbers.iter().any(|x| !x.is_finite()) {
                    return Err(InputError::new(
                        path,
                        format!("row {line}"),
                        "non-finite value",
                    ));
                }
                order.next(path, line, &r)?;
                on_row(&r);
            }
        }
        let vehicles = order.vehicles.unwrap_or(order.next_vehicle);
        if order.step.is_some() && order.next_vehicle != vehicles {
            return Err(InputError::new(
                path,
                "(file)",
                format!(
                    "truncated: the last step has {} of its {vehicles} vehicles",
                    order.next_vehicle
                ),
            ));
        }
        Ok(Self {
            followers: vehicles.saturating_sub(1) as usize,
            steps: order.steps,
            last_step: order.step,
            sha256: hex::encode(hashing.hasher.finalize()),
        })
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
    /// The law's spacing policy: `spacing_error_m` is the true gap's error under it.
    pub spacing: SpacingPolicy,
}

/// Passes every byte written through SHA-256.
struct HashingWriter<W> {
    inner: W,
    hasher: Sha256,
}

impl<W: Write> Write for HashingWriter<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Writes trace.csv as the run goes, every `every`-th step and the last, hashing what it writes;
/// it keeps only the current step's rows. A write error fails the run. Without a file it only
/// builds each step's rows.
pub struct Recorder {
    writer: Option<csv::Writer<HashingWriter<BufWriter<File>>>>,
    followers: Vec<FollowerRecord>,
    control_period_s: f64,
    every: u64,
    /// The current step's rows, and whether they are in the file.
    rows: Vec<TraceRow>,
    written: bool,
}

/// An upper bound on the bytes of one trace.csv row: 18 floats of at most 24 characters (the
/// shortest round-trip form), a u64 step, a u32 vehicle, the longest law, status and mode
/// names, three booleans and 25 commas and a newline.
pub const MAX_ROW_BYTES: u64 = 18 * 24 + 20 + 10 + 24 + 32 + 24 + 3 * 5 + 26;

impl Recorder {
    /// Creates `path` (when given) for the given followers, in follower order, recording every
    /// `every`-th step.
    pub fn create(
        path: Option<&Path>,
        followers: Vec<FollowerRecord>,
        control_period_s: f64,
        every: u64,
    ) -> anyhow::Result<Self> {
        let writer = match path {
            Some(path) => {
                let file =
                    File::create(path).with_context(|| format!("creating {}", path.display()))?;
                // Every field is a number, a bool or a snake_case name: nothing ever needs quoting.
                Some(
                    csv::WriterBuilder::new()
                        .quote_style(csv::QuoteStyle::Never)
                        .from_writer(HashingWriter {
                            inner: BufWriter::with_capacity(1 << 20, file),
                            hasher: Sha256::new(),
                        }),
                )
            }
            None => None,
        };
        let blank = TraceRow::BLANK;
        Ok(Self {
            writer,
            rows: vec![blank; followers.len() + 1],
            followers,
            control_period_s,
            every: every.max(1),
            written: true,
        })
    }

    /// Records step k: every vehicle's truth, every follower's measurement and applied command.
    /// Returns the step's rows, whether or not this step goes into the file.
    pub fn record(
        &mut self,
        obs: &Observation,
        commands: &[Command],
    ) -> anyhow::Result<&[TraceRow]> {
        for (v, truth) in obs.truth.vehicles.iter().enumerate() {
            let r = &mut self.rows[v];
            r.step = obs.step();
            r.time_s = obs.time_s();
            r.vehicle = v as u32;
            r.present = truth.present;
            r.position_m = truth.position_m;
            r.speed_mps = truth.speed_mps;
            r.accel_mps2 = truth.accel_mps2;
            if v > 0 {
                let i = v - 1;
                let (m, got, c, h, f) = (
                    &obs.truth.measurements[i],
                    &obs.sensed.measurements[i],
                    &commands[i],
                    &obs.truth.hidden[i],
                    &self.followers[i],
                );
                let applied = obs.applied.get(i);
                let u = applied.map_or(c.force_n, |a| a.force_n);
                let received = |x: f64, missing: bool| (!missing).then_some(x);
                r.law = Some(f.law);
                r.speed_mps = m.speed_mps;
                r.accel_mps2 = m.accel_mps2;
                r.preceding_speed_mps = Some(m.preceding_speed_mps);
                r.gap_m = Some(m.gap_m);
                r.spacing_error_m = Some(f.spacing.error_m(m.gap_m, m.speed_mps));
                r.constant_spacing_error_m = Some(m.gap_m - f.constant_gap_m);
                r.force_n = Some(c.force_n);
                r.desired_accel_mps2 = Some(c.desired_accel_mps2);
                r.q_mps3 = f
                    .b_hat
                    .map(|b_hat| h.drift_mps3 + (h.input_gain - b_hat) * u);
                r.q_hat_mps3 = c.unmodelled_estimate_mps3;
                r.triggered = Some(c.triggered);
                r.command_status = Some(c.status);
                r.received_gap_m = received(got.gap_m, got.missing.gap);
                r.received_preceding_speed_mps =
                    received(got.preceding_speed_mps, got.missing.preceding_speed);
                r.received_speed_mps = received(got.speed_mps, got.missing.speed);
                r.received_accel_mps2 = received(got.accel_mps2, got.missing.accel);
                r.applied_force_n = Some(u);
                r.saturated = Some(applied.is_some_and(|a| a.saturated));
                r.v2v_age_s = c
                    .predecessor_v2v_seq
                    .map(|sent| obs.step().saturating_sub(sent) as f64 * self.control_period_s);
                r.mode = c.mode;
            }
        }
        self.written = false;
        if obs.step().is_multiple_of(self.every) {
            self.write_step()?;
        }
        Ok(&self.rows)
    }

    fn write_step(&mut self) -> anyhow::Result<()> {
        if let Some(w) = &mut self.writer {
            for r in &self.rows {
                w.serialize(r).context("writing trace.csv")?;
            }
        }
        self.written = true;
        Ok(())
    }

    /// Writes the last step if it is not in the file yet, flushes trace.csv to disk and returns
    /// the SHA-256 of its bytes, hex; None without a file.
    pub fn finish(&mut self) -> anyhow::Result<Option<String>> {
        if !self.written {
            self.write_step()?;
        }
        let Some(w) = &mut self.writer else {
            return Ok(None);
        };
        w.flush().context("flushing trace.csv")?;
        let inner = w.get_ref();
        inner
            .inner
            .get_ref()
            .sync_all()
            .context("syncing trace.csv")?;
        Ok(Some(hex::encode(inner.hasher.clone().finalize())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A trace.csv of a leader and one follower at `steps`, read back with `every`.
    fn read_steps(steps: &[u64], every: u64) -> Result<Trace, InputError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trace.csv");
        let mut w = csv::Writer::from_path(&path).unwrap();
        for &k in steps {
            for v in 0..2 {
                w.serialize(TraceRow {
                    step: k,
                    time_s: k as f64,
                    vehicle: v,
                    ..TraceRow::BLANK
                })
                .unwrap();
            }
        }
        w.flush().unwrap();
        Trace::read(&path, every, |_| {})
    }

    #[test]
    fn a_decimated_trace_holds_every_kth_step_and_the_last() {
        let t = read_steps(&[0, 2, 4, 5], 2).unwrap();
        assert_eq!((t.steps, t.last_step, t.followers), (4, Some(5), 1));
        // Off the grid before the end, a gap in the grid, or a step missing from the start.
        for bad in [&[0, 2, 3, 4][..], &[0, 4], &[2, 4]] {
            let e = read_steps(bad, 2).unwrap_err();
            assert!(
                e.reason.contains("rows missing or out of order"),
                "{bad:?}: {e}"
            );
        }
        assert!(read_steps(&[0, 1, 2], 1).is_ok() && read_steps(&[0, 2], 1).is_err());
    }

    #[test]
    fn the_row_bound_holds_for_the_longest_values() {
        let long = -2.2250738585072014e-308;
        let r = TraceRow {
            step: u64::MAX,
            time_s: long,
            vehicle: u32::MAX,
            law: Some(LawKind::EtEsoDsc),
            present: false,
            position_m: long,
            speed_mps: long,
            accel_mps2: long,
            preceding_speed_mps: Some(long),
            gap_m: Some(long),
            spacing_error_m: Some(long),
            constant_spacing_error_m: Some(long),
            force_n: Some(long),
            desired_accel_mps2: Some(long),
            q_mps3: Some(long),
            q_hat_mps3: Some(long),
            triggered: Some(false),
            command_status: Some(CommandStatus::HeldMissingSample),
            received_gap_m: Some(long),
            received_preceding_speed_mps: Some(long),
            received_speed_mps: Some(long),
            received_accel_mps2: Some(long),
            applied_force_n: Some(long),
            saturated: Some(false),
            v2v_age_s: Some(long),
            mode: Some(Mode::FallbackCoast),
        };
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(vec![]);
        w.serialize(&r).unwrap();
        let bytes = w.into_inner().unwrap();
        assert_eq!(bytes.iter().filter(|b| **b == b',').count(), 25);
        assert!(bytes.len() as u64 <= MAX_ROW_BYTES, "{} bytes", bytes.len());
        assert!(
            bytes.len() as u64 > MAX_ROW_BYTES - 80,
            "a loose bound: {} bytes",
            bytes.len()
        );
    }
}
