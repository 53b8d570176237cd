//! The gains that can change while the platoon drives, and the edits a controller handled.
//! `AnyController::retune` (controller.rs) takes them and keeps the law's state.

use serde::{Deserialize, Serialize};

/// A gain that can change while the platoon drives, named as in the scenario's `[controller]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gain {
    K1,
    K2,
    K3,
    Kappa1,
    Kappa2,
    L,
    BHat,
    H1,
    H2,
    TriggerThresholdN,
    Kp,
    Kv,
    Ka,
    Kd,
}

impl Gain {
    /// The scenario key.
    pub fn as_str(self) -> &'static str {
        match self {
            Gain::K1 => "k1",
            Gain::K2 => "k2",
            Gain::K3 => "k3",
            Gain::Kappa1 => "kappa1",
            Gain::Kappa2 => "kappa2",
            Gain::L => "l",
            Gain::BHat => "b_hat",
            Gain::H1 => "h1",
            Gain::H2 => "h2",
            Gain::TriggerThresholdN => "trigger_threshold_n",
            Gain::Kp => "kp",
            Gain::Kv => "kv",
            Gain::Ka => "ka",
            Gain::Kd => "kd",
        }
    }
}

impl std::fmt::Display for Gain {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A gain change a controller handled at a step: taken (in force from that step) or refused.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainEdit {
    pub gain: Gain,
    pub value: f64,
    pub accepted: bool,
}
