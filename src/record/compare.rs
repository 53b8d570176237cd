//! `platoon compare`'s table and figures: one row per law, computed from that law's trace and
//! summary. Pure figures plus the writing of table.csv, table.md and the PNGs; it never runs a
//! law or spawns a process (cli/compare.rs does).
//!
//! Every figure propagates NaN: a NaN anywhere in a series makes the figures over it NaN.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;

use super::comfort::Comfort;
use super::figures::Figures;
use super::plots::{self, Curve, CurveChart};
use super::series::{Decimated, PlotSeries};
use super::summary::Summary;
use crate::core::V2vUse;

/// Why a law's run did not hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failure {
    /// The run stopped before its last step.
    Incomplete,
    /// Ctrl-C stopped the run.
    Interrupted,
    /// Collisions: all, and those an ideal brake avoids (the law's).
    Collisions { all: usize, avoidable: usize },
    /// Teleports, with their number.
    Teleports(usize),
    /// |e| <= delta throughout or |e| <= eps on the settle window did not hold.
    Objectives,
    /// The scenario's envelope for the law was violated.
    Envelope,
    /// Manoeuvres that did not complete, with their number.
    Manoeuvres(usize),
    /// The run exited with this code for none of the reasons above.
    Exit(i32),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Incomplete => write!(f, "incomplete"),
            Failure::Interrupted => write!(f, "interrupted"),
            Failure::Collisions { all, avoidable } => {
                write!(f, "collisions ({all}; {avoidable} the law's)")
            }
            Failure::Teleports(n) => write!(f, "teleports ({n})"),
            Failure::Objectives => write!(f, "objectives"),
            Failure::Envelope => write!(f, "envelope"),
            Failure::Manoeuvres(n) => write!(f, "manoeuvres not completed ({n})"),
            Failure::Exit(code) => write!(f, "exit {code}"),
        }
    }
}

/// How a run's end-of-run envelope check came out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EnvelopeCheck {
    /// Every bound held.
    Held,
    /// This many bounds were violated.
    Violated(usize),
    /// The scenario has no envelope for the law.
    Absent,
}

impl EnvelopeCheck {
    fn label(self) -> &'static str {
        match self {
            EnvelopeCheck::Held => "held",
            EnvelopeCheck::Violated(_) => "violated",
            EnvelopeCheck::Absent => "none",
        }
    }
}

/// The name used in tables for a law's V2V use.
pub fn v2v_label(v: V2vUse) -> &'static str {
    match v {
        V2vUse::None => "none",
        V2vUse::Predecessor => "predecessor",
        V2vUse::PredecessorAndLeader => "predecessor+leader",
    }
}

/// One law's run as the table needs it.
pub struct LawRun<'a> {
    /// The `[comparison.laws]` name.
    pub name: &'a str,
    /// The law's kind, e.g. `ploeg` or `sumo_cc (ploeg)`.
    pub kind: String,
    pub v2v: V2vUse,
    pub envelope: EnvelopeCheck,
    /// The run's exit code (0 held, 1 failed).
    pub exit_code: i32,
    /// T, s: the sample period of the trace.
    pub control_period_s: f64,
    /// The run's figures on the scenario's windows, streamed from its trace.
    pub figures: &'a Figures,
    pub summary: &'a Summary,
}

/// One row of the comparison table.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub law: String,
    pub kind: String,
    pub backend: String,
    /// Empty when the run held.
    pub failures: Vec<Failure>,
    pub envelope: EnvelopeCheck,
    /// Worst follower's max|e| on each window of `objectives.windows_s`; None when no sample fell in it.
    pub window_max_abs_error_m: Vec<Option<f64>>,
    /// Worst follower's max|e| over the whole run.
    pub max_abs_error_m: Option<f64>,
    pub min_gap_m: Option<f64>,
    pub max_abs_force_n: Option<f64>,
    /// Sum over followers and steps of u^2 T.
    pub control_energy_n2s: f64,
    /// max over i = 2..N of ||e_i||_2 / ||e_{i-1}||_2 over the whole run; None below two followers.
    pub string_gain_l2: Option<f64>,
    /// max over i = 2..N of ||e_i||_inf / ||e_{i-1}||_inf over the whole run.
    pub string_gain_linf: Option<f64>,
    pub v2v: V2vUse,
    /// The worst follower's comfort and actuator figures after the transient.
    pub comfort: Comfort,
    /// The run's manoeuvres (summary.json's), when it has any.
    pub manoeuvres: Vec<super::manoeuvres::ManoeuvreReport>,
    pub collisions: usize,
    /// The safety supervisor's interventions over every follower; None without one.
    pub supervisor: Option<super::supervisor::Interventions>,
}

