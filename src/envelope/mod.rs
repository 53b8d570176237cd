//! Spacing-error envelopes: bound files kept next to each scenario, checked against runs.
//!
//! `file` is the TOML shape and its validation, `check` evaluates an envelope against a run in
//! memory and `record` writes a new envelope from a measured run; both are pure. `report` renders
//! the outcome (table, JSON, JUnit). This module is the I/O edge: it reads run directories and
//! envelope files, and runs a scenario for a test. It never changes a run's files except to leave
//! `envelope.toml` and `check.json` in a run directory it checked after the run.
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

use std::path::{Path, PathBuf};

use anyhow::Context;

pub use check::evaluate;
pub use file::{Envelope, EnvelopeFile, PerFollower};
pub use record::{record, Margin, Provenance};
pub use report::{Outcome, Report, Sense};

use crate::error::InputError;
use crate::record::{Summary, Trace};
use crate::runner::{self, RunOptions};
use crate::scenario::Scenario;
use crate::transport::local::LocalTransport;
use crate::world::pure::PureWorld;

/// The copy of the checked envelope left in a run directory by `check_after_run`.
pub const RUN_DIR_ENVELOPE: &str = "envelope.toml";

/// A run directory read back: its trace and its summary.
#[derive(Clone, Debug)]
pub struct RunRecord {
    pub dir: PathBuf,
    pub trace: Trace,
    pub summary: Summary,
}

impl RunRecord {
    /// Reads trace.csv and summary.json; a missing, malformed or truncated file is an input error.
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
        let trace = Trace::from_csv(&dir.join("trace.csv"))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            trace,
            summary,
        })
    }
}

/// Checks the run in `run_dir` against `envelope`.
pub fn check_run(envelope: &Envelope, run_dir: &Path) -> Result<Report, InputError> {
    let run = RunRecord::load(run_dir)?;
    evaluate(envelope, &run.trace, &run.summary, run_dir)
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

/// After a run: checks `run_dir` against the scenario's envelope, when it has one, and leaves a
/// copy of that envelope (`envelope.toml`) and the report (`check.json`) in the run directory.
pub fn check_after_run(scenario: &Scenario, run_dir: &Path) -> anyhow::Result<Option<Report>> {
    let run = RunRecord::load(run_dir)?;
    let law = scenario.law_name.as_deref();
    let Some(path) = find_envelope(&scenario.path, law, Some(&run.summary.backend)) else {
        return Ok(None);
    };
    let envelope = Envelope::load(&path)?;
    let report = evaluate(&envelope, &run.trace, &run.summary, run_dir)?;
    let text = std::fs::read_to_string(&path)?;
    let copy = run_dir.join(RUN_DIR_ENVELOPE);
    let origin = std::fs::canonicalize(&path).unwrap_or(path.clone());
    std::fs::write(
        &copy,
        format!(
            "# Copied from {} by the end-of-run check.\n{text}",
            origin.display()
        ),
    )
    .with_context(|| format!("writing {}", copy.display()))?;
    let json = run_dir.join("check.json");
    std::fs::write(&json, report.json() + "\n")
        .with_context(|| format!("writing {}", json.display()))?;
    Ok(Some(report))
}

/// Runs a scenario in the pure-model backend into `out_dir` (no figures) and checks it against
/// the envelope next to the scenario file; no envelope there is an input error.
pub fn run_pure_and_check(scenario_path: &Path, out_dir: &Path) -> anyhow::Result<Report> {
    let scenario = Scenario::load(scenario_path)?;
    let mut world = PureWorld::new(&scenario)?;
    let mut transport = LocalTransport::new(scenario.controllers());
    let opts = RunOptions {
        out_dir: out_dir.to_path_buf(),
        stop: Default::default(),
        progress: false,
        plots: false,
    };
    runner::run(&scenario, &mut world, &mut transport, &opts)?;
    check_after_run(&scenario, out_dir)?.ok_or_else(|| {
        InputError::new(
            scenario_path,
            "(file)",
            format!(
                "has no envelope: expected {}",
                envelope_path_for(scenario_path, None).display()
            ),
        )
        .into()
    })
}

/// `<stem>.envelope.toml` (or `<stem>.<law>.envelope.toml`) next to the scenario file.
pub fn envelope_path_for(scenario_path: &Path, law: Option<&str>) -> PathBuf {
    let stem = scenario_path
        .file_stem()
        .map_or("scenario".into(), |s| s.to_string_lossy());
    let law = law.map(|l| format!(".{l}")).unwrap_or_default();
    scenario_path.with_file_name(format!("{stem}{law}.envelope.toml"))
}
