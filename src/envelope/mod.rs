//! Spacing-error envelopes: bound files kept next to each scenario, checked against runs.
//!
//! `rule` is the one kind of bound (a quantity of the run's figures, on a window, per follower,
//! from above or below) and its table of quantities; `file` reads the TOML file into rules and
//! validates it; `check` evaluates rules against a run's figures and `record` writes new rules
//! from a measured run; all are pure. `report` renders the outcome (table, JSON, JUnit). This
//! module is the I/O edge: it reads run directories (streaming trace.csv or trace.parquet) and
//! envelope files, and runs a scenario for a test. It never changes a run's files except to
//! leave `envelope.toml` and `check.json` in a run directory it checked after the run.
//!
//! A user's own test runs a scenario in the pure-model backend and asserts its envelope:
//!
//! ```
//! use std::path::Path;
//! use platoon::envelope;
//!
//! # fn main() -> anyhow::Result<()> {
//! let out = tempfile::tempdir()?;
//! let scenario = Path::new("sumo_scenarios/paper_straight/eps_0_1.toml");
//! // Runs the scenario and checks it against sumo_scenarios/paper_straight/eps_0_1.envelope.toml.
//! let report = envelope::run_pure_and_check(scenario, out.path())?;
//! assert!(report.passed(), "{}", report.table());
//!
//! // Or check an existing run directory against any envelope.
//! let env = envelope::Envelope::load(Path::new("sumo_scenarios/paper_straight/eps_0_1.envelope.toml"))?;
//! let again = envelope::check_run(&env, out.path())?;
//! assert_eq!(again.violations().count(), 0);
//! # Ok(())
//! # }
//! ```

pub mod check;
pub mod file;
pub mod record;
pub mod report;
pub mod rule;

use std::path::{Path, PathBuf};

use anyhow::Context;

pub use check::{evaluate, fit, windows};
pub use file::Envelope;
pub use record::{record, Margin, Provenance};
pub use report::{Outcome, Report, Sense};
pub use rule::{Limit, PerFollower, Quantity, Rule};

use crate::error::InputError;
use crate::record::figures::{Figures, Window};
use crate::record::series::PlotSeries;
use crate::record::trace::{CSV_FILE, PARQUET_FILE};
use crate::record::{Summary, Trace};
use crate::runner::{self, RunOptions};
use crate::scenario::Scenario;
use crate::transport::local::LocalTransport;
use crate::world::pure::PureWorld;

/// The copy of the checked envelope left in a run directory by `check_after_run`.
pub const RUN_DIR_ENVELOPE: &str = "envelope.toml";

/// A run directory read back: its summary; its trace is streamed by `read`.
#[derive(Clone, Debug)]
pub struct RunRecord {
    pub dir: PathBuf,
    pub summary: Summary,
}

impl RunRecord {
    /// Reads summary.json; a missing or malformed file is an input error.
    pub fn load(dir: &Path) -> Result<Self, InputError> {
        let summary_path = dir.join("summary.json");
        let text = std::fs::read_to_string(&summary_path).map_err(|e| {
            InputError::new(
                &summary_path,
                "(file)",
                format!("cannot read: {e} (is {} a run directory?)", dir.display()),
            )
        })?;
        let summary: Summary = serde_json::from_str(&text).map_err(|e| {
            InputError::new(
                &summary_path,
                format!("line {}", e.line()),
                format!("malformed: {e}"),
            )
        })?;
        Ok(Self {
            dir: dir.to_path_buf(),
            summary,
        })
    }

    /// The run's trace file and the digest summary.json gives it: trace.csv, or trace.parquet
    /// for a run that wrote only that (`--trace-format parquet`).
    pub fn trace_file(&self) -> (PathBuf, Option<&str>) {
        let s = &self.summary;
        match (&s.trace_sha256, &s.trace_parquet_sha256) {
            (None, Some(d)) => (self.dir.join(PARQUET_FILE), Some(d)),
            (d, _) => (self.dir.join(CSV_FILE), d.as_deref()),
        }
    }