impl Row {
    /// "ok", or "failed: " and the reasons.
    pub fn status(&self) -> String {
        if self.failures.is_empty() {
            return "ok".into();
        }
        let why: Vec<String> = self.failures.iter().map(Failure::to_string).collect();
        format!("failed: {}", why.join(", "))
    }
}

/// The largest value, NaN when any value is NaN; None for no values.
fn max_nan(xs: impl IntoIterator<Item = f64>) -> Option<f64> {
    xs.into_iter().reduce(|a, b| {
        if a.is_nan() || b.is_nan() {
            f64::NAN
        } else {
            a.max(b)
        }
    })
}

/// The smallest value, NaN when any value is NaN; None for no values.
fn min_nan(xs: impl IntoIterator<Item = f64>) -> Option<f64> {
    max_nan(xs.into_iter().map(|x| -x)).map(|x| -x)
}

/// max|e_i| of follower `i` (from 1) over the law's own spacing error; None when it recorded nothing.
pub fn peak_error_m(fig: &Figures, i: u32) -> Option<f64> {
    fig.whole(i).peak_abs_error_m.map(|p| p.0)
}

/// The least norm of e_(i-1) a string-stability gain divides by, m (m·√s for L2): below it the
/// ratio is one of integration and sensor noise (1e-4 m over 3e-5 m reads 3), not of a response.
pub const STRING_GAIN_FLOOR_M: f64 = 0.01;

/// max over consecutive followers of norm_i / norm_{i-1}, over the pairs whose norm_{i-1} is at
/// least `STRING_GAIN_FLOOR_M`; None when no pair is (or below two followers).
fn string_gain(norms: &[Option<f64>]) -> Option<f64> {
    let above = |x: f64| x.is_nan() || x >= STRING_GAIN_FLOOR_M;
    max_nan(
        norms
            .windows(2)
            .map(|w| (w[0].unwrap_or(f64::NAN), w[1].unwrap_or(f64::NAN)))
            .filter(|&(before, _)| above(before))
            .map(|(before, after)| after / before),
    )
}

/// What held and what did not, from the summary, the envelope check and the exit code.
fn failures(s: &Summary, envelope: EnvelopeCheck, exit_code: i32) -> Vec<Failure> {
    let mut f = Vec::new();
    if s.interrupted {
        f.push(Failure::Interrupted);
    } else if !s.completed {
        f.push(Failure::Incomplete);
    }
    if !s.collisions.is_empty() {
        f.push(Failure::Collisions {
            all: s.collisions.len(),
            avoidable: s.collisions_avoidable,
        });
    }
    if !s.teleports.is_empty() {
        f.push(Failure::Teleports(s.teleports.len()));
    }
    if !s.delta_held || !s.eps_held_on_settle_window {
        f.push(Failure::Objectives);
    }
    if matches!(envelope, EnvelopeCheck::Violated(_)) {
        f.push(Failure::Envelope);
    }
    let incomplete = s.manoeuvres.iter().filter(|m| !m.completed).count();
    if incomplete > 0 {
        f.push(Failure::Manoeuvres(incomplete));
    }
    if f.is_empty() && exit_code != 0 {
        f.push(Failure::Exit(exit_code));
    }
    f
}

