//! The safety supervisor's interventions (`core::supervisor`), counted from the trace's `mode`
//! column and the command it replaced: episodes of consecutive supervised steps. Pure.

use serde::{Deserialize, Serialize};

use super::trace::TraceRow;
use crate::core::Mode;

/// One follower's interventions on one window, step by step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InterventionTally {
    /// Episodes: runs of consecutive supervised steps.
    pub episodes: u64,
    /// Supervised steps.
    pub steps: u64,
    /// The longest episode, steps.
    pub longest_steps: u64,
    /// The largest |law's force - supervised force|, N.
    pub largest_change_n: f64,
    /// The episode under way, steps.
    current: u64,
    /// The time of the previous row, and the period between rows, s.
    last_time_s: Option<f64>,
    period_s: Option<f64>,
}

impl InterventionTally {
    /// Adds follower row `r` of the next step.
    pub fn push(&mut self, r: &TraceRow) {
        if let Some(last) = self.last_time_s.replace(r.time_s) {
            self.period_s.get_or_insert(r.time_s - last);
        }
        if r.mode != Some(Mode::Supervised) {
            self.current = 0;
            return;
        }
        self.episodes += u64::from(self.current == 0);
        self.current += 1;
        self.steps += 1;
        self.longest_steps = self.longest_steps.max(self.current);
        if let (Some(from), Some(to)) = (r.supervised_from_n, r.force_n) {
            self.largest_change_n = self.largest_change_n.max((from - to).abs());
        }
    }

    /// Keeps the larger of each figure of `self` and `other` (another run's).
    pub fn worst_with(&mut self, other: &InterventionTally) {
        self.episodes = self.episodes.max(other.episodes);
        self.steps = self.steps.max(other.steps);
        self.longest_steps = self.longest_steps.max(other.longest_steps);
        self.largest_change_n = self.largest_change_n.max(other.largest_change_n);
        self.period_s = self.period_s.or(other.period_s);
    }

    /// The figures of the tally, its steps as long as the period between its rows.
    pub fn interventions(&self) -> Interventions {
        let dt_s = self.period_s.unwrap_or(0.0);
        Interventions {
            interventions: self.episodes,
            intervened_s: self.steps as f64 * dt_s,
            longest_s: self.longest_steps as f64 * dt_s,
            largest_change_n: self.largest_change_n,
        }
    }
}

/// What the supervisor did to one follower's commands (summed, or the largest, overall).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Interventions {
    /// Episodes of consecutive supervised steps.
    pub interventions: u64,
    /// Time with the command supervised, s.
    pub intervened_s: f64,
    /// The longest episode, s.
    pub longest_s: f64,
    /// The largest change of the law's force, N.
    pub largest_change_n: f64,
}

impl Interventions {
    /// Both followers' interventions: counts and times summed, the longest and largest kept.
    pub fn add(&self, o: &Interventions) -> Interventions {
        Interventions {
            interventions: self.interventions + o.interventions,
            intervened_s: self.intervened_s + o.intervened_s,
            longest_s: self.longest_s.max(o.longest_s),
            largest_change_n: self.largest_change_n.max(o.largest_change_n),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(k: u64, supervised: bool) -> TraceRow {
        TraceRow {
            vehicle: 1,
            time_s: k as f64 * 0.01,
            force_n: Some(-500.0),
            supervised_from_n: supervised.then_some(1500.0),
            mode: supervised.then_some(Mode::Supervised),
            ..TraceRow::BLANK
        }
    }

    #[test]
    fn episodes_are_runs_of_supervised_steps() {
        let mut t = InterventionTally::default();
        let steps = [
            false, true, true, true, false, true, false, false, true, true,
        ];
        for (k, s) in steps.into_iter().enumerate() {
            t.push(&row(k as u64, s));
        }
        let i = t.interventions();
        assert_eq!(i.interventions, 3);
        assert!((i.intervened_s - 0.06).abs() < 1e-12);
        assert!((i.longest_s - 0.03).abs() < 1e-12);
        assert_eq!(i.largest_change_n, 2000.0);
    }
}
