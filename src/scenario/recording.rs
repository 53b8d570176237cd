//! A recorded drive for `[leader] kind = "recorded"`: its CSV read and checked once, at the edge.
//!
//! The CSV has a header row naming `time_s` and one value column with its unit: `speed_mps`,
//! `speed_kmh`, `speed_mph` (1 mph = 0.44704 m/s exactly) or `accel_mps2`. Other columns are
//! ignored, lines starting with `#` are comments. Times increase strictly, with no step longer
//! than `MAX_STEP_OVER_MEDIAN` times the median step; speeds are not negative.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::file::ScenarioFile;
use crate::core::leader::{LeaderDrive, SpeedProfile};
use crate::error::InputError;

/// A step longer than this many median steps is a gap in the recording.
pub const MAX_STEP_OVER_MEDIAN: f64 = 10.0;

/// How far `[platoon]`'s initial speed (m/s) and acceleration (m/s^2) of the leader may be from the
/// recording's at `start_s`.
pub const INITIAL_TOLERANCE: f64 = 0.01;

/// Value columns and their factor to SI units.
const SPEEDS: [(&str, f64); 3] = [
    ("speed_mps", 1.0),
    ("speed_kmh", 1.0 / 3.6),
    ("speed_mph", 0.44704),
];
const ACCEL: &str = "accel_mps2";

/// A recorded drive, ready to drive the leader.
#[derive(Clone, Debug, PartialEq)]
pub struct Recorded {
    pub drive: LeaderDrive,
    pub file: PathBuf,
    /// SHA-256 of the CSV's bytes, hex.
    pub sha256: String,
}

/// One data row: its number (from 1, after the header), its line in the file, time and value.
struct Row {
    row: usize,
    line: u64,
    time_s: f64,
    value: f64,
}

/// Reads `file` (relative to the scenario at `path`) and checks it against the run.
pub(super) fn load(
    path: &Path,
    f: &ScenarioFile,
    file: &str,
    start_s: Option<f64>,
) -> Result<Recorded, InputError> {
    let csv_path = path.parent().unwrap_or(Path::new(".")).join(file);
    let bytes = std::fs::read(&csv_path).map_err(|e| {
        InputError::new(
            path,
            "leader.file",
            format!("cannot read {}: {e}", csv_path.display()),
        )
    })?;
    let bad = |key: String, reason: String| InputError::new(&csv_path, key, reason);
    let (column, speed_factor, rows) = read_rows(&bytes, &bad)?;
    check_no_gap(&rows, &bad)?;
    let times: Vec<f64> = rows.iter().map(|r| r.time_s).collect();
    let xs: Vec<f64> = rows.iter().map(|r| r.value).collect();
    let (start, end) = window(path, f, &times, start_s)?;
    let p = &f.platoon;
    let (v0, a0) = (p.initial_speed_mps[0], p.initial_accel_mps2[0]);
    let profile = match speed_factor {
        Some(_) => SpeedProfile::pchip(times, xs),
        None => {
            let raw = SpeedProfile::from_accel(times, xs, 0.0);
            let shift = v0 - raw.speed(start);
            let profile = raw.shifted(shift);
            check_speed_stays_positive(&profile, &rows, start, end)
                .map_err(|(r, v)| bad(format!("row {} (line {}), {column}", r.row, r.line), format!("the speed, integrated from [platoon] initial_speed_mps[0] = {v0} m/s at {start} s, falls to {v:.4} m/s by this row")))?;
            profile
        }
    };
    let (v_rec, a_rec) = (profile.speed(start), profile.accel(start));
    for (key, given, rec, unit) in [
        ("platoon.initial_speed_mps[0]", v0, v_rec, "m/s"),
        ("platoon.initial_accel_mps2[0]", a0, a_rec, "m/s^2"),
    ] {
        if (given - rec).abs() > INITIAL_TOLERANCE {
            return Err(InputError::new(
                path,
                key,
                format!(
                    "is {given} {unit}, but the recorded leader starts as {} has it at {start} s, at {rec:.4} {unit}: give that, within {INITIAL_TOLERANCE}",
                    csv_path.display()
                ),
            ));
        }
    }
    use sha2::Digest;
    Ok(Recorded {
        drive: LeaderDrive::Recorded {
            profile: Arc::new(profile),
            start_s: start,
        },
        file: csv_path,
        sha256: hex::encode(sha2::Sha256::digest(&bytes)),
    })
}

