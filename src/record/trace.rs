//! trace.csv: one row per vehicle per step, with the measurement as sent and the command as applied.
//! Written as the run goes (every K-th step and the last), beside or instead of trace.parquet
//! (record/parquet.rs), and streamed back; never held whole.

use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::thread::JoinHandle;

use anyhow::{anyhow, Context};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::core::anti_windup::ForceLimits;
use crate::core::law::LawName;
use crate::core::{Command, CommandStatus, Mode, SpacingPolicy};
use crate::error::InputError;
use crate::world::Observation;

use super::row::Encoder;
pub use super::row::TraceRow;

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

    /// Streams a trace (trace.csv, or trace.parquet by its extension) row by row into `on_row`,
    /// checking that it holds whole steps 0, `every`, 2 `every`, ... (and the last step
    /// recorded); a malformed or truncated file is an input error. An empty file is a trace of
    /// no steps.
    pub fn read(
        path: &Path,
        every: u64,
        mut on_row: impl FnMut(&TraceRow),
    ) -> Result<Self, InputError> {
        let mut order = Order {
            every: every.max(1),
            vehicles: None,
            step: None,
            next_vehicle: 0,
            steps: 0,
            off_grid: false,
        };
        let sha256 = for_each_row(path, |line, r| {
            let numbers = [r.time_s, r.position_m, r.speed_mps, r.accel_mps2];
            if numbers.iter().any(|x| !x.is_finite()) {
                return Err(InputError::new(
                    path,
                    format!("row {line}"),
                    "non-finite value",
                ));
            }
            order.next(path, line, r)?;
            on_row(r);
            Ok(())
        })?;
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
            sha256,
        })
    }
}

/// Streams a trace's rows into `on_row`, each with its row number (trace.csv's line); returns
/// the SHA-256 of the file's bytes, hex. trace.parquet is read by its extension.
pub fn for_each_row<E: From<InputError>>(
    path: &Path,
    on_row: impl FnMut(usize, &TraceRow) -> Result<(), E>,
) -> Result<String, E> {
    if path.extension().is_some_and(|e| e == "parquet") {
        super::parquet::for_each_row(path, on_row)?;
        return Ok(super::parquet::file_sha256(path)?);
    }
    csv_rows(path, on_row)
}

/// trace.csv's rows, hashed as they are read.
fn csv_rows<E: From<InputError>>(
    path: &Path,
    mut on_row: impl FnMut(usize, &TraceRow) -> Result<(), E>,
) -> Result<String, E> {
    let file = File::open(path)
        .map_err(|e| InputError::new(path, "(file)", format!("cannot read: {e}")))?;
    let mut hashing = HashingReader {
        inner: file,
        hasher: Sha256::new(),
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
            on_row(line, &r)?;
        }
    }
    Ok(hex::encode(hashing.hasher.finalize()))
}

/// What the recorder needs to know of each follower beyond its measurement and command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowerRecord {
    pub law: LawName,
    /// The law's b_hat, when it has an ESO: the recorder then reports q = drift + (b - b_hat) u.
    pub b_hat: Option<f64>,
    /// r_i minus the predecessor's length, m: the reference of the constant-spacing error.
    pub constant_gap_m: f64,
    /// The law's spacing policy: `spacing_error_m` is the true gap's error under it.
    pub spacing: SpacingPolicy,
    /// The law's own bounds on its force, if it limits it.
    pub law_limits: Option<ForceLimits>,
}

/// trace.csv's header line: TraceRow's fields in order (a test checks it against csv's).
const HEADER: &str = "step,time_s,vehicle,law,present,position_m,speed_mps,accel_mps2,\
preceding_speed_mps,gap_m,spacing_error_m,constant_spacing_error_m,force_n,desired_accel_mps2,\
q_mps3,q_hat_mps3,triggered,command_status,received_gap_m,received_preceding_speed_mps,\
received_speed_mps,received_accel_mps2,applied_force_n,saturated,v2v_age_s,mode\n";