/// The table row of one law's run, over the scenario's windows `windows_s`.
pub fn row(run: &LawRun, windows_s: &[[f64; 2]]) -> Row {
    let fig = run.figures;
    let t = run.control_period_s;
    let all = 1..=fig.followers.len() as u32;
    let l2: Vec<Option<f64>> = all
        .clone()
        .map(|i| {
            let f = &fig.followers[i as usize - 1];
            (fig.whole(i).samples > 0).then(|| (f.sum_sq_error_m2 * t).sqrt())
        })
        .collect();
    let linf: Vec<Option<f64>> = all.clone().map(|i| peak_error_m(fig, i)).collect();
    Row {
        law: run.name.to_string(),
        kind: run.kind.clone(),
        backend: run.summary.backend.clone(),
        failures: failures(run.summary, run.envelope, run.exit_code),
        envelope: run.envelope,
        window_max_abs_error_m: windows_s
            .iter()
            .map(|w| {
                max_nan(
                    all.clone()
                        .filter_map(|i| fig.on(i, Some(*w)).peak_abs_error_m.map(|p| p.0)),
                )
            })
            .collect(),
        max_abs_error_m: max_nan(linf.iter().flatten().copied()),
        min_gap_m: min_nan(
            all.clone()
                .filter_map(|i| fig.whole(i).min_gap_m.map(|p| p.0)),
        ),
        max_abs_force_n: max_nan(
            all.clone()
                .filter_map(|i| fig.whole(i).peak_abs_force_n.map(|p| p.0)),
        ),
        control_energy_n2s: fig.followers.iter().map(|f| f.sum_sq_force_n2 * t).sum(),
        string_gain_l2: string_gain(&l2),
        string_gain_linf: string_gain(&linf),
        v2v: run.v2v,
        comfort: all
            .clone()
            .map(|i| fig.whole(i).comfort.comfort())
            .fold(Comfort::default(), |a, b| a.worst_with(&b)),
        manoeuvres: run.summary.manoeuvres.clone(),
        collisions: run.summary.collisions.len(),
        supervisor: run.summary.overall.supervisor,
    }
}

/// The comparison of several laws on one scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub scenario: String,
    /// The scenario's `objectives.windows_s`.
    pub windows_s: Vec<[f64; 2]>,
    pub rows: Vec<Row>,
}

/// A number for table.csv: the shortest text that reads back to the same f64 (NaN as "NaN").
pub(super) fn csv_number(x: Option<f64>) -> String {
    x.map_or_else(String::new, |x| x.to_string())
}

/// A number for table.md with `digits` decimals, or in exponent form when `exp`.
pub(super) fn md_number(x: Option<f64>, digits: usize, exp: bool) -> String {
    match x {
        None => "-".into(),
        Some(x) if !x.is_finite() => x.to_string(),
        Some(x) if exp => format!("{x:.digits$e}"),
        Some(x) => format!("{x:.digits$}"),
    }
}

impl Table {
    /// The column names of table.csv.
    pub fn csv_header(&self) -> Vec<String> {
        let mut h: Vec<String> = ["law", "kind", "backend", "status", "envelope"]
            .map(String::from)
            .into();
        h.extend(
            self.windows_s
                .iter()
                .map(|w| format!("max_abs_error_m_{}_{}_s", w[0], w[1])),
        );
        h.extend(
            [
                "max_abs_error_m",
                "min_gap_m",
                "max_abs_force_n",
                "control_energy_n2s",
                "string_gain_l2",
                "string_gain_linf",
            ]
            .map(String::from),
        );
        h.extend(Comfort::COLUMNS.iter().map(|c| c.0.to_string()));
        h.push("v2v".into());
        h.extend(["collisions", "interventions", "intervened_s"].map(String::from));
        h
    }