    /// Streams the trace (`trace_file`) into figures on `windows` (and into `series`), and
    /// checks that it is the trace summary.json was written for: the same followers and steps,
    /// and its SHA-256.
    pub fn read(
        &self,
        windows: &[Window],
        mut series: Option<&mut PlotSeries>,
    ) -> Result<(Trace, Figures), InputError> {
        let s = &self.summary;
        let limits = s.followers.iter().map(|f| f.law_force_limits).collect();
        let mut fig =
            Figures::new(s.followers.len(), windows, s.transient_s).with_law_limits(limits);
        let (path, digest) = self.trace_file();
        let name = path.file_name().map_or("".into(), |n| n.to_string_lossy());
        let trace = Trace::read(&path, s.trace_every, |r| {
            fig.push(r);
            if let Some(p) = series.as_deref_mut() {
                p.push(r);
            }
        })?;
        let summary_path = self.dir.join("summary.json");
        let last = trace.last_step.map_or(0, |k| k + 1);
        if (trace.steps > 0 && trace.followers != s.followers.len()) || last != s.steps_recorded {
            return Err(InputError::new(
                &summary_path,
                "steps_recorded",
                format!(
                    "does not match {name}: summary has {} followers and {} steps, the trace {} and {last}",
                    s.followers.len(),
                    s.steps_recorded,
                    trace.followers
                ),
            ));
        }
        let key = if name == PARQUET_FILE {
            "trace_parquet_sha256"
        } else {
            "trace_sha256"
        };
        match digest {
            Some(d) if d == trace.sha256 => Ok((trace, fig)),
            Some(d) => Err(InputError::new(
                &summary_path,
                key,
                format!(
                    "is {d}, but {name} beside it has SHA-256 {}: this summary belongs to another trace",
                    trace.sha256
                ),
            )),
            None => Err(InputError::new(
                &summary_path,
                key,
                format!(
                    "is null: the run could not finish {name} ({})",
                    s.failure.as_deref().unwrap_or("no failure recorded")
                ),
            )),
        }
    }

    /// Checks that the run was made from `scenario` (its fingerprint, under its comparison law).
    pub fn made_from(&self, scenario: &Scenario) -> Result<(), InputError> {
        let (want, got) = (scenario.fingerprint(), &self.summary.scenario_fingerprint);
        if want == *got {
            return Ok(());
        }
        Err(InputError::new(
            &self.dir.join("summary.json"),
            "scenario_fingerprint",
            format!(
                "is {got}, but {} gives {want}: the run was not made from this scenario",
                scenario.path.display()
            ),
        ))
    }
}

/// Checks the run in `run_dir` against `envelope`.
pub fn check_run(envelope: &Envelope, run_dir: &Path) -> Result<Report, InputError> {
    let run = RunRecord::load(run_dir)?;
    let (_, fig) = run.read(&windows(envelope), None)?;
    evaluate(envelope, &fig, &run.summary, run_dir)
}

/// The envelope kept next to a scenario file: `<stem>.<backend>.envelope.toml` when it exists
/// (for figures that only hold on one backend), else `<stem>.envelope.toml`; None when neither does.
/// A run under a comparison law `law` uses `<stem>.<law>` for `<stem>`.
pub fn find_envelope(
    scenario_path: &Path,
    law: Option<&str>,
    backend: Option<&str>,
) -> Option<PathBuf> {
    let stem = scenario_path.file_stem()?.to_str()?;
    let stem = match law {
        Some(l) => format!("{stem}.{l}"),
        None => stem.to_string(),
    };
    let dir = scenario_path.parent().unwrap_or(Path::new(""));
    backend
        .map(|b| dir.join(format!("{stem}.{b}.envelope.toml")))
        .into_iter()
        .chain(std::iter::once(dir.join(format!("{stem}.envelope.toml"))))
        .find(|p| p.is_file())
}

