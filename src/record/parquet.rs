//! trace.parquet: trace.csv's rows and columns in Apache Parquet, zstd-compressed, and read back.
//! Written to a temporary file beside it and renamed when complete, so that a failed write
//! leaves no file; the same rows give the same bytes.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Context;
use arrow_array::{
    Array, ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, Encoding, ZstdLevel};
use parquet::file::properties::WriterProperties;
use parquet::schema::types::ColumnPath;
use serde::de::DeserializeOwned;
use sha2::{Digest, Sha256};

use super::row::{Encoder, TraceRow};
use crate::error::InputError;

type Get<T> = fn(&TraceRow) -> T;
type Set<T> = fn(&mut TraceRow, T);
/// Sets a named value (law, status, mode) from its text; Err names what was found.
type SetName = fn(&mut TraceRow, &str) -> Result<(), String>;

/// How one column is typed, read from a row and written into one.
enum Column {
    U64(Get<u64>, Set<u64>),
    U32(Get<u32>, Set<u32>),
    F64(Get<f64>, Set<f64>),
    OptF64(Get<Option<f64>>, Set<Option<f64>>),
    Bool(Get<bool>, Set<bool>),
    OptBool(Get<Option<bool>>, Set<Option<bool>>),
    Name(Get<Option<&'static str>>, SetName),
}

/// A law, status or mode from the name trace.csv writes for it.
fn parse_name<T: DeserializeOwned>(s: &str) -> Result<T, String> {
    let de = serde::de::value::StrDeserializer::<serde::de::value::Error>::new(s);
    T::deserialize(de).map_err(|e| format!("{s:?}: {e}"))
}

/// trace.csv's columns in its order, with their names (a test checks them against its header).
const COLUMNS: [(&str, Column); 26] = {
    use Column::*;
    [
        ("step", U64(|r| r.step, |r, x| r.step = x)),
        ("time_s", F64(|r| r.time_s, |r, x| r.time_s = x)),
        ("vehicle", U32(|r| r.vehicle, |r, x| r.vehicle = x)),
        (
            "law",
            Name(
                |r| r.law.map(|l| l.as_str()),
                |r, s| {
                    r.law = Some(parse_name(s)?);
                    Ok(())
                },
            ),
        ),
        ("present", Bool(|r| r.present, |r, x| r.present = x)),
        ("position_m", F64(|r| r.position_m, |r, x| r.position_m = x)),
        ("speed_mps", F64(|r| r.speed_mps, |r, x| r.speed_mps = x)),
        ("accel_mps2", F64(|r| r.accel_mps2, |r, x| r.accel_mps2 = x)),
        (
            "preceding_speed_mps",
            OptF64(|r| r.preceding_speed_mps, |r, x| r.preceding_speed_mps = x),
        ),
        ("gap_m", OptF64(|r| r.gap_m, |r, x| r.gap_m = x)),
        (
            "spacing_error_m",
            OptF64(|r| r.spacing_error_m, |r, x| r.spacing_error_m = x),
        ),
        (
            "constant_spacing_error_m",
            OptF64(
                |r| r.constant_spacing_error_m,
                |r, x| r.constant_spacing_error_m = x,
            ),
        ),
        ("force_n", OptF64(|r| r.force_n, |r, x| r.force_n = x)),
        (
            "desired_accel_mps2",
            OptF64(|r| r.desired_accel_mps2, |r, x| r.desired_accel_mps2 = x),
        ),
        ("q_mps3", OptF64(|r| r.q_mps3, |r, x| r.q_mps3 = x)),
        (
            "q_hat_mps3",
            OptF64(|r| r.q_hat_mps3, |r, x| r.q_hat_mps3 = x),
        ),
        (
            "triggered",
            OptBool(|r| r.triggered, |r, x| r.triggered = x),
        ),
        (
            "command_status",
            Name(
                |r| r.command_status.map(|c| c.as_str()),
                |r, s| {
                    r.command_status = Some(parse_name(s)?);
                    Ok(())
                },
            ),
        ),
        (
            "received_gap_m",
            OptF64(|r| r.received_gap_m, |r, x| r.received_gap_m = x),
        ),
        (
            "received_preceding_speed_mps",
            OptF64(
                |r| r.received_preceding_speed_mps,
                |r, x| r.received_preceding_speed_mps = x,
            ),
        ),
        (
            "received_speed_mps",
            OptF64(|r| r.received_speed_mps, |r, x| r.received_speed_mps = x),
        ),
        (
            "received_accel_mps2",
            OptF64(|r| r.received_accel_mps2, |r, x| r.received_accel_mps2 = x),
        ),
        (
            "applied_force_n",
            OptF64(|r| r.applied_force_n, |r, x| r.applied_force_n = x),
        ),
        (
            "saturated",
            OptBool(|r| r.saturated, |r, x| r.saturated = x),
        ),
        ("v2v_age_s", OptF64(|r| r.v2v_age_s, |r, x| r.v2v_age_s = x)),
        (
            "mode",
            Name(
                |r| r.mode.map(|m| m.as_str()),
                |r, s| {
                    r.mode = Some(parse_name(s)?);
                    Ok(())
                },
            ),
        ),
    ]
};

impl Column {
    /// The Arrow type, and whether the column may be null (empty in trace.csv).
    fn arrow_type(&self) -> (DataType, bool) {
        match self {
            Column::U64(..) => (DataType::UInt64, false),
            Column::U32(..) => (DataType::UInt32, false),
            Column::F64(..) => (DataType::Float64, false),
            Column::OptF64(..) => (DataType::Float64, true),
            Column::Bool(..) => (DataType::Boolean, false),
            Column::OptBool(..) => (DataType::Boolean, true),
            Column::Name(..) => (DataType::Utf8, true),
        }
    }