    fn csv_record(r: &Row) -> Vec<String> {
        let mut v = vec![
            r.law.clone(),
            r.kind.clone(),
            r.backend.clone(),
            r.status(),
            r.envelope.label().into(),
        ];
        v.extend(r.window_max_abs_error_m.iter().map(|x| csv_number(*x)));
        v.extend([
            csv_number(r.max_abs_error_m),
            csv_number(r.min_gap_m),
            csv_number(r.max_abs_force_n),
            csv_number(Some(r.control_energy_n2s)),
            csv_number(r.string_gain_l2),
            csv_number(r.string_gain_linf),
        ]);
        v.extend(r.comfort.values().map(csv_number));
        v.push(v2v_label(r.v2v).into());
        v.push(r.collisions.to_string());
        v.push(
            r.supervisor
                .map_or(String::new(), |i| i.interventions.to_string()),
        );
        v.push(csv_number(r.supervisor.map(|i| i.intervened_s)));
        v
    }

    /// Writes table.csv: one row per law, numbers at full precision, an empty cell for no value.
    pub fn write_csv(&self, path: &Path) -> anyhow::Result<()> {
        let mut w =
            csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
        w.write_record(self.csv_header())?;
        for r in &self.rows {
            w.write_record(Self::csv_record(r))?;
        }
        w.flush()
            .with_context(|| format!("writing {}", path.display()))
    }

    /// The Markdown table, followed by what its columns mean.
    pub fn markdown(&self) -> String {
        let mut head = vec!["law", "kind", "backend", "status", "envelope"]
            .into_iter()
            .map(String::from)
            .collect::<Vec<_>>();
        head.extend(
            self.windows_s
                .iter()
                .map(|w| format!("max\\|e\\| [{}, {}] s (m)", w[0], w[1])),
        );
        head.extend(
            [
                "max\\|e\\| run (m)",
                "min gap (m)",
                "max\\|u\\| (N)",
                "energy (N²s)",
                "gain L2",
                "gain L∞",
            ]
            .map(String::from),
        );
        head.extend(Comfort::COLUMNS.iter().map(|c| c.1.to_string()));
        head.push("V2V".into());
        let v2v = head.len() - 1;
        head.extend(["collisions", "interventions", "intervened (s)"].map(String::from));
        let mut out = format!("| {} |\n|", head.join(" | "));
        for i in 0..head.len() {
            out += if (5..head.len()).contains(&i) && i != v2v {
                "---:|"
            } else {
                "---|"
            };
        }
        out += "\n";
        for r in &self.rows {
            out += &format!("| {} |\n", Self::md_cells(r).join(" | "));
        }
        out + &self.manoeuvres_markdown() + &self.notes()
    }

    /// Each law's manoeuvres, when the scenario has any: outcome, time and figures while they ran.
    fn manoeuvres_markdown(&self) -> String {
        if self.rows.iter().all(|r| r.manoeuvres.is_empty()) {
            return String::new();
        }
        let mut out = String::from(
            "\n| law | manoeuvre | outcome | time to complete (s) | max\\|e\\| during (m) | least gap during (m) | refusals |\n|---|---|---|---:|---:|---:|---:|\n",
        );
        for r in &self.rows {
            for m in &r.manoeuvres {
                let outcome = match &m.failure {
                    None => "completed".to_string(),
                    Some(why) => format!("failed: {why}"),
                };
                let _ = writeln!(
                    out,
                    "| {} | {}. {} | {} | {} | {} | {} | {} |",
                    r.law,
                    m.index,
                    m.kind,
                    outcome,
                    md_number(m.time_to_complete_s, 3, false),
                    md_number(m.max_abs_spacing_error_m, 4, false),
                    md_number(m.least_gap_m, 3, false),
                    m.refused.len()
                );
            }
        }
        out
    }

