//! Gains changed while the platoon drives: which gains a law has, whether a new value passes the
//! scenario validator, and the law rebuilt with it. The same check runs wherever a controller
//! takes an edit, live or scheduled by `[[gain_edits]]`.

use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::file::ControllerSection;
use super::validate::{check_law, Check};
use super::Scenario;
use crate::core::{AnyController, Command, Gain};
use crate::error::InputError;

/// `[[gain_edits]]`: follower `follower`'s gain `gain` becomes `value` from step `step` on.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GainEditSpec {
    pub step: u64,
    pub follower: usize,
    pub gain: Gain,
    pub value: f64,
}

impl ControllerSection {
    /// The gains that can change live, with their values; empty for laws that cannot be retuned.
    pub fn tunable_gains(&self) -> Vec<(Gain, f64)> {
        match *self {
            ControllerSection::EtEsoDsc {
                k1,
                k2,
                k3,
                kappa1,
                kappa2,
                l,
                b_hat,
                h1,
                h2,
                trigger_threshold_n,
                ..
            } => vec![
                (Gain::K1, k1),
                (Gain::K2, k2),
                (Gain::K3, k3),
                (Gain::Kappa1, kappa1),
                (Gain::Kappa2, kappa2),
                (Gain::L, l),
                (Gain::BHat, b_hat),
                (Gain::H1, h1),
                (Gain::H2, h2),
                (Gain::TriggerThresholdN, trigger_threshold_n),
            ],
            ControllerSection::Linear { kp, kv, ka, kd } => vec![
                (Gain::Kp, kp),
                (Gain::Kv, kv),
                (Gain::Ka, ka),
                (Gain::Kd, kd),
            ],
            _ => Vec::new(),
        }
    }

    /// The same law with `gain` set to `value`; None when the law has no such live gain.
    pub fn with_gain(&self, gain: Gain, value: f64) -> Option<Self> {
        let mut law = *self;
        let slot = match (&mut law, gain) {
            (ControllerSection::EtEsoDsc { k1, .. }, Gain::K1) => k1,
            (ControllerSection::EtEsoDsc { k2, .. }, Gain::K2) => k2,
            (ControllerSection::EtEsoDsc { k3, .. }, Gain::K3) => k3,
            (ControllerSection::EtEsoDsc { kappa1, .. }, Gain::Kappa1) => kappa1,
            (ControllerSection::EtEsoDsc { kappa2, .. }, Gain::Kappa2) => kappa2,
            (ControllerSection::EtEsoDsc { l, .. }, Gain::L) => l,
            (ControllerSection::EtEsoDsc { b_hat, .. }, Gain::BHat) => b_hat,
            (ControllerSection::EtEsoDsc { h1, .. }, Gain::H1) => h1,
            (ControllerSection::EtEsoDsc { h2, .. }, Gain::H2) => h2,
            (
                ControllerSection::EtEsoDsc {
                    trigger_threshold_n,
                    ..
                },
                Gain::TriggerThresholdN,
            ) => trigger_threshold_n,
            (ControllerSection::Linear { kp, .. }, Gain::Kp) => kp,
            (ControllerSection::Linear { kv, .. }, Gain::Kv) => kv,
            (ControllerSection::Linear { ka, .. }, Gain::Ka) => ka,
            (ControllerSection::Linear { kd, .. }, Gain::Kd) => kd,
            _ => return None,
        };
        *slot = value;
        Some(law)
    }
}

/// Follower i's law as it stands after the edits so far, and the check every new edit passes.
#[derive(Clone, Debug)]
pub struct Tuner {
    scenario: Arc<Scenario>,
    follower: usize,
    law: ControllerSection,
}

impl Tuner {
    /// Follower `follower` (1-based) of `scenario`, with its law as built.
    pub fn new(scenario: Arc<Scenario>, follower: usize) -> Self {
        let law = scenario.followers[follower - 1].law;
        Self {
            scenario,
            follower,
            law,
        }
    }

    /// The live gains and their values now.
    pub fn gains(&self) -> Vec<(Gain, f64)> {
        self.law.tunable_gains()
    }