/// Appends `x` as csv's serde writer did (ryu's shortest round trip: "0.1", "1e-7", "1e16").
/// zmij prints the same digits about twice as fast; its exponent form differs ("1e-07"), so it
/// is used only where both print fixed notation, 1e-5 <= |x| < 1e16.
fn push_f64(out: &mut Vec<u8>, x: f64) {
    if (1e-5..1e16).contains(&x.abs()) {
        out.extend_from_slice(zmij::Buffer::new().format_finite(x).as_bytes());
    } else {
        out.extend_from_slice(ryu::Buffer::new().format(x).as_bytes());
    }
}

fn push_opt_f64(out: &mut Vec<u8>, x: Option<f64>) {
    if let Some(x) = x {
        push_f64(out, x);
    }
}

fn bool_text(b: bool) -> &'static str {
    if b {
        "true"
    } else {
        "false"
    }
}

fn push_str(out: &mut Vec<u8>, s: Option<&str>) {
    if let Some(s) = s {
        out.extend_from_slice(s.as_bytes());
    }
}

/// Appends one CSV line, byte for byte what `csv` with `QuoteStyle::Never` writes for `r`.
fn push_row(out: &mut Vec<u8>, r: &TraceRow) {
    let mut int = itoa::Buffer::new();
    out.extend_from_slice(int.format(r.step).as_bytes());
    out.push(b',');
    push_f64(out, r.time_s);
    out.push(b',');
    out.extend_from_slice(int.format(r.vehicle).as_bytes());
    out.push(b',');
    push_str(out, r.law.map(LawName::as_str));
    out.push(b',');
    push_str(out, Some(bool_text(r.present)));
    for x in [r.position_m, r.speed_mps, r.accel_mps2] {
        out.push(b',');
        push_f64(out, x);
    }
    for x in [
        r.preceding_speed_mps,
        r.gap_m,
        r.spacing_error_m,
        r.constant_spacing_error_m,
        r.force_n,
        r.desired_accel_mps2,
        r.q_mps3,
        r.q_hat_mps3,
    ] {
        out.push(b',');
        push_opt_f64(out, x);
    }
    out.push(b',');
    push_str(out, r.triggered.map(bool_text));
    out.push(b',');
    push_str(out, r.command_status.map(CommandStatus::as_str));
    for x in [
        r.received_gap_m,
        r.received_preceding_speed_mps,
        r.received_speed_mps,
        r.received_accel_mps2,
        r.applied_force_n,
    ] {
        out.push(b',');
        push_opt_f64(out, x);
    }
    out.push(b',');
    push_str(out, r.saturated.map(bool_text));
    out.push(b',');
    push_opt_f64(out, r.v2v_age_s);
    out.push(b',');
    push_str(out, r.mode.map(Mode::as_str));
    out.push(b'\n');
}

/// Which trace files a run writes.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TraceFormat {
    /// trace.csv
    #[default]
    Csv,
    /// trace.parquet (zstd-compressed), no trace.csv
    Parquet,
    /// trace.csv and trace.parquet
    Both,
}

impl TraceFormat {
    pub fn csv(self) -> bool {
        self != TraceFormat::Parquet
    }

    pub fn parquet(self) -> bool {
        self != TraceFormat::Csv
    }

    /// The name --trace-format takes.
    pub fn as_str(self) -> &'static str {
        match self {
            TraceFormat::Csv => "csv",
            TraceFormat::Parquet => "parquet",
            TraceFormat::Both => "both",
        }
    }

    /// How many trace files a run writes.
    pub fn files(self) -> u64 {
        u64::from(self.csv()) + u64::from(self.parquet())
    }
}

/// The trace file names in a run directory.
pub const CSV_FILE: &str = "trace.csv";
pub const PARQUET_FILE: &str = "trace.parquet";

/// The SHA-256 of each trace file written, hex.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TraceDigests {
    pub csv: Option<String>,
    pub parquet: Option<String>,
}

/// Bytes formatted before they are hashed and written.
const CHUNK_BYTES: usize = 1 << 20;

/// trace.csv: formats rows, then hashes and writes the bytes a chunk at a time.
struct CsvEncoder {
    path: PathBuf,
    file: File,
    hasher: Sha256,
    buf: Vec<u8>,
    header: bool,
}

