//! summary.json's `manoeuvres`: each manoeuvre's states with the step each began, what it
//! refused and why, whether it completed (and in how long, or why not), and the largest
//! spacing error and least gap among the members while it ran.

use serde::{Deserialize, Serialize};

use super::trace::TraceRow;
use crate::scenario::file::manoeuvre::ManoeuvreSection;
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
}

/// Builds the reports step by step.
pub struct ManoeuvreLog {
    reports: Vec<ManoeuvreReport>,
}

impl ManoeuvreLog {
    pub fn new(manoeuvres: &[ManoeuvreSection]) -> Self {
        Self {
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
        for r in &mut self.reports {
            let running = !r.states.is_empty() && !r.completed && r.failure.is_none();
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
