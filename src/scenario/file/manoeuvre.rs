//! `[[manoeuvres]]`: changes of the platoon during a run, in SUMO.

use serde::{Deserialize, Serialize};

/// One manoeuvre. Each starts at `start_s` and must reach its last state within `timeout_s`
/// of entering each state, else it fails with the reason.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ManoeuvreSection {
    /// A car that SUMO drives, with no controller and no V2V, is put on `from_lane` beside the
    /// gap in front of `follower` and changes into it without cooperation; at `leave_s` it
    /// changes back out.
    CutIn {
        start_s: f64,
        follower: usize,
        /// The car's SUMO id (new to the network) and its vType in the route file.
        vehicle_id: String,
        vehicle_type: String,
        from_lane: u32,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        leave_s: Option<f64>,
        /// How long a follower takes to absorb the jump of its gap, s.
        #[serde(default = "default_settle_s")]
        settle_s: f64,
        #[serde(default = "default_timeout_s")]
        timeout_s: f64,
    },
    /// `follower`, a car SUMO drives on `from_lane` from the start (its controller idle), takes
    /// its place in the platoon: it moves beside its slot, the member behind the slot opens its
    /// gap by `open_gap_m` over `ramp_s`, it changes into the gap and its law takes it over.
    Join {
        start_s: f64,
        follower: usize,
        from_lane: u32,
        /// How much faster or slower than the vehicle ahead of its slot it may drive, m/s.
        #[serde(default = "default_approach_mps")]
        approach_mps: f64,
        /// Default: the platoon's spacing_m, room for one car at the nominal gap.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        open_gap_m: Option<f64>,
        #[serde(default = "default_ramp_s")]
        ramp_s: f64,
        #[serde(default = "default_settle_s")]
        settle_s: f64,
        #[serde(default = "default_timeout_s")]
        timeout_s: f64,
    },
    /// The platoon splits in front of `follower`: it opens its gap by `open_gap_m` over
    /// `ramp_s`, then leads the rear part, driven by SUMO in lane at `cruise_speed_mps` (default:
    /// its speed at the split); the followers behind it follow it.
    Split {
        start_s: f64,
        follower: usize,
        #[serde(default = "default_open_gap_m")]
        open_gap_m: f64,
        #[serde(default = "default_ramp_s")]
        ramp_s: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        cruise_speed_mps: Option<f64>,
        #[serde(default = "default_timeout_s")]
        timeout_s: f64,
    },
    /// `follower` leads a second platoon from the start, the followers behind it following it,
    /// driven by SUMO in lane at its initial speed. From `start_s` it catches up with the vehicle
    /// ahead at up to `approach_mps` faster; at its place behind it, its law takes it over.
    Merge {
        start_s: f64,
        follower: usize,
        #[serde(default = "default_approach_mps")]
        approach_mps: f64,
        #[serde(default = "default_settle_s")]
        settle_s: f64,
        #[serde(default = "default_timeout_s")]
        timeout_s: f64,
    },
    /// Every member changes to `lane` in the same step (Plexe's mode), once the lane is clear.
    LaneChange {
        start_s: f64,
        lane: u32,
        #[serde(default = "default_timeout_s")]
        timeout_s: f64,
    },
    /// `follower` opens its gap by `open_gap_m` over `ramp_s`, changes to `lane` and is handed to
    /// SUMO's driver; the follower behind it closes up on the vehicle ahead of it.
    Leave {
        start_s: f64,
        follower: usize,
        lane: u32,
        /// Where SUMO's driver takes it once it has left (an edge, e.g. an off-ramp); default:
        /// the rest of the platoon's route.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        exit_edge: Option<String>,
        #[serde(default = "default_open_gap_m")]
        open_gap_m: f64,
        #[serde(default = "default_ramp_s")]
        ramp_s: f64,
        #[serde(default = "default_settle_s")]
        settle_s: f64,
        #[serde(default = "default_timeout_s")]
        timeout_s: f64,
    },
}

/// How close to its place a joiner or a merging leader must come before its law takes it over, m.
pub const AT_PLACE_M: f64 = 0.5;

fn default_settle_s() -> f64 {
    8.0
}

fn default_timeout_s() -> f64 {
    20.0
}

fn default_open_gap_m() -> f64 {
    10.0
}

fn default_approach_mps() -> f64 {
    2.0
}

fn default_ramp_s() -> f64 {
    5.0
}