impl CsvEncoder {
    fn create(path: &Path) -> anyhow::Result<Self> {
        let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            file,
            hasher: Sha256::new(),
            buf: Vec::with_capacity(CHUNK_BYTES + 64 * 1024),
            header: true,
        })
    }

    fn write(&mut self) -> anyhow::Result<()> {
        self.hasher.update(&self.buf[..]);
        self.file
            .write_all(&self.buf)
            .with_context(|| format!("writing {}", self.path.display()))?;
        self.buf.clear();
        Ok(())
    }
}

impl Encoder for CsvEncoder {
    fn rows(&mut self, rows: &[TraceRow]) -> anyhow::Result<()> {
        if std::mem::take(&mut self.header) && !rows.is_empty() {
            self.buf.extend_from_slice(HEADER.as_bytes());
        }
        for r in rows {
            push_row(&mut self.buf, r);
            if self.buf.len() >= CHUNK_BYTES {
                self.write()?;
            }
        }
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> anyhow::Result<String> {
        self.write()?;
        self.file
            .sync_all()
            .with_context(|| format!("writing {}", self.path.display()))?;
        Ok(hex::encode(self.hasher.finalize()))
    }
}

/// Steps of rows handed to the writer thread at a time.
const BATCH_STEPS: usize = 128;

/// The trace writer thread: it hands the rows it is sent to every encoder, and returns their
/// digests once the sender hangs up (or the first error, which names the file).
struct Sink {
    tx: Option<SyncSender<Vec<TraceRow>>>,
    /// Emptied batches coming back, for reuse.
    back: Receiver<Vec<TraceRow>>,
    thread: Option<JoinHandle<anyhow::Result<Vec<String>>>>,
    batch: Vec<TraceRow>,
    batch_rows: usize,
}

impl Sink {
    fn spawn(mut encoders: Vec<Box<dyn Encoder>>, batch_rows: usize) -> anyhow::Result<Self> {
        let (tx, rx) = mpsc::sync_channel::<Vec<TraceRow>>(4);
        let (back_tx, back) = mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("trace writer".into())
            .spawn(move || -> anyhow::Result<Vec<String>> {
                for mut batch in rx {
                    for e in &mut encoders {
                        e.rows(&batch)?;
                    }
                    batch.clear();
                    let _ = back_tx.send(batch);
                }
                encoders.into_iter().map(|e| e.finish()).collect()
            })
            .context("starting the trace writer")?;
        Ok(Self {
            tx: Some(tx),
            back,
            thread: Some(thread),
            batch: Vec::with_capacity(batch_rows),
            batch_rows,
        })
    }

    /// The thread's error, once it has stopped early.
    fn failed(&mut self) -> anyhow::Error {
        self.tx = None;
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(Err(e))) => e,
            _ => anyhow!("writing the trace: the writer thread stopped"),
        }
    }

    fn send(&mut self) -> anyhow::Result<()> {
        let next = self
            .back
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(self.batch_rows));
        let batch = std::mem::replace(&mut self.batch, next);
        match &self.tx {
            Some(tx) if tx.send(batch).is_ok() => Ok(()),
            _ => Err(self.failed()),
        }
    }

    fn push(&mut self, rows: &[TraceRow]) -> anyhow::Result<()> {
        self.batch.extend_from_slice(rows);
        if self.batch.len() >= self.batch_rows {
            self.send()?;
        }
        Ok(())
    }

    /// Sends what is left, waits for the thread and returns the digests, in encoder order.
    fn finish(&mut self) -> anyhow::Result<Vec<String>> {
        if !self.batch.is_empty() {
            self.send()?;
        }
        self.tx = None;
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            _ => Err(anyhow!("writing the trace: the writer thread stopped")),
        }
    }
}

