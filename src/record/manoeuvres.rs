//! summary.json's `manoeuvres`: each manoeuvre's states with the step each began, what it
//! refused and why, whether it completed (and in how long, or why not), and the largest
//! spacing error and least gap among the members while it ran.

use serde::{Deserialize, Serialize};

use super::trace::TraceRow;
use crate::manoeuvre::ManoeuvreSection;
use crate::world::{ManoeuvreState, WorldEvent};

/// A state a manoeuvre entered.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateEntry {
    pub state: ManoeuvreState,
    pub step: u64,
    pub time_s: f64,
}

/// A step at which a manoeuvre waited, and why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Refusal {
    pub time_s: f64,
    pub reason: String,
}

/// One manoeuvre over the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ManoeuvreReport {
    /// As in the file: manoeuvres[index].
    pub index: usize,
    pub kind: String,
    pub states: Vec<StateEntry>,
    pub completed: bool,
    /// From its first state after waiting to completed, s.
    pub time_to_complete_s: Option<f64>,
    /// Why it did not complete.
    pub failure: Option<String>,
    pub refused: Vec<Refusal>,
    /// Largest |spacing error| of any member while it ran, m, and least gap, m.
    pub max_abs_spacing_error_m: Option<f64>,
    pub least_gap_m: Option<f64>,
    /// The followers on which |e| <= δ is not judged while it runs (`ManoeuvreSection::delta_exempt`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub delta_exempt_followers: Vec<usize>,
}

impl ManoeuvreReport {
    fn enter(&mut self, state: ManoeuvreState, step: u64, time_s: f64, reason: &Option<String>) {
        self.states.push(StateEntry {
            state,
            step,
            time_s,
        });
        match state {
            ManoeuvreState::Completed => {
                self.completed = true;
                self.time_to_complete_s = Some(time_s - self.states[0].time_s);
            }
            ManoeuvreState::Failed => self.failure = reason.clone(),
            _ => {}
        }
    }

    /// Started and not yet completed or failed.
    fn running(&self) -> bool {
        !self.states.is_empty() && !self.completed && self.failure.is_none()
    }

    /// When it ran, s: from its first state to its last, or to `end_s` if it never ended.
    pub fn span_s(&self, end_s: f64) -> Option<[f64; 2]> {
        let first = self.states.first()?;
        let last = self.states.last().filter(|s| s.state.is_final());
        Some([first.time_s, last.map_or(end_s, |s| s.time_s)])
    }
}

/// Builds the reports step by step.
pub struct ManoeuvreLog {
    reports: Vec<ManoeuvreReport>,
    /// Follower i (index i - 1) is exempt from δ this step.
    exempt: Vec<bool>,
}

impl ManoeuvreLog {
    pub fn new(manoeuvres: &[ManoeuvreSection], followers: usize) -> Self {
        Self {
            exempt: vec![false; followers],
            reports: manoeuvres
                .iter()
                .enumerate()
                .map(|(k, m)| ManoeuvreReport {
                    index: k + 1,
                    kind: m.kind().to_string(),
                    states: Vec::new(),
                    completed: false,
                    time_to_complete_s: None,
                    failure: None,
                    refused: Vec::new(),
                    max_abs_spacing_error_m: None,
                    least_gap_m: None,
                    delta_exempt_followers: m.delta_exempt(followers),
                })
                .collect(),
        }
    }

    /// Takes step k's manoeuvre events (at time t), then its rows for every manoeuvre running.
    pub fn push(&mut self, step: u64, time_s: f64, events: &[WorldEvent], rows: &[TraceRow]) {
        for e in events {
            match e {
                WorldEvent::ManoeuvreRefused { index, reason, .. } => {
                    if let Some(r) = self.reports.get_mut(index - 1) {
                        r.refused.push(Refusal {
                            time_s,
                            reason: reason.clone(),
                        });
                    }
                }
                WorldEvent::Manoeuvre {
                    index,
                    state,
                    reason,
                    ..
                } => {
                    if let Some(r) = self.reports.get_mut(index - 1) {
                        r.enter(*state, step, time_s, reason);
                    }
                }
                _ => {}
            }
        }
        self.exempt.fill(false);
        for r in self.reports.iter().filter(|r| r.running()) {
            for &i in &r.delta_exempt_followers {
                if let Some(x) = self.exempt.get_mut(i - 1) {
                    *x = true;
                }
            }
        }
        for r in &mut self.reports {
            let running = r.running();
            let just_ended = r
                .states
                .last()
                .is_some_and(|s| s.step == step && s.state.is_final());
            if !(running || just_ended) {
                continue;
            }
            for row in rows.iter().skip(1).filter(|row| row.present) {
                if let Some(e) = row.spacing_error_m {
                    let m = r.max_abs_spacing_error_m.get_or_insert(0.0);
                    *m = m.max(e.abs());
                }
                if let Some(g) = row.gap_m.filter(|_| row.spacing_error_m.is_some()) {
                    let m = r.least_gap_m.get_or_insert(f64::INFINITY);
                    *m = m.min(g);
                }
            }
        }
    }

    /// Whether |e| <= δ is not judged on follower `i` this step: a manoeuvre that moves its gap runs.
    pub fn exempt(&self, i: u32) -> bool {
        self.exempt.get(i as usize - 1).copied().unwrap_or(false)
    }

    /// The reports; a manoeuvre still running or never started says so.
    pub fn finish(mut self) -> Vec<ManoeuvreReport> {
        for r in &mut self.reports {
            if r.completed || r.failure.is_some() {
                continue;
            }
            r.failure = Some(match r.states.last() {
                Some(s) => format!("the run ended while it was {}", s.state),
                None => "the run ended before it started".to_string(),
            });
        }
        self.reports
    }
}