impl ManoeuvreSection {
    /// The name in files and summaries.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::CutIn { .. } => "cut_in",
            Self::Join { .. } => "join",
            Self::Split { .. } => "split",
            Self::Merge { .. } => "merge",
            Self::LaneChange { .. } => "lane_change",
            Self::Leave { .. } => "leave",
        }
    }

    pub fn start_s(&self) -> f64 {
        match self {
            Self::CutIn { start_s, .. }
            | Self::Join { start_s, .. }
            | Self::Split { start_s, .. }
            | Self::Merge { start_s, .. }
            | Self::LaneChange { start_s, .. }
            | Self::Leave { start_s, .. } => *start_s,
        }
    }

    pub fn timeout_s(&self) -> f64 {
        match self {
            Self::CutIn { timeout_s, .. }
            | Self::Join { timeout_s, .. }
            | Self::Split { timeout_s, .. }
            | Self::Merge { timeout_s, .. }
            | Self::LaneChange { timeout_s, .. }
            | Self::Leave { timeout_s, .. } => *timeout_s,
        }
    }

    /// The follower it concerns; None: the whole platoon.
    pub fn follower(&self) -> Option<usize> {
        match self {
            Self::CutIn { follower, .. }
            | Self::Join { follower, .. }
            | Self::Split { follower, .. }
            | Self::Merge { follower, .. }
            | Self::Leave { follower, .. } => Some(*follower),
            Self::LaneChange { .. } => None,
        }
    }

    /// The followers whose gap it moves by design while it runs, of `followers` in line: |e| <= δ
    /// is not judged on them from its first state to its last. A cut-in's and a merge's
    /// follower, a split's new head; a join's joiner and a leave's leaver, with the member behind.
    pub fn delta_exempt(&self, followers: usize) -> Vec<usize> {
        let behind = |k: usize| (k < followers).then_some(k + 1);
        match self {
            Self::CutIn { follower, .. }
            | Self::Merge { follower, .. }
            | Self::Split { follower, .. } => vec![*follower],
            Self::Join { follower, .. } | Self::Leave { follower, .. } => {
                std::iter::once(*follower)
                    .chain(behind(*follower))
                    .collect()
            }
            Self::LaneChange { .. } => Vec::new(),
        }
    }

    /// The follower that joins in it, if it is a join.
    pub fn joiner(&self) -> Option<usize> {
        match self {
            Self::Join { follower, .. } => Some(*follower),
            _ => None,
        }
    }

    /// The follower that is no member until it completes: a joiner, or a merging leader.
    pub fn newcomer(&self) -> Option<usize> {
        match self {
            Self::Join { follower, .. } | Self::Merge { follower, .. } => Some(*follower),
            _ => None,
        }
    }

    /// The earliest time it can complete, s: its start, a cut-in's leave, plus the ramps and
    /// settling times it waits out whatever the traffic.
    pub fn earliest_end_s(&self) -> f64 {
        match self {
            Self::CutIn {
                leave_s: Some(l), ..
            } => *l,
            Self::CutIn {
                start_s, settle_s, ..
            }
            | Self::Merge {
                start_s, settle_s, ..
            } => start_s + settle_s,
            Self::Join {
                start_s,
                ramp_s,
                settle_s,
                ..
            } => start_s + ramp_s + settle_s,
            Self::Split {
                start_s, ramp_s, ..
            }
            | Self::Leave {
                start_s, ramp_s, ..
            } => start_s + ramp_s,
            Self::LaneChange { start_s, .. } => *start_s,
        }
    }

    /// The latest time it may still be running, s, for the overlap check: a cut-in's leave
    /// time (or start) and a leave's or a join's ramp, plus one timeout (a join's approach,
    /// ramp, lane change and closing up each have one).
    pub fn latest_end_s(&self) -> f64 {
        let from = match self {
            Self::CutIn {
                leave_s: Some(l), ..
            } => *l,
            Self::Leave {
                start_s, ramp_s, ..
            } => start_s + ramp_s,
            Self::Join {
                start_s,
                ramp_s,
                timeout_s,
                ..
            } => start_s + ramp_s + 3.0 * timeout_s,
            Self::Split {
                start_s, ramp_s, ..
            } => start_s + ramp_s,
            Self::Merge {
                start_s, timeout_s, ..
            } => start_s + timeout_s,
            _ => self.start_s(),
        };
        from + self.timeout_s()
    }
}