impl Drop for Sink {
    /// A recorder dropped without `finish` still leaves what it was sent in the files.
    fn drop(&mut self) {
        if !self.batch.is_empty() {
            let _ = self.send();
        }
        self.tx = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Writes the trace files as the run goes, every `every`-th step and the last, hashing what it
/// writes; it keeps only the current step's rows. Formatting, hashing and writing happen on a
/// thread of their own; a write error fails the run (at a later step or at `finish`). Without
/// a folder it only builds each step's rows.
pub struct Recorder {
    sink: Option<Sink>,
    format: TraceFormat,
    followers: Vec<FollowerRecord>,
    control_period_s: f64,
    every: u64,
    /// The current step's rows, and whether they are in the files.
    rows: Vec<TraceRow>,
    written: bool,
    /// The digests, once `finish` has run.
    digests: Option<TraceDigests>,
}

/// An upper bound on the bytes of one trace.csv row: 18 floats of at most 24 characters (the
/// shortest round-trip form), a u64 step, a u32 vehicle, the longest law, status and mode
/// names, three booleans and 25 commas and a newline. It bounds a trace.parquet row too
/// (at most 8 bytes a number and the same names, before compression).
pub const MAX_ROW_BYTES: u64 = 18 * 24 + 20 + 10 + 24 + 32 + 24 + 3 * 5 + 26;

/// Removes a trace file an earlier run left in the folder, so that the folder holds only this
/// run's traces.
fn remove_stale(path: &Path) -> anyhow::Result<()> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(e).with_context(|| format!("removing the earlier {}", path.display()))
        }
        _ => Ok(()),
    }
}

/// The encoders of `format`'s files in `dir`, trace.csv first.
fn encoders(dir: &Path, format: TraceFormat) -> anyhow::Result<Vec<Box<dyn Encoder>>> {
    let (csv, parquet) = (dir.join(CSV_FILE), dir.join(PARQUET_FILE));
    let mut out: Vec<Box<dyn Encoder>> = Vec::new();
    if format.csv() {
        out.push(Box::new(CsvEncoder::create(&csv)?));
    } else {
        remove_stale(&csv)?;
    }
    if format.parquet() {
        out.push(Box::new(super::parquet::ParquetEncoder::create(&parquet)?));
    } else {
        remove_stale(&parquet)?;
    }
    Ok(out)
}

impl Recorder {
    /// Creates the trace files of `format` in `dir` (when given) for the given followers, in
    /// follower order, recording every `every`-th step.
    pub fn create(
        dir: Option<&Path>,
        format: TraceFormat,
        followers: Vec<FollowerRecord>,
        control_period_s: f64,
        every: u64,
    ) -> anyhow::Result<Self> {
        let sink = match dir {
            Some(dir) => Some(Sink::spawn(
                encoders(dir, format)?,
                BATCH_STEPS * (followers.len() + 1),
            )?),
            None => None,
        };
        let blank = TraceRow::BLANK;
        Ok(Self {
            sink,
            format,
            rows: vec![blank; followers.len() + 1],
            followers,
            control_period_s,
            every: every.max(1),
            written: true,
            digests: None,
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
                // With manoeuvres: against the reference of the step (a planned extra gap), and
                // none for a vehicle that is not a member.
                let link = obs.sensed.links.get(i);
                let member = link.is_none_or(|l| l.member);
                let extra_m = link.map_or(0.0, |l| l.extra_gap.value);
                r.spacing_error_m =
                    member.then(|| f.spacing.error_m(m.gap_m, m.speed_mps) - extra_m);
                r.constant_spacing_error_m = member.then_some(m.gap_m - f.constant_gap_m - extra_m);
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
                r.supervised_from_n = c.supervised_from_n;
            }
        }
        self.written = false;
        if obs.step().is_multiple_of(self.every) {
            self.write_step()?;
        }
        Ok(&self.rows)
    }

    fn write_step(&mut self) -> anyhow::Result<()> {
        if let Some(sink) = &mut self.sink {
            sink.push(&self.rows)?;
        }
        self.written = true;
        Ok(())
    }

