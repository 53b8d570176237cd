//! The fleet's summary.json: one line per platoon and the worst over them, from each platoon's summary.

use serde::Serialize;

use super::figures::{max_nan, min_nan};
use super::Summary;

/// One platoon's line.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlatoonLine {
    pub platoon: String,
    /// When it entered the world, s.
    pub depart_s: f64,
    /// Its own steps (0 for a platoon whose run ended before it departed).
    pub steps_recorded: u64,
    pub followers: usize,
    /// Its summary's verdict: completed, no collision or teleport, delta and eps held.
    pub ok: bool,
    /// Its envelope check; null without one (or with --no-check).
    pub envelope_held: Option<bool>,
    pub max_abs_error_m: f64,
    /// The worst follower's max|e| on the settle window; null when it has no sample there.
    pub settle_max_abs_error_m: Option<f64>,
    pub min_gap_m: f64,
    pub collisions: usize,
    pub teleports: usize,
    pub late_commands: u64,
}

/// The fleet as a whole.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FleetSummary {
    pub fleet: String,
    pub backend: String,
    pub transport: String,
    pub platoons: usize,
    pub followers: usize,
    pub steps_recorded: u64,
    pub steps_planned: u64,
    /// Every platoon ok and within its envelope.
    pub ok: bool,
    pub max_abs_error_m: f64,
    pub settle_max_abs_error_m: Option<f64>,
    pub min_gap_m: f64,
    /// The platoon with the largest max|e|.
    pub worst_platoon: String,
    pub real_time: Option<super::summary::RealTime>,
    pub per_platoon: Vec<PlatoonLine>,
}

impl PlatoonLine {
    pub fn new(platoon: &str, s: &Summary, envelope_held: Option<bool>) -> Self {
        let settle = s.settle_window_s;
        let settle_max_abs_error_m = s
            .overall
            .windows
            .iter()
            .find(|w| [w.from_s, w.to_s] == settle)
            .and_then(|w| w.max_abs_error_m);
        Self {
            platoon: platoon.to_string(),
            depart_s: s.departure.map_or(0.0, |d| d.time_s),
            steps_recorded: s.steps_recorded,
            followers: s.followers.len(),
            ok: s.ok,
            envelope_held,
            max_abs_error_m: s.overall.max_abs_error_m,
            settle_max_abs_error_m,
            min_gap_m: s.overall.min_gap_m,
            collisions: s.collisions.len(),
            teleports: s.teleports.len(),
            late_commands: s.late_commands,
        }
    }
}

impl FleetSummary {
    /// The fleet's figures over `lines`, each with the summary it came from.
    pub fn new(fleet: &str, summaries: &[&Summary], lines: Vec<PlatoonLine>) -> Self {
        let first = summaries[0];
        let worst = lines
            .iter()
            .max_by(|a, b| a.max_abs_error_m.total_cmp(&b.max_abs_error_m))
            .map(|l| l.platoon.clone())
            .unwrap_or_default();
        let settle = lines
            .iter()
            .map(|l| l.settle_max_abs_error_m)
            .try_fold(f64::NEG_INFINITY, |acc, x| x.map(|x| max_nan(acc, x)));
        Self {
            fleet: fleet.to_string(),
            backend: first.backend.clone(),
            transport: first.transport.clone(),
            platoons: lines.len(),
            followers: lines.iter().map(|l| l.followers).sum(),
            steps_recorded: summaries
                .iter()
                .map(|s| s.world_steps_recorded())
                .min()
                .unwrap_or(0),
            steps_planned: first.steps_planned,
            ok: lines.iter().all(|l| l.ok && l.envelope_held != Some(false)),
            max_abs_error_m: lines.iter().map(|l| l.max_abs_error_m).fold(0.0, max_nan),
            settle_max_abs_error_m: settle,
            min_gap_m: lines
                .iter()
                .map(|l| l.min_gap_m)
                .fold(f64::INFINITY, min_nan),
            worst_platoon: worst,
            real_time: first.real_time,
            per_platoon: lines,
        }
    }

    /// A plain-text table for the terminal: one line per platoon, then the fleet.
    pub fn table(&self) -> String {
        let opt = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.4}"));
        let mut out = format!(
            "{:<12} {:>9} {:>10} {:>14} {:>10} {:>5} {:>9}\n",
            "platoon", "followers", "max|e| m", "settle max|e|", "min gap m", "ok", "envelope"
        );
        for l in &self.per_platoon {
            // A platoon that never departed has no figure to show.
            let ran = |x: f64, digits: usize| match l.steps_recorded {
                0 => "-".to_string(),
                _ => format!("{x:.digits$}"),
            };
            out += &format!(
                "{:<12} {:>9} {:>10} {:>14} {:>10} {:>5} {:>9}\n",
                l.platoon,
                l.followers,
                ran(l.max_abs_error_m, 4),
                opt(l.settle_max_abs_error_m),
                ran(l.min_gap_m, 3),
                if l.ok { "yes" } else { "NO" },
                match l.envelope_held {
                    Some(true) => "held",
                    Some(false) => "VIOLATED",
                    None => "-",
                }
            );
        }
        out += &format!(
            "fleet {}: {} platoons, {} followers, {}/{} steps; worst max|e| {:.4} m ({}), settle {} m, least gap {:.3} m: {}\n",
            self.fleet,
            self.platoons,
            self.followers,
            self.steps_recorded,
            self.steps_planned,
            self.max_abs_error_m,
            self.worst_platoon,
            opt(self.settle_max_abs_error_m),
            self.min_gap_m,
            if self.ok { "ok" } else { "NOT ok" }
        );
        out
    }
}
