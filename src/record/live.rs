//! Live frames: what a watcher of a running platoon sees (`platoon/<platoon>/live`), built from
//! the rows the recorder fills every step, one frame per 20 ms of simulated time.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::trace::TraceRow;
use crate::core::law::LawName;
use crate::record::gains::GainBook;

/// Simulated time between two frames, s.
pub const FRAME_PERIOD_S: f64 = 0.02;

/// One follower in a frame: the last step's values, what happened since the last frame, and the
/// gains in force.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LiveFollower {
    pub vehicle: u32,
    pub law: Option<LawName>,
    pub spacing_error_m: Option<f64>,
    pub force_n: Option<f64>,
    pub applied_force_n: Option<f64>,
    /// An actuator limit acted at some step since the last frame.
    pub saturated: bool,
    pub v2v_age_s: Option<f64>,
    /// Every event-trigger instant since the last frame, s.
    pub trigger_times_s: Vec<f64>,
    /// Sign changes of the force command since the last frame.
    #[serde(default)]
    pub force_reversals: u64,
    /// The live gains and their values in force (empty: the law takes no edits).
    pub gains: BTreeMap<String, f64>,
}

/// The platoon at one step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LiveFrame {
    pub step: u64,
    pub time_s: f64,
    pub steps_planned: u64,
    /// Steps from one frame to the next: a watcher that sees a larger step missed frames.
    #[serde(default)]
    pub every_steps: u64,
    pub followers: Vec<LiveFollower>,
}

/// Builds frames from every step's rows.
pub struct LiveFeed {
    every: u64,
    frame: LiveFrame,
    /// Each follower's last nonzero force sign (0 before one).
    signs: Vec<f64>,
}

impl LiveFeed {
    /// A feed of `followers` followers whose controllers run at `period_s`.
    pub fn new(period_s: f64, steps_planned: u64, followers: usize) -> Self {
        let followers: Vec<LiveFollower> = (1..=followers as u32)
            .map(|vehicle| LiveFollower {
                vehicle,
                law: None,
                spacing_error_m: None,
                force_n: None,
                applied_force_n: None,
                saturated: false,
                v2v_age_s: None,
                trigger_times_s: Vec::new(),
                force_reversals: 0,
                gains: BTreeMap::new(),
            })
            .collect();
        let every = ((FRAME_PERIOD_S / period_s).round() as u64).max(1);
        Self {
            every,
            signs: vec![0.0; followers.len()],
            frame: LiveFrame {
                step: 0,
                time_s: 0.0,
                steps_planned,
                every_steps: every,
                followers,
            },
        }
    }

    /// Takes one step's rows (leader first) and the gains in force; a frame when one is due.
    pub fn push(&mut self, rows: &[TraceRow], gains: &GainBook) -> Option<&LiveFrame> {
        let first = rows.first()?;
        self.frame.step = first.step;
        self.frame.time_s = first.time_s;
        let followers = self.frame.followers.iter_mut().zip(&mut self.signs);
        for ((f, last_sign), r) in followers.zip(&rows[1..]) {
            if let Some(u) = r.force_n.filter(|u| *u != 0.0) {
                f.force_reversals += u64::from(*last_sign != 0.0 && u.signum() != *last_sign);
                *last_sign = u.signum();
            }
            f.law = r.law;
            f.spacing_error_m = r.spacing_error_m;
            f.force_n = r.force_n;
            f.applied_force_n = r.applied_force_n;
            f.saturated |= r.saturated == Some(true);
            f.v2v_age_s = r.v2v_age_s;
            if r.triggered == Some(true) {
                f.trigger_times_s.push(r.time_s);
            }
        }
        if !first.step.is_multiple_of(self.every) {
            return None;
        }
        for (f, g) in self.frame.followers.iter_mut().zip(gains.gains()) {
            f.gains = g
                .iter()
                .map(|(g, v)| (g.as_str().to_string(), *v))
                .collect();
        }
        Some(&self.frame)
    }

    /// Starts the next frame's counts (after the due frame was sent).
    pub fn sent(&mut self) {
        for f in &mut self.frame.followers {
            f.saturated = false;
            f.force_reversals = 0;
            f.trigger_times_s.clear();
        }
    }
}
