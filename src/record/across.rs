//! `platoon compare` over several scenarios: across.csv, across.md and across_max_error.png, one
//! row per (law, scenario). Every figure is read from that run's summary.json, never recomputed
//! here; it never runs a law or spawns a process (cli/compare.rs does).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;

use super::compare::{csv_number, label, md_number};
use super::plots::{self, Curve, CurveChart};
use super::summary::Summary;

/// One (law, scenario) pair's figures, as its summary.json holds them.
#[derive(Clone, Debug, PartialEq)]
pub struct AcrossRow {
    /// The `[comparison.laws]` name.
    pub law: String,
    /// The scenario's file stem.
    pub scenario: String,
    /// Worst follower's max|e| over the whole run (NaN for a non-finite series).
    pub max_abs_error_m: f64,
    /// Worst follower's max|e| on the settle window; None unless the settle window is one of
    /// `objectives.windows_s` (summary.json holds figures on those only) or no sample fell in it.
    pub settle_max_abs_error_m: Option<f64>,
    pub min_gap_m: f64,
    /// Collision events in the summary.
    pub collisions: usize,
    /// Of those, the ones an ideal brake avoids: the law's.
    pub collisions_avoidable: usize,
    pub completed: bool,
    /// Beacons lost on the links the laws read; None without a realism table.
    pub v2v_lost: Option<u64>,
    /// Time in degraded CACC's degraded mode, s, summed over followers; None without realism.
    pub degraded_s: Option<f64>,
    /// Steps with a saturated actuator, summed over followers; None without realism.
    pub saturated_steps: Option<u64>,
    /// Share of the time-triggered observer updates the event trigger saved; None for laws without one.
    pub updates_saved_share: Option<f64>,
}

impl AcrossRow {
    /// The row of law `law` on the scenario with file stem `scenario`, from its run's summary.
    pub fn from_summary(law: &str, scenario: &str, s: &Summary) -> Self {
        let settle = s
            .overall
            .windows
            .iter()
            .find(|w| [w.from_s, w.to_s] == s.settle_window_s)
            .and_then(|w| w.max_abs_error_m);
        Self {
            law: law.to_string(),
            scenario: scenario.to_string(),
            max_abs_error_m: s.overall.max_abs_error_m,
            settle_max_abs_error_m: settle,
            min_gap_m: s.overall.min_gap_m,
            collisions: s.collisions.len(),
            collisions_avoidable: s.collisions_avoidable,
            completed: s.completed,
            v2v_lost: s.realism.as_ref().map(|r| r.v2v_lost),
            degraded_s: s.realism.as_ref().map(|r| r.degraded_s),
            saturated_steps: s.realism.as_ref().map(|r| r.saturated_steps),
            updates_saved_share: s.overall.updates_saved_share,
        }
    }
}

/// The comparison of several laws across several scenarios, rows in (law, scenario) order.
#[derive(Clone, Debug, PartialEq)]
pub struct Across {
    pub rows: Vec<AcrossRow>,
}

/// The column names of across.csv.
pub const CSV_HEADER: [&str; 12] = [
    "law",
    "scenario",
    "max_abs_error_m",
    "settle_max_abs_error_m",
    "min_gap_m",
    "collisions",
    "completed",
    "v2v_lost",
    "degraded_s",
    "saturated_steps",
    "updates_saved_share",
    "collisions_avoidable",
];

fn count(x: Option<u64>) -> String {
    x.map_or_else(String::new, |n| n.to_string())
}

impl Across {
    /// Writes across.csv: numbers at full precision, an empty cell for no value.
    pub fn write_csv(&self, path: &Path) -> anyhow::Result<()> {
        let mut w =
            csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
        w.write_record(CSV_HEADER)?;
        for r in &self.rows {
            w.write_record([
                r.law.clone(),
                r.scenario.clone(),
                csv_number(Some(r.max_abs_error_m)),
                csv_number(r.settle_max_abs_error_m),
                csv_number(Some(r.min_gap_m)),
                r.collisions.to_string(),
                r.completed.to_string(),
                count(r.v2v_lost),
                csv_number(r.degraded_s),
                count(r.saturated_steps),
                csv_number(r.updates_saved_share),
                r.collisions_avoidable.to_string(),
            ])?;
        }
        w.flush()
            .with_context(|| format!("writing {}", path.display()))
    }

