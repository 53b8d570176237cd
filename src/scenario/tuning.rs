//! Gains changed while the platoon drives: whether a new value passes the scenario validator (the
//! one check every controller and recorder runs, live or scheduled by `[[gain_edits]]`), and the
//! edits a finished run recorded.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::file::GainEditSpec;
use super::law::law_table;
use super::spec::Scenario;
use super::validate::law_context;
use crate::core::law::LawContext;
use crate::core::{Gain, LawSpec};
use crate::error::InputError;

/// What an edit of follower `follower`'s (1-based) law is checked against.
pub fn edit_context(s: &Scenario, follower: usize) -> LawContext {
    law_context(&s.source, &law_table(&s.source, follower))
}

/// `law` (follower `follower`'s law, 1-based, of the scenario file `path`) with `gain` at
/// `value`, if its bounds in `at` pass it: Err names the bound it breaks, or that the law has no
/// such live gain.
pub fn check_edit(
    path: &Path,
    at: &LawContext,
    follower: usize,
    law: &LawSpec,
    gain: Gain,
    value: f64,
) -> Result<LawSpec, String> {
    let edited = law.with_gain(gain, value).ok_or_else(|| {
        let gains = law.tunable_gains();
        let names: Vec<&str> = gains.iter().map(|(g, _)| g.as_str()).collect();
        match names.is_empty() {
            true => format!(
                "follower {follower}'s law {} cannot be retuned live (et_eso_dsc and linear can)",
                law.name()
            ),
            false => format!(
                "follower {follower}'s law {} has no gain {gain} (its gains: {})",
                law.name(),
                names.join(", ")
            ),
        }
    })?;
    match edited.law().validate(at) {
        Ok(()) => Ok(edited),
        Err(r) => Err(InputError::new(path, &r.key, r.reason).to_string()),
    }
}

/// A gain edit as the run records it: in summary.json's `gain_edits`, replayed by `--gain-edits`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GainEditRecord {
    pub step: u64,
    pub time_s: f64,
    pub follower: usize,
    pub gain: Gain,
    pub value: f64,
    /// Taken from `step` on; a refused edit left the gains as they were.
    pub accepted: bool,
    /// Why it was refused: the validator's bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// The edits a finished run's controllers took, from its summary.json (`source`: the file or its
/// run directory), as `[[gain_edits]]` for `scenario`.
pub fn recorded_edits(source: &Path, scenario: &str) -> Result<Vec<GainEditSpec>, InputError> {
    #[derive(Deserialize)]
    struct Recorded {
        scenario: String,
        #[serde(default)]
        gain_edits: Vec<GainEditRecord>,
    }
    let path = match source.is_dir() {
        true => source.join("summary.json"),
        false => source.to_path_buf(),
    };
    let bad = |reason: String| InputError::new(&path, "--gain-edits", reason);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| bad(format!("cannot read a run's summary.json: {e}")))?;
    let run: Recorded =
        serde_json::from_str(&text).map_err(|e| bad(format!("not a run's summary.json: {e}")))?;
    if run.scenario != scenario {
        return Err(bad(format!(
            "the run was of scenario '{}', not '{scenario}'",
            run.scenario
        )));
    }
    Ok(run
        .gain_edits
        .iter()
        .filter(|e| e.accepted)
        .map(|e| GainEditSpec {
            step: e.step,
            follower: e.follower,
            gain: e.gain,
            value: e.value,
        })
        .collect())
}
