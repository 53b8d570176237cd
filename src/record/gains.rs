//! The recording side of a platoon's gains: each follower's law after the edits its controller
//! reported, so the gains in force and the reason of a refusal are known where the run is recorded.

use crate::core::{Command, Gain};
use crate::onboard::requests::in_world_reason;
use crate::onboard::tuner::Tuner;
use crate::scenario::tuning::GainEditRecord;
use crate::scenario::Scenario;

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
        Self {
            tuners: (1..=scenario.follower_count())
                .map(|i| {
                    let law = &scenario.followers[i - 1].law;
                    (!law.tunable_gains().is_empty()).then(|| Tuner::new(scenario, i))
                })
                .collect(),
            in_world: scenario
                .followers
                .iter()
                .map(|f| f.law.in_world())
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
                None if self.in_world[i] => Some(in_world_reason(i + 1)),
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
