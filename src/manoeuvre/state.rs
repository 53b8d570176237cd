//! The states a manoeuvre reports, by the names summary.json gives them. Each kind's own state
//! (with its data) says which of these it is; waiting, completed and failed are every kind's.

use serde::{Deserialize, Serialize};

/// A state of a manoeuvre's state machine (after plexe-pyapi's), as events and reports name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, strum::Display)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case")]
pub enum ManoeuvreState {
    Waiting,
    Inserting,
    CuttingIn,
    InGap,
    CuttingOut,
    GoingToPosition,
    CatchingUp,
    WaitingForRoom,
    ChangingLane,
    OpeningGap,
    Leaving,
    ClosingUp,
    Completed,
    Failed,
}

impl ManoeuvreState {
    /// Completed or failed: nothing follows.
    pub fn is_final(self) -> bool {
        matches!(self, ManoeuvreState::Completed | ManoeuvreState::Failed)
    }
}

#[cfg(test)]
mod tests {
    use super::ManoeuvreState as S;

    #[test]
    fn a_state_is_shown_by_its_summary_json_name() {
        let all = [
            S::Waiting,
            S::Inserting,
            S::CuttingIn,
            S::InGap,
            S::CuttingOut,
            S::GoingToPosition,
            S::CatchingUp,
            S::WaitingForRoom,
            S::ChangingLane,
            S::OpeningGap,
            S::Leaving,
            S::ClosingUp,
            S::Completed,
            S::Failed,
        ];
        for s in all {
            assert_eq!(serde_json::to_string(&s).unwrap(), format!("\"{s}\""));
        }
    }
}
