//! The states a manoeuvre reports, by the names summary.json gives them. Each kind's own state
//! (with its data) says which of these it is; waiting, completed and failed are every kind's.

use serde::{Deserialize, Serialize};

/// A state of a manoeuvre's state machine (after plexe-pyapi's), as events and reports name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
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
    /// Its name in summary.json (as serde writes it).
    fn name(self) -> &'static str {
        match self {
            ManoeuvreState::Waiting => "waiting",
            ManoeuvreState::Inserting => "inserting",
            ManoeuvreState::CuttingIn => "cutting_in",
            ManoeuvreState::InGap => "in_gap",
            ManoeuvreState::CuttingOut => "cutting_out",
            ManoeuvreState::GoingToPosition => "going_to_position",
            ManoeuvreState::CatchingUp => "catching_up",
            ManoeuvreState::WaitingForRoom => "waiting_for_room",
            ManoeuvreState::ChangingLane => "changing_lane",
            ManoeuvreState::OpeningGap => "opening_gap",
            ManoeuvreState::Leaving => "leaving",
            ManoeuvreState::ClosingUp => "closing_up",
            ManoeuvreState::Completed => "completed",
            ManoeuvreState::Failed => "failed",
        }
    }

    /// Completed or failed: nothing follows.
    pub fn is_final(self) -> bool {
        matches!(self, ManoeuvreState::Completed | ManoeuvreState::Failed)
    }
}

impl std::fmt::Display for ManoeuvreState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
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