    /// The Markdown table, followed by what its columns mean.
    pub fn markdown(&self) -> String {
        let mut out = String::from(
            "| law | scenario | max\\|e\\| run (m) | max\\|e\\| settle (m) | min gap (m) | collisions | completed | V2V lost | degraded (s) | saturated steps | updates saved | the law's collisions |\n\
             |---|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|\n",
        );
        let dash = |x: Option<u64>| x.map_or_else(|| "-".into(), |n| n.to_string());
        for r in &self.rows {
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.law,
                r.scenario,
                md_number(Some(r.max_abs_error_m), 4, false),
                md_number(r.settle_max_abs_error_m, 4, false),
                md_number(Some(r.min_gap_m), 3, false),
                r.collisions,
                r.completed,
                dash(r.v2v_lost),
                md_number(r.degraded_s, 3, false),
                dash(r.saturated_steps),
                r.updates_saved_share
                    .map_or_else(|| "-".into(), |x| format!("{:.2}%", 100.0 * x)),
                r.collisions_avoidable,
            );
        }
        out += "\nEach row is read from `<scenario>/<law>/summary.json`. max|e| is the worst follower's, over each law's own spacing error; settle is on `objectives.settle_window_s` (`-` when that window is not one of `objectives.windows_s`). V2V lost, degraded and saturated steps are summed over the followers (`-` for a scenario without a realism table). Updates saved is the share of time-triggered observer updates the event trigger saved, over all followers (`-` for laws without an event-triggered observer). The law's collisions are those an ideal brake (full braking from the start, through the car's actuator) avoids; only the pure model judges them. NaN marks a non-finite series.\n";
        out
    }

    /// across_max_error.png: max|e| over the run against the scenarios (in the order given), one
    /// line per law (in the order given); log y when the values span more than two decades.
    pub fn max_error_figure(
        &self,
        laws: &[&str],
        scenarios: &[&str],
        path: &Path,
    ) -> anyhow::Result<()> {
        let curves: Vec<Curve> = laws
            .iter()
            .map(|law| {
                let points: Vec<(f64, f64)> = scenarios
                    .iter()
                    .enumerate()
                    .map(|(x, scenario)| {
                        let y = self
                            .rows
                            .iter()
                            .find(|r| r.law == *law && r.scenario == *scenario)
                            .map_or(f64::NAN, |r| r.max_abs_error_m);
                        (x as f64, y)
                    })
                    .collect();
                Curve {
                    label: label(law, &points),
                    points,
                }
            })
            .collect();
        let positive = || {
            curves
                .iter()
                .flat_map(|c| &c.points)
                .map(|p| p.1)
                .filter(|y| y.is_finite() && *y > 0.0)
        };
        let log_y = match (positive().reduce(f64::min), positive().reduce(f64::max)) {
            (Some(lo), Some(hi)) => hi / lo > 100.0,
            _ => false,
        };
        let categories: Vec<String> = scenarios.iter().map(|s| s.to_string()).collect();
        let chart = CurveChart {
            title: "max|e| across scenarios",
            x_desc: "scenario",
            y_desc: if log_y {
                "max |e| over the run (m), log scale"
            } else {
                "max |e| over the run (m)"
            },
            markers: true,
            log_y,
            x_categories: &categories,
            ..CurveChart::default()
        };
        plots::curves(path, &chart, &curves)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(law: &str, scenario: &str, e: f64) -> AcrossRow {
        AcrossRow {
            law: law.into(),
            scenario: scenario.into(),
            max_abs_error_m: e,
            settle_max_abs_error_m: None,
            min_gap_m: 1.0,
            collisions: 0,
            collisions_avoidable: 0,
            completed: true,
            v2v_lost: None,
            degraded_s: None,
            saturated_steps: None,
            updates_saved_share: None,
        }
    }

    #[test]
    fn the_figure_is_drawn_on_linear_and_log_axes_and_with_a_nan() {
        let dir = tempfile::tempdir().unwrap();
        for (i, es) in [[0.1, 0.2], [0.001, 10.0], [f64::NAN, 0.3]]
            .iter()
            .enumerate()
        {
            let t = Across {
                rows: vec![
                    row("a", "s1", es[0]),
                    row("a", "s2", es[1]),
                    row("b", "s1", 0.5),
                ],
            };
            let path = dir.path().join(format!("{i}.png"));
            t.max_error_figure(&["a", "b"], &["s1", "s2"], &path)
                .unwrap();
            assert!(std::fs::read(&path).unwrap().starts_with(b"\x89PNG"));
        }
    }

    #[test]
    fn missing_values_are_empty_cells_and_dashes() {
        let t = Across {
            rows: vec![row("a", "s1", 0.25)],
        };
        assert!(t
            .markdown()
            .contains("| a | s1 | 0.2500 | - | 1.000 | 0 | true | - | - | - |"));
    }
}