    /// This column of `rows`.
    fn array(&self, rows: &[TraceRow]) -> ArrayRef {
        let rows = rows.iter();
        match self {
            Column::U64(get, _) => Arc::new(UInt64Array::from_iter_values(rows.map(get))),
            Column::U32(get, _) => Arc::new(UInt32Array::from_iter_values(rows.map(get))),
            Column::F64(get, _) => Arc::new(Float64Array::from_iter_values(rows.map(get))),
            Column::OptF64(get, _) => Arc::new(rows.map(get).collect::<Float64Array>()),
            Column::Bool(get, _) => Arc::new(rows.map(|r| Some(get(r))).collect::<BooleanArray>()),
            Column::OptBool(get, _) => Arc::new(rows.map(get).collect::<BooleanArray>()),
            Column::Name(get, _) => Arc::new(rows.map(get).collect::<StringArray>()),
        }
    }
}

/// The Arrow schema of trace.parquet: trace.csv's columns, names and order.
pub fn schema() -> SchemaRef {
    let fields: Vec<Field> = COLUMNS
        .iter()
        .map(|(name, c)| {
            let (t, nullable) = c.arrow_type();
            Field::new(*name, t, nullable)
        })
        .collect();
    Arc::new(Schema::new(fields))
}

/// The columns' names, comma-separated: trace.csv's header without its newline.
pub fn column_names() -> String {
    COLUMNS.map(|(n, _)| n).join(",")
}

/// `rows` as one record batch of `schema`.
fn batch(schema: &SchemaRef, rows: &[TraceRow]) -> anyhow::Result<RecordBatch> {
    let arrays = COLUMNS.iter().map(|(_, c)| c.array(rows)).collect();
    Ok(RecordBatch::try_new(schema.clone(), arrays)?)
}

/// Rows a row group holds at most: with zstd, a few MB of memory while it fills.
const ROW_GROUP_ROWS: usize = 1 << 18;
/// zstd's level: 1 compresses these columns as well as 3 or 9 do, and fastest.
const ZSTD_LEVEL: i32 = 1;

/// The writer's settings, fixed so that the same rows give the same bytes: zstd level 1, the
/// float columns byte-stream-split (no dictionary), the others dictionary-encoded, the parquet
/// crate's default `created_by` (its version), no other metadata.
fn properties() -> WriterProperties {
    let level = ZstdLevel::try_new(ZSTD_LEVEL).expect("a valid zstd level");
    let mut b = WriterProperties::builder()
        .set_compression(Compression::ZSTD(level))
        .set_max_row_group_row_count(Some(ROW_GROUP_ROWS));
    for (name, c) in &COLUMNS {
        if c.arrow_type().0 == DataType::Float64 {
            let path = ColumnPath::from(*name);
            b = b
                .set_column_dictionary_enabled(path.clone(), false)
                .set_column_encoding(path, Encoding::BYTE_STREAM_SPLIT);
        }
    }
    b.build()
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

/// Writes trace.parquet into a temporary file beside it, renamed onto it by `finish`; dropped
/// before, the temporary file is removed.
pub struct ParquetEncoder {
    path: PathBuf,
    schema: SchemaRef,
    writer: ArrowWriter<HashingWriter<tempfile::NamedTempFile>>,
}

impl ParquetEncoder {
    /// Starts `path`'s temporary file in the same folder.
    pub fn create(path: &Path) -> anyhow::Result<Self> {
        let dir = path.parent().unwrap_or(Path::new("."));
        // As File::create makes files: read-write for all, less the umask.
        let mode = std::os::unix::fs::PermissionsExt::from_mode(0o666);
        let temp = tempfile::Builder::new()
            .prefix(".trace.parquet.")
            .suffix(".tmp")
            .permissions(mode)
            .tempfile_in(dir)
            .with_context(|| format!("creating a temporary file for {}", path.display()))?;
        let schema = schema();
        let sink = HashingWriter {
            inner: temp,
            hasher: Sha256::new(),
        };
        let writer = ArrowWriter::try_new(sink, schema.clone(), Some(properties()))
            .with_context(|| format!("starting {}", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            schema,
            writer,
        })
    }
}

impl Encoder for ParquetEncoder {
    fn rows(&mut self, rows: &[TraceRow]) -> anyhow::Result<()> {
        let b = batch(&self.schema, rows)?;
        self.writer
            .write(&b)
            .with_context(|| format!("writing {}", self.path.display()))
    }

    fn finish(self: Box<Self>) -> anyhow::Result<String> {
        let path = self.path;
        let writing = || format!("writing {}", path.display());
        let mut sink = self.writer.into_inner().with_context(writing)?;
        sink.flush().with_context(writing)?;
        sink.inner.as_file().sync_all().with_context(writing)?;
        let digest = hex::encode(sink.hasher.finalize());
        sink.inner
            .persist(&path)
            .map_err(|e| e.error)
            .with_context(|| format!("renaming the finished {} into place", path.display()))?;
        Ok(digest)
    }
}

/// SHA-256 of the file's bytes, hex.
pub fn file_sha256(path: &Path) -> Result<String, InputError> {
    let cannot = |e: std::io::Error| InputError::new(path, "(file)", format!("cannot read: {e}"));
    let mut file = File::open(path).map_err(cannot)?;
    let mut sink = HashingWriter {
        inner: std::io::sink(),
        hasher: Sha256::new(),
    };
    std::io::copy(&mut file, &mut sink).map_err(cannot)?;
    Ok(hex::encode(sink.hasher.finalize()))
}

/// Column `name` as the array type `T`.
fn typed<'a, T: Array + 'static>(
    path: &Path,
    a: &'a dyn Array,
    name: &str,
) -> Result<&'a T, InputError> {
    a.as_any()
        .downcast_ref::<T>()
        .ok_or_else(|| InputError::new(path, name, "not of trace.parquet's type"))
}

/// Fills column `c` (array `a`) of the batch's row `i`, the file's row `n`, into `r`; Err says
/// why it cannot.
fn fill(
    path: &Path,
    a: &dyn Array,
    (name, c): &(&str, Column),
    (i, n): (usize, usize),
    r: &mut TraceRow,
) -> Result<(), InputError> {
    let null = a.is_null(i);
    let bad = |why: String| InputError::new(path, *name, why);
    let required = || bad(format!("empty in row {n}: a value is required"));
    match c {
        Column::U64(_, set) => {
            let a = typed::<UInt64Array>(path, a, name)?;
            (!null).then(|| set(r, a.value(i))).ok_or_else(required)
        }
        Column::U32(_, set) => {
            let a = typed::<UInt32Array>(path, a, name)?;
            (!null).then(|| set(r, a.value(i))).ok_or_else(required)
        }
        Column::F64(_, set) => {
            let a = typed::<Float64Array>(path, a, name)?;
            (!null).then(|| set(r, a.value(i))).ok_or_else(required)
        }
        Column::OptF64(_, set) => {
            let a = typed::<Float64Array>(path, a, name)?;
            set(r, (!null).then(|| a.value(i)));
            Ok(())
        }
        Column::Bool(_, set) => {
            let a = typed::<BooleanArray>(path, a, name)?;
            (!null).then(|| set(r, a.value(i))).ok_or_else(required)
        }
        Column::OptBool(_, set) => {
            let a = typed::<BooleanArray>(path, a, name)?;
            set(r, (!null).then(|| a.value(i)));
            Ok(())
        }
        Column::Name(_, set) => {
            let a = typed::<StringArray>(path, a, name)?;
            if null {
                return Ok(());
            }
            set(r, a.value(i)).map_err(|e| bad(format!("row {n}: unknown name {e}")))
        }
    }
}

/// Refuses a file whose columns are not trace.parquet's, in its order and types.
fn check_schema(path: &Path, got: &Schema) -> Result<(), InputError> {
    let want = schema();
    let names = |s: &Schema| -> Vec<String> {
        s.fields()
            .iter()
            .map(|f| format!("{} {}", f.name(), f.data_type()))
            .collect()
    };
    if names(got) == names(&want) {
        return Ok(());
    }
    Err(InputError::new(
        path,
        "(columns)",
        format!(
            "are [{}], not trace.parquet's [{}]: not a trace this program wrote",
            names(got).join(", "),
            names(&want).join(", ")
        ),
    ))
}

/// Streams trace.parquet's rows into `on_row`, each with its number (from 1).
pub fn for_each_row<E: From<InputError>>(
    path: &Path,
    mut on_row: impl FnMut(usize, &TraceRow) -> Result<(), E>,
) -> Result<(), E> {
    let malformed = |e: &dyn std::fmt::Display| {
        InputError::new(path, "(file)", format!("malformed Parquet: {e}"))
    };
    let file = File::open(path)
        .map_err(|e| InputError::new(path, "(file)", format!("cannot read: {e}")))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| malformed(&e))?;
    check_schema(path, builder.schema())?;
    let reader = builder.build().map_err(|e| malformed(&e))?;
    let mut n = 0;
    for b in reader {
        let b = b.map_err(|e| malformed(&e))?;
        for i in 0..b.num_rows() {
            n += 1;
            let mut r = TraceRow::BLANK;
            for (c, a) in COLUMNS.iter().zip(b.columns()) {
                fill(path, a.as_ref(), c, (i, n), &mut r)?;
            }
            on_row(n, &r)?;
        }
    }
    Ok(())
}