    fn md_cells(r: &Row) -> Vec<String> {
        let envelope = match r.envelope {
            EnvelopeCheck::Violated(n) => format!("violated ({n})"),
            e => e.label().into(),
        };
        let mut v = vec![
            r.law.clone(),
            r.kind.clone(),
            r.backend.clone(),
            r.status(),
            envelope,
        ];
        v.extend(
            r.window_max_abs_error_m
                .iter()
                .map(|x| md_number(*x, 4, false)),
        );
        v.extend([
            md_number(r.max_abs_error_m, 4, false),
            md_number(r.min_gap_m, 3, false),
            md_number(r.max_abs_force_n, 3, true),
            md_number(Some(r.control_energy_n2s), 3, true),
            md_number(r.string_gain_l2, 3, false),
            md_number(r.string_gain_linf, 3, false),
        ]);
        v.extend(
            r.comfort
                .values()
                .into_iter()
                .zip(Comfort::COLUMNS)
                .map(|(x, c)| md_number(x, c.2, false)),
        );
        v.push(v2v_label(r.v2v).into());
        v.push(r.collisions.to_string());
        v.push(
            r.supervisor
                .map_or("-".into(), |i| i.interventions.to_string()),
        );
        v.push(md_number(r.supervisor.map(|i| i.intervened_s), 3, false));
        v
    }

    fn notes(&self) -> String {
        let mut n = String::from("\n");
        let _ = writeln!(
            n,
            "Scenario `{}`. e is each law's own spacing error (under its spacing policy); max|e| is the worst follower's, on each window of `objectives.windows_s` and over the whole run.",
            self.scenario
        );
        let _ = writeln!(
            n,
            "energy: the sum over followers and control steps of u² T (N² s), u the traction force and T the control period."
        );
        let _ = writeln!(
            n,
            "comfort (after `objectives.transient_s`, the worst follower's): RMS jerk; ISO 15622's jerk averaged over 1 s and deceleration averaged over 2 s; the share of steps with the force on the law's own limits and on the actuator's; sign reversals of the force per s; RMS force. `-`: the law has no limits of its own, or the car no actuator model."
        );
        let _ = writeln!(
            n,
            "gain L2 / L∞: max over i = 2..N of ‖e_i‖ / ‖e_(i-1)‖ over the whole run, with ‖e‖₂ = sqrt(Σ e² T) and ‖e‖∞ = max|e|, over the pairs whose ‖e_(i-1)‖ is at least 0.01 m (m·√s for L2; - when none is); below 1, errors shrink down the platoon."
        );
        let _ = writeln!(
            n,
            "status: failed when the run collided, teleported, stopped early, broke |e| <= delta or the settle-window eps, violated its envelope (`<stem>.<law>.envelope.toml`; `none` when there is none) or left a manoeuvre incomplete. NaN marks a non-finite series."
        );
        if self.rows.iter().any(|r| !r.manoeuvres.is_empty()) {
            let _ = writeln!(
                n,
                "manoeuvres: summary.json's `manoeuvres`; time to complete runs from its first state after waiting; max|e| and the least gap are over the members while it ran, against the nominal reference (a cut-in's car shortens the gap by design)."
            );
        }
        n
    }
}

/// A law's figures and plot series, named for the figures' legends.
pub struct NamedRun<'a> {
    pub law: &'a str,
    pub figures: &'a Figures,
    pub series: &'a PlotSeries,
}

/// A legend label, marked when the curve has values that cannot be drawn.
pub(super) fn label(law: &str, points: &[(f64, f64)]) -> String {
    if points.iter().all(|(x, y)| x.is_finite() && y.is_finite()) {
        law.to_string()
    } else {
        format!("{law} (non-finite values not drawn)")
    }
}

/// One follower's `pick`ed series against time, per law (empty when the law has no such follower).
fn over_time(runs: &[NamedRun], pick: impl Fn(&PlotSeries) -> Option<&Decimated>) -> Vec<Curve> {
    runs.iter()
        .map(|r| {
            let points = pick(r.series).map_or_else(Vec::new, Decimated::points);
            Curve {
                label: label(r.law, &points),
                points,
            }
        })
        .collect()
}