    /// The law with `gain` at `value`, if the validator passes it: Err names the bound it breaks.
    pub fn check(&self, gain: Gain, value: f64) -> Result<ControllerSection, String> {
        let law = self.law.with_gain(gain, value).ok_or_else(|| {
            let names: Vec<&str> = self.gains().iter().map(|(g, _)| g.as_str()).collect();
            match names.is_empty() {
                true => format!(
                    "follower {}'s law {} cannot be retuned live (et_eso_dsc and linear can)",
                    self.follower,
                    super::law_kind(&self.law).as_str()
                ),
                false => format!(
                    "follower {}'s law {} has no gain {gain} (its gains: {})",
                    self.follower,
                    super::law_kind(&self.law).as_str(),
                    names.join(", ")
                ),
            }
        })?;
        let s = &self.scenario;
        check_law(&Check::new(&s.path), &s.file, &self.key(), &law).map_err(|e| e.to_string())?;
        Ok(law)
    }

    /// Takes `gain` = `value` if the validator passes it, and returns the law rebuilt with it.
    pub fn retune(&mut self, gain: Gain, value: f64) -> Result<AnyController, String> {
        let law = self.check(gain, value)?;
        let s = &self.scenario;
        let gap = s.followers[self.follower - 1].spacing_m - s.vehicle_length_m;
        let built = s
            .controller(&law, gap)
            .ok_or_else(|| format!("follower {}'s law runs inside the world", self.follower))?;
        self.law = law;
        Ok(built)
    }

    /// Takes `gain` = `value` if the validator passes it, without building the law.
    pub fn follow(&mut self, gain: Gain, value: f64) -> Result<(), String> {
        self.law = self.check(gain, value)?;
        Ok(())
    }

    /// The scenario key of the follower's law, as the validator names it.
    fn key(&self) -> String {
        let f = &self.scenario.file;
        match f
            .controller_override
            .iter()
            .rposition(|o| o.followers.contains(&self.follower))
        {
            Some(k) => format!("controller_override[{}].law", k + 1),
            None => "controller".into(),
        }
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

/// The recording side of a platoon's gains: each follower's law after the edits its controller
/// reported, so the gains in force and the reason of a refusal are known where the run is recorded.
#[derive(Clone, Debug)]
pub struct GainBook {
    tuners: Vec<Option<Tuner>>,
    /// Whether follower i (index i - 1) is driven by SUMO's CC model inside the world.
    in_world: Vec<bool>,
}

impl GainBook {
    /// The gains of `scenario` as built, for followers whose controllers take edits.
    pub fn new(scenario: &Scenario) -> Self {
        let shared = Arc::new(scenario.clone());
        Self {
            tuners: (1..=scenario.follower_count())
                .map(|i| {
                    let law = &scenario.followers[i - 1].law;
                    (!law.tunable_gains().is_empty()).then(|| Tuner::new(shared.clone(), i))
                })
                .collect(),
            in_world: scenario
                .followers
                .iter()
                .map(|f| matches!(f.law, ControllerSection::SumoCc { .. }))
                .collect(),
        }
    }

    /// The edits in step `step`'s commands (follower i's at index i - 1), as records.
    pub fn take(&mut self, step: u64, time_s: f64, commands: &[Command]) -> Vec<GainEditRecord> {
        let mut out = Vec::new();
        for (i, c) in commands.iter().enumerate() {
            let Some(e) = c.gain_edit else { continue };
            let checked = match &mut self.tuners[i] {
                Some(t) if e.accepted => t.follow(e.gain, e.value).err(),
                Some(t) => t.check(e.gain, e.value).err(),
                None if self.in_world[i] => Some(crate::onboard::requests::in_world_reason(i + 1)),
                None => Some("the law takes no gain edits".into()),
            };
            let reason = match (e.accepted, checked) {
                (false, reason) => {
                    Some(reason.unwrap_or_else(|| "refused by the controller".into()))
                }
                (true, None) => None,
                // A controller that took what this side's validator refuses: say so.
                (true, Some(r)) => Some(format!("taken by the controller, though here: {r}")),
            };
            out.push(GainEditRecord {
                step,
                time_s,
                follower: i + 1,
                gain: e.gain,
                value: e.value,
                accepted: e.accepted,
                reason,
            });
        }
        out
    }

    /// Follower i's live gains in force (index i - 1); empty for laws that take none.
    pub fn gains(&self) -> impl Iterator<Item = Vec<(Gain, f64)>> + '_ {
        self.tuners
            .iter()
            .map(|t| t.as_ref().map(Tuner::gains).unwrap_or_default())
    }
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