/// After a run: checks its summary and in-memory figures (kept on `windows(envelope)`) against
/// `envelope`, and leaves a copy of the envelope (`envelope.toml`) and the report (`check.json`)
/// in the run directory.
pub fn check_after_run(
    envelope: &Envelope,
    summary: &Summary,
    figures: &Figures,
    run_dir: &Path,
) -> anyhow::Result<Report> {
    let report = evaluate(envelope, figures, summary, run_dir)?;
    let copy = run_dir.join(RUN_DIR_ENVELOPE);
    let text = run_copy(envelope, &summary.scenario_fingerprint)?;
    std::fs::write(&copy, text).with_context(|| format!("writing {}", copy.display()))?;
    let json = run_dir.join("check.json");
    std::fs::write(&json, report.json() + "\n")
        .with_context(|| format!("writing {}", json.display()))?;
    Ok(report)
}

/// The run folder's copy of `envelope`: a comment naming the original, then its text with
/// `[envelope] scenario_fingerprint` set to the run's, so that no other run passes for it.
fn run_copy(envelope: &Envelope, fingerprint: &str) -> anyhow::Result<String> {
    let mut doc: toml_edit::DocumentMut = envelope
        .text
        .parse()
        .with_context(|| format!("re-reading {}", envelope.path.display()))?;
    doc["envelope"]["scenario_fingerprint"] = toml_edit::value(fingerprint);
    let origin = std::fs::canonicalize(&envelope.path).unwrap_or(envelope.path.clone());
    Ok(format!(
        "# Copied from {} by the end-of-run check, for the run with scenario_fingerprint {fingerprint}.\n{doc}",
        origin.display()
    ))
}

/// Runs a scenario in the pure-model backend into `out_dir` (no figures) and checks it against
/// the envelope next to the scenario file; no envelope there is an input error.
pub fn run_pure_and_check(scenario_path: &Path, out_dir: &Path) -> anyhow::Result<Report> {
    let scenario = Scenario::load(scenario_path)?;
    let no_envelope = || {
        InputError::new(
            scenario_path,
            "(file)",
            format!(
                "has no envelope: expected {}",
                envelope_path_for(scenario_path, None).display()
            ),
        )
    };
    // Before anything is written: the envelope exists and can fit this run.
    let path = find_envelope(&scenario.path, None, Some("pure")).ok_or_else(no_envelope)?;
    let envelope = Envelope::load(&path)?;
    let (n, duration_s) = (scenario.follower_count(), scenario.run.duration_s);
    fit(&envelope, n, duration_s)?;
    let mut world = PureWorld::new(std::slice::from_ref(&scenario))?;
    let mut transport = LocalTransport::new(crate::assemble::onboard(&scenario));
    let opts = RunOptions {
        windows: windows(&envelope),
        ..RunOptions::into_dir(out_dir)
    };
    let run = runner::run(&scenario, &mut world, &mut transport, &opts)?.ok()?;
    check_after_run(&envelope, &run.summary, &run.figures, out_dir)
}

/// `<stem>.envelope.toml` (or `<stem>.<law>.envelope.toml`) next to the scenario file.
pub fn envelope_path_for(scenario_path: &Path, law: Option<&str>) -> PathBuf {
    let stem = scenario_path
        .file_stem()
        .map_or("scenario".into(), |s| s.to_string_lossy());
    let law = law.map(|l| format!(".{l}")).unwrap_or_default();
    scenario_path.with_file_name(format!("{stem}{law}.envelope.toml"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_folder_copy_carries_the_run_fingerprint() {
        for text in [
            "[[gap]]\nmin_m = 1.0\n",
            "[envelope]\nfollowers = 2\n[[gap]]\nmin_m = 1.0\n",
        ] {
            let env = Envelope::parse(Path::new("e.toml"), text).unwrap();
            let copy = run_copy(&env, "abc").unwrap();
            let back = Envelope::parse(Path::new("copy.toml"), &copy).unwrap();
            assert_eq!(
                back.header.scenario_fingerprint.as_deref(),
                Some("abc"),
                "{copy}"
            );
            assert_eq!(back.rules.len(), 1);
        }
    }
}