/// peak_error_by_follower.png: max|e_i| against i, one line per law (log scale).
pub fn peak_error_figure(runs: &[NamedRun], path: &Path) -> anyhow::Result<()> {
    let curves: Vec<Curve> = runs
        .iter()
        .map(|r| {
            let points: Vec<(f64, f64)> = (1..=r.figures.followers.len() as u32)
                .map(|i| (i as f64, peak_error_m(r.figures, i).unwrap_or(f64::NAN)))
                .collect();
            Curve {
                label: label(r.law, &points),
                points,
            }
        })
        .collect();
    let chart = CurveChart {
        title: "peak spacing error by follower (each law's own error)",
        x_desc: "follower i",
        y_desc: "max |e_i| (m), log scale",
        markers: true,
        integer_x: true,
        log_y: true,
        fit_y_from_x: None,
        x_categories: &[],
    };
    plots::curves(path, &chart, &curves)
}

/// last_follower_error.png: e_N(t) of the last follower, one line per law.
pub fn last_follower_figure(runs: &[NamedRun], path: &Path) -> anyhow::Result<()> {
    let curves = over_time(runs, |s| s.spacing_error_m.last());
    let n = runs
        .iter()
        .map(|r| r.figures.followers.len())
        .max()
        .unwrap_or(0);
    let title = format!("spacing error of the last follower (e_{n}, each law's own error)");
    let chart = CurveChart {
        title: &title,
        x_desc: "time (s)",
        y_desc: "e_N (m)",
        ..CurveChart::default()
    };
    plots::curves(path, &chart, &curves)
}

/// control_input.png: the first follower's force u_1(t), one line per law; the y axis is fitted
/// after `fit_from_s` so that a start-up peak does not flatten the rest (it is clipped).
pub fn control_input_figure(runs: &[NamedRun], path: &Path, fit_from_s: f64) -> anyhow::Result<()> {
    let curves = over_time(runs, |s| s.force_n.first());
    let title = format!("control input of follower 1 (y axis fitted to t >= {fit_from_s} s)");
    let chart = CurveChart {
        title: &title,
        x_desc: "time (s)",
        y_desc: "u_1 (N)",
        fit_y_from_x: Some(fit_from_s),
        ..CurveChart::default()
    };
    plots::curves(path, &chart, &curves)
}

/// The three comparison figures into `dir`.
pub fn write_figures(runs: &[NamedRun], dir: &Path, fit_from_s: f64) -> anyhow::Result<()> {
    peak_error_figure(runs, &dir.join("peak_error_by_follower.png"))?;
    last_follower_figure(runs, &dir.join("last_follower_error.png"))?;
    control_input_figure(runs, &dir.join("control_input.png"), fit_from_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nan_is_kept_in_every_figure_over_it() {
        assert!(max_nan([0.1, f64::NAN, 0.2]).unwrap().is_nan());
        assert_eq!(max_nan([0.1, 0.2]), Some(0.2));
        assert_eq!(max_nan([]), None);
        assert!(string_gain(&[Some(1.0), Some(f64::NAN)]).unwrap().is_nan());
        assert!(min_nan([1.0, f64::NAN, 0.5]).unwrap().is_nan());
        assert_eq!(min_nan([1.0, 0.5]), Some(0.5));
    }

    #[test]
    fn string_gains_are_the_worst_ratio_of_consecutive_norms() {
        assert_eq!(string_gain(&[Some(2.0), Some(1.0), Some(1.5)]), Some(1.5));
        assert_eq!(string_gain(&[Some(2.0)]), None);
        // Below the floor a ratio is noise: 1e-4 m over 3e-5 m is no gain of 3.
        assert_eq!(string_gain(&[Some(3e-5), Some(1e-4)]), None);
        assert_eq!(
            string_gain(&[Some(3e-5), Some(0.02), Some(0.03)]),
            Some(1.5)
        );
    }

    #[test]
    fn numbers_read_back_exactly_and_nan_is_written_as_nan() {
        let x = 0.1 + 0.2;
        assert_eq!(csv_number(Some(x)).parse::<f64>().unwrap(), x);
        assert_eq!(csv_number(Some(f64::NAN)), "NaN");
        assert_eq!(csv_number(None), "");
        assert_eq!(md_number(Some(f64::NAN), 3, true), "NaN");
    }
}