    /// Writes the last step if it is not in the files yet, flushes them to disk (trace.parquet
    /// renamed into place) and returns the SHA-256 of their bytes, hex; none without a folder.
    pub fn finish(&mut self) -> anyhow::Result<TraceDigests> {
        if !self.written {
            self.write_step()?;
        }
        if self.digests.is_none() {
            let mut digests = TraceDigests::default();
            if let Some(sink) = &mut self.sink {
                let mut each = sink.finish()?.into_iter();
                if self.format.csv() {
                    digests.csv = each.next();
                }
                if self.format.parquet() {
                    digests.parquet = each.next();
                }
            }
            self.digests = Some(digests);
        }
        Ok(self.digests.clone().unwrap_or_default())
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

    /// What the csv crate's serde writer (the former trace writer) makes of `rows`.
    fn csv_bytes(rows: &[TraceRow]) -> Vec<u8> {
        let mut w = csv::WriterBuilder::new()
            .quote_style(csv::QuoteStyle::Never)
            .from_writer(vec![]);
        for r in rows {
            w.serialize(r).unwrap();
        }
        w.into_inner().unwrap()
    }

    #[test]
    fn floats_print_as_csv_printed_them() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let edges = [
            0.0,
            -0.0,
            1e-5,
            -1e-5,
            9.99999999999999e-6,
            1e16,
            9999999999999998.0,
            1e15,
            0.1,
            1.0,
            100.0,
            524266.66666666674,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut xs = edges.to_vec();
        xs.extend((0..200_000).map(|_| f64::from_bits(rng.random::<u64>())));
        for _ in 0..200_000 {
            let e: i32 = rng.random_range(-8..18);
            xs.push(rng.random_range(-1.0..1.0) * 10f64.powi(e));
        }
        let mut a = Vec::new();
        for x in xs {
            a.clear();
            push_f64(&mut a, x);
            let mut b = ryu::Buffer::new();
            assert_eq!(std::str::from_utf8(&a).unwrap(), b.format(x), "{x:e}");
        }
    }

    /// Rows with every column filled or empty, every law, status and mode, and awkward floats.
    fn varied_rows() -> Vec<TraceRow> {
        let full = TraceRow {
            step: 12,
            time_s: 0.012,
            vehicle: 3,
            law: Some(LawName::parse("path_cacc").unwrap()),
            present: false,
            position_m: 1e-7,
            speed_mps: 1e17,
            accel_mps2: -0.0,
            preceding_speed_mps: Some(1.5),
            gap_m: Some(4.0),
            spacing_error_m: Some(-2.5e-9),
            constant_spacing_error_m: Some(3.0),
            force_n: Some(524266.66666666674),
            desired_accel_mps2: Some(f64::NAN),
            q_mps3: Some(f64::INFINITY),
            q_hat_mps3: Some(0.0),
            triggered: Some(true),
            command_status: Some(CommandStatus::HeldNoV2v),
            received_gap_m: None,
            received_preceding_speed_mps: Some(1.0),
            received_speed_mps: None,
            received_accel_mps2: Some(2.0),
            applied_force_n: Some(-1.0),
            saturated: Some(false),
            v2v_age_s: Some(0.001),
            mode: Some(Mode::FallbackBrake),
            supervised_from_n: None,
        };
        let mut rows = vec![TraceRow::BLANK, full.clone()];
        let laws = [
            LawName::parse("et_eso_dsc").unwrap(),
            LawName::parse("linear").unwrap(),
            LawName::parse("acc").unwrap(),
            LawName::parse("ploeg").unwrap(),
            LawName::parse("degraded_cacc").unwrap(),
            LawName::parse("sumo_cc").unwrap(),
        ];
        let statuses = [
            CommandStatus::Ok,
            CommandStatus::HeldBadInput,
            CommandStatus::HeldLate,
            CommandStatus::RejectedImplausible,
            CommandStatus::HeldMissingSample,
            CommandStatus::ControllerDown,
        ];
        let modes = [
            Mode::Cacc,
            Mode::Degraded,
            Mode::FallbackHold,
            Mode::FallbackCoast,
            Mode::Supervised,
        ];
        for (i, law) in laws.into_iter().enumerate() {
            rows.push(TraceRow {
                law: Some(law),
                command_status: Some(statuses[i]),
                mode: modes.get(i).copied(),
                triggered: Some(false),
                saturated: Some(true),
                ..full.clone()
            });
        }
        rows
    }

    #[test]
    fn rows_are_the_bytes_csv_wrote() {
        let rows = varied_rows();
        let mut ours = HEADER.as_bytes().to_vec();
        for r in &rows {
            push_row(&mut ours, r);
        }
        assert_eq!(
            String::from_utf8(ours).unwrap(),
            String::from_utf8(csv_bytes(&rows)).unwrap()
        );
    }

    #[test]
    fn the_recorder_writes_what_csv_wrote_and_hashes_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(CSV_FILE);
        let mut rec =
            Recorder::create(Some(dir.path()), TraceFormat::Csv, vec![], 0.001, 1).unwrap();
        let mut rows = Vec::new();
        for k in 0..1000u64 {
            let r = TraceRow {
                step: k,
                time_s: k as f64 * 0.001,
                position_m: 80.0 + k as f64 / 3.0,
                ..TraceRow::BLANK
            };
            rec.rows[0] = r.clone();
            rec.written = false;
            rec.write_step().unwrap();
            rows.push(r);
        }
        let digest = rec.finish().unwrap().csv.unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(bytes, csv_bytes(&rows));
        assert_eq!(digest, hex::encode(Sha256::digest(&bytes)));
        assert_eq!(rec.finish().unwrap().csv, Some(digest));
        // No rows, no header: an empty file, as before.
        let empty = tempfile::tempdir().unwrap();
        let mut rec =
            Recorder::create(Some(empty.path()), TraceFormat::Csv, vec![], 0.001, 1).unwrap();
        rec.finish().unwrap();
        assert!(std::fs::read(empty.path().join(CSV_FILE))
            .unwrap()
            .is_empty());
    }