/// The recording's value column, the factor to m/s of a speed column (None: an acceleration)
/// and its rows, each a finite number, with time increasing and no negative speed.
fn read_rows(
    bytes: &[u8],
    bad: &dyn Fn(String, String) -> InputError,
) -> Result<(&'static str, Option<f64>, Vec<Row>), InputError> {
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let header = reader
        .headers()
        .map_err(|e| bad("header".into(), e.to_string()))?
        .clone();
    let find = |name: &str| header.iter().position(|h| h == name);
    let wanted = format!(
        "needs a header row with time_s and one of {}, {ACCEL}; found [{}]",
        SPEEDS.map(|s| s.0).join(", "),
        header.iter().collect::<Vec<_>>().join(", ")
    );
    let time_col = find("time_s").ok_or_else(|| bad("header".into(), wanted.clone()))?;
    let values: Vec<(&str, Option<f64>)> = SPEEDS
        .iter()
        .map(|&(n, k)| (n, Some(k)))
        .chain(std::iter::once((ACCEL, None)))
        .filter(|(n, _)| find(n).is_some())
        .collect();
    let [(column, speed_factor)] = values[..] else {
        return Err(bad("header".into(), wanted));
    };
    let value_col = find(column).expect("found above");
    let mut rows: Vec<Row> = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let record = record.map_err(|e| bad(format!("row {}", i + 1), e.to_string()))?;
        let line = record.position().map_or(0, |p| p.line());
        let key = |col: &str| format!("row {} (line {line}), {col}", i + 1);
        let number = |col: usize, name: &str| {
            let text = record.get(col).unwrap_or("");
            text.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(key(name), format!("`{text}` is not a finite number")))
        };
        let (t, x) = (number(time_col, "time_s")?, number(value_col, column)?);
        if speed_factor.is_some() && x < 0.0 {
            return Err(bad(key(column), format!("negative speed {x}")));
        }
        if let Some(prev) = rows.last() {
            if t <= prev.time_s {
                return Err(bad(
                    key("time_s"),
                    format!(
                        "time {t} s does not increase on the previous row's {} s",
                        prev.time_s
                    ),
                ));
            }
        }
        rows.push(Row {
            row: i + 1,
            line,
            time_s: t,
            value: x * speed_factor.unwrap_or(1.0),
        });
    }
    if rows.len() < 2 {
        return Err(bad(
            "rows".into(),
            format!("needs at least two data rows; found {}", rows.len()),
        ));
    }
    Ok((column, speed_factor, rows))
}

/// No time step of the recording more than `MAX_STEP_OVER_MEDIAN` times its median.
fn check_no_gap(
    rows: &[Row],
    bad: &dyn Fn(String, String) -> InputError,
) -> Result<(), InputError> {
    let steps: Vec<f64> = rows.windows(2).map(|w| w[1].time_s - w[0].time_s).collect();
    let largest = MAX_STEP_OVER_MEDIAN * median(&mut steps.clone());
    match steps.iter().position(|&h| h > largest) {
        Some(k) => {
            let r = &rows[k + 1];
            Err(bad(
                format!("row {} (line {}), time_s", r.row, r.line),
                format!(
                    "a gap: {} s since the previous row, more than {MAX_STEP_OVER_MEDIAN} times the median step ({largest} s)",
                    steps[k]
                ),
            ))
        }
        None => Ok(()),
    }
}

/// The run's start and end on the recording's clock, s: inside its first and last rows.
fn window(
    path: &Path,
    f: &ScenarioFile,
    times: &[f64],
    start_s: Option<f64>,
) -> Result<(f64, f64), InputError> {
    let (first, last) = (times[0], times[times.len() - 1]);
    let start = start_s.unwrap_or(first);
    if !(first..=last).contains(&start) {
        return Err(InputError::new(
            path,
            "leader.start_s",
            format!("{start} s is outside the recording's [{first}, {last}] s"),
        ));
    }
    let end = start + f.run.duration_s;
    if end > last + 1e-9 {
        return Err(InputError::new(
            path,
            "run.duration_s",
            format!(
                "the run ends at the recording's {end} s (start_s {start} s + {} s), past its last row at {last} s",
                f.run.duration_s
            ),
        ));
    }
    Ok((start, end))
}

fn median(x: &mut [f64]) -> f64 {
    x.sort_by(f64::total_cmp);
    let n = x.len();
    if n % 2 == 1 {
        x[n / 2]
    } else {
        0.5 * (x[n / 2 - 1] + x[n / 2])
    }
}

/// The first row by which the speed of an acceleration recording is negative on [start, end].
fn check_speed_stays_positive<'r>(
    p: &SpeedProfile,
    rows: &'r [Row],
    start: f64,
    end: f64,
) -> Result<(), (&'r Row, f64)> {
    for (k, w) in rows.windows(2).enumerate() {
        let (t0, t1) = (w[0].time_s, w[1].time_s);
        if t1 < start || t0 > end {
            continue;
        }
        // v is quadratic on a segment: its least value is at an end or where a crosses zero.
        let (a0, a1) = (w[0].value, w[1].value);
        let mut at = vec![t0.max(start), t1.min(end)];
        if a0 < 0.0 && a1 > 0.0 {
            at.push(t0 + (t1 - t0) * a0 / (a0 - a1));
        }
        for t in at.into_iter().filter(|t| (start..=end).contains(t)) {
            let v = p.speed(t);
            if v < 0.0 {
                return Err((&rows[k + 1], v));
            }
        }
    }
    Ok(())
}