    /// `format`'s files of `rows` in `dir`, written as the recorder's thread writes them.
    fn write_files(dir: &Path, format: TraceFormat, rows: &[TraceRow]) -> Vec<String> {
        let mut digests = Vec::new();
        for mut e in encoders(dir, format).unwrap() {
            e.rows(&rows[..3]).unwrap();
            e.rows(&rows[3..]).unwrap();
            digests.push(e.finish().unwrap());
        }
        digests
    }

    /// A trace file's rows read back, as text (NaN equals NaN, -0 differs from 0).
    fn read_back(path: &Path) -> (Vec<String>, String) {
        let mut rows = Vec::new();
        let digest = for_each_row(path, |_, r| {
            rows.push(format!("{r:?}"));
            Ok::<_, InputError>(())
        })
        .unwrap();
        (rows, digest)
    }

    #[test]
    fn trace_parquet_holds_the_rows_of_trace_csv_and_the_same_rows_give_the_same_bytes() {
        assert_eq!(
            format!("{}\n", super::super::parquet::column_names()),
            HEADER
        );
        let rows = varied_rows();
        let want: Vec<String> = rows.iter().map(|r| format!("{r:?}")).collect();
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let digests = write_files(a.path(), TraceFormat::Both, &rows);
        let (csv, csv_digest) = read_back(&a.path().join(CSV_FILE));
        let (parquet, parquet_digest) = read_back(&a.path().join(PARQUET_FILE));
        assert_eq!(digests, [csv_digest, parquet_digest.clone()]);
        assert_eq!(parquet, want);
        assert_eq!(csv, want);
        write_files(b.path(), TraceFormat::Parquet, &rows);
        let bytes = |d: &Path| std::fs::read(d.join(PARQUET_FILE)).unwrap();
        assert_eq!(bytes(a.path()), bytes(b.path()));
        // Only the finished files: no temporary file left, and no trace.csv where none was asked.
        let names = |d: &Path| -> Vec<String> {
            let mut n: Vec<String> = std::fs::read_dir(d)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            n.sort();
            n
        };
        assert_eq!(names(a.path()), [CSV_FILE, PARQUET_FILE]);
        assert_eq!(names(b.path()), [PARQUET_FILE]);
        // A writer that never finishes leaves no trace.parquet.
        let c = tempfile::tempdir().unwrap();
        let mut e = encoders(c.path(), TraceFormat::Parquet).unwrap();
        e[0].rows(&rows).unwrap();
        drop(e);
        assert!(names(c.path()).is_empty(), "{:?}", names(c.path()));
    }

    #[test]
    fn a_file_that_is_not_a_trace_parquet_is_refused_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(PARQUET_FILE);
        std::fs::write(&path, "step,time_s\n0,0\n").unwrap();
        let e = Trace::read(&path, 1, |_| {}).unwrap_err();
        assert!(e.to_string().contains("trace.parquet"), "{e}");
        assert!(e.reason.contains("malformed Parquet"), "{e}");
    }

    #[test]
    fn the_row_bound_holds_for_the_longest_values() {
        let long = -2.2250738585072014e-308;
        let r = TraceRow {
            step: u64::MAX,
            time_s: long,
            vehicle: u32::MAX,
            law: Some(LawName::parse("et_eso_dsc").unwrap()),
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
            supervised_from_n: None,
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
