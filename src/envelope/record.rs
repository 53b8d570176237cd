//! Writes a new envelope from a measured run: every measured figure plus a stated margin.
//! Pure: the caller reads the run and passes the date and command line in.

use std::fmt::Write as _;

use super::check::triggers_in;
use crate::record::figures::Figures;
use crate::record::Summary;

/// How much room a recorded bound leaves beyond the measured value.
///
/// An upper bound is `x + max(relative * |x|, floor)`, a lower bound `x - max(relative * |x|, floor)`,
/// each rounded outward to three significant digits; the floor is in the quantity's unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margin {
    /// Relative slack, e.g. 0.2 for 20 %.
    pub relative: f64,
    /// Least slack on spacing errors, gaps and string-stability tolerances, m.
    pub floor_m: f64,
    /// Least slack on |u|, N.
    pub floor_force_n: f64,
    /// Least slack on trigger counts (and on late or rejected messages when there were any).
    pub floor_count: f64,
}

impl Default for Margin {
    fn default() -> Self {
        Self {
            relative: 0.2,
            floor_m: 0.001,
            floor_force_n: 10.0,
            floor_count: 10.0,
        }
    }
}

/// Where the envelope comes from, for its header comment.
#[derive(Clone, Debug, Default)]
pub struct Provenance {
    /// The command that recorded it.
    pub command: String,
    /// UTC date and time.
    pub date: String,
    /// The run directory it was recorded from.
    pub run_dir: String,
    /// The scenario file of the run, when known.
    pub scenario_file: Option<String>,
}

/// `m * 10^k` as a TOML float literal.
fn decimal(m: i64, k: i32) -> String {
    if m == 0 {
        return "0.0".to_string();
    }
    let digits = m.unsigned_abs().to_string();
    if k >= 0 {
        // m * 10^k with k >= 0: scientific, "1.42e6".
        let (head, tail) = digits.split_at(1);
        let tail = tail.trim_end_matches('0');
        let exp = k as usize + digits.len() - 1;
        let sign = if m < 0 { "-" } else { "" };
        return if exp < 3 {
            format!("{sign}{}.0", m.unsigned_abs() * 10u64.pow(k as u32))
        } else {
            format!(
                "{sign}{head}.{}e{exp}",
                if tail.is_empty() { "0" } else { tail }
            )
        };
    }
    let k = (-k) as usize;
    let sign = if m < 0 { "-" } else { "" };
    let s = if digits.len() > k {
        format!(
            "{}.{}",
            &digits[..digits.len() - k],
            &digits[digits.len() - k..]
        )
    } else {
        format!("0.{}{digits}", "0".repeat(k - digits.len()))
    };
    let s = s.trim_end_matches('0');
    format!("{sign}{s}{}", if s.ends_with('.') { "0" } else { "" })
}

/// `x` rounded to three significant digits, upwards (`up`) or downwards, as a TOML literal whose
/// value lies on the stated side of `x`.
fn round3(x: f64, up: bool) -> String {
    if x == 0.0 || !x.is_finite() {
        return "0.0".to_string();
    }
    let k = x.abs().log10().floor() as i32 - 2;
    let scale = 10f64.powi(k);
    let mut m = if up {
        (x / scale).ceil()
    } else {
        (x / scale).floor()
    } as i64;
    loop {
        let s = decimal(m, k);
        let v: f64 = s.parse().expect("a decimal literal");
        if (up && v >= x) || (!up && v <= x) {
            return s;
        }
        m += if up { 1 } else { -1 };
    }
}

fn upper(x: f64, rel: f64, floor: f64) -> String {
    round3(x + (rel * x.abs()).max(floor), true)
}

fn lower(x: f64, rel: f64, floor: f64) -> String {
    round3(x - (rel * x.abs()).max(floor), false)
}

fn list(xs: &[String]) -> String {
    format!("[{}]", xs.join(", "))
}

/// A measured value for a comment: four decimals in [0.001, 1000), else four significant digits.
fn shown(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else if (1e-3..1e3).contains(&x.abs()) {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}

fn measured(xs: &[f64]) -> String {
    xs.iter().map(|&x| shown(x)).collect::<Vec<_>>().join(", ")
}

fn window_key(w: Option<[f64; 2]>) -> String {
    w.map_or(String::new(), |w| {
        format!("window_s = [{}, {}]\n", lit(w[0]), lit(w[1]))
    })
}

/// A float as a TOML literal (always with a point or an exponent).
fn lit(x: f64) -> String {
    let s = format!("{x}");
    if s.contains(['.', 'e', 'E']) || !x.is_finite() {
        s
    } else {
        format!("{s}.0")
    }
}

/// The envelope file text for a run: the paper's bounds when they held, then every measured
/// figure per follower on the whole run and on `windows` plus the margin.
///
/// `fig` holds the run's figures on `windows`. `windows` are the closed windows to bound (e.g. the scenario's); string stability is bounded on
/// those not starting at the run's first sample, where the errors are the scenario's initial ones.
/// Fails when the run did not complete: an envelope is made from a whole run.
pub fn record(
    fig: &Figures,
    summary: &Summary,
    windows: &[[f64; 2]],
    margin: &Margin,
    from: &Provenance,
) -> Result<String, String> {
    if !summary.completed {
        return Err(format!(
            "the run recorded {} of {} steps: record an envelope from a complete run",
            summary.steps_recorded,
            summary.steps_planned + 1
        ));
    }
    let n = fig.followers.len();
    if n == 0 {
        return Err("the run has no followers".to_string());
    }
    let t0 = fig
        .followers
        .iter()
        .filter_map(|f| f.first_time_s)
        .fold(f64::INFINITY, f64::min);
    let (rel, m) = (margin.relative, margin);
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# Spacing-error envelope for scenario {:?}{}, recorded from a {} run ({} transport, {} steps).",
        summary.scenario,
        summary
            .law
            .as_ref()
            .map(|l| format!(" under its comparison law {l:?}"))
            .unwrap_or_default(),
        summary.backend,
        summary.transport,
        summary.steps_recorded
    );
    let _ = writeln!(o, "# Made by:  {}", from.command);
    let _ = writeln!(o, "# Run dir:  {}", from.run_dir);
    if let Some(f) = &from.scenario_file {
        let verb = if summary.backend == "pure" {
            "sim"
        } else {
            "run"
        };
        let law = summary
            .law
            .as_ref()
            .map(|l| format!(" --law {l}"))
            .unwrap_or_default();
        let _ = writeln!(
            o,
            "# Run by:   platoon {verb} {f}{law} --out {} --no-plots   (the {} backend)",
            from.run_dir, summary.backend
        );
    }
    let _ = writeln!(o, "# Date:     {}", from.date);
    let _ = writeln!(o, "# Backend:  {}", summary.backend);
    let _ = writeln!(
        o,
        "# Margin:   bound = measured + max({rel} * |measured|, floor), rounded outward to 3 digits;"
    );
    let _ = writeln!(
        o,
        "#           floors {} m, {} N, {} triggers. Check with: platoon check <run-dir> --envelope <this file>",
        m.floor_m, m.floor_force_n, m.floor_count
    );
    let _ = writeln!(
        o,
        "# Rules are numbered from 1 in file order in check reports (spacing_error[1], ...)."
    );
    let _ = writeln!(
        o,
        "\n[envelope]\nscenario = {:?}\nbackend = {:?}\nfollowers = {n}",
        summary.scenario, summary.backend
    );

    o += "\n[safety]\nrequire_complete = true\n";
    let count = |x: u64| {
        if x == 0 {
            0
        } else {
            (x as f64 + (rel * x as f64).max(m.floor_count)).ceil() as u64
        }
    };
    if summary.collisions.is_empty() {
        o += "no_collision = true\n";
    } else {
        let _ = writeln!(
            o,
            "# no_collision omitted: the run had {} collisions",
            summary.collisions.len()
        );
    }
    if summary.teleports.is_empty() {
        o += "no_teleport = true\n";
    } else {
        let _ = writeln!(
            o,
            "# no_teleport omitted: the run had {} teleports",
            summary.teleports.len()
        );
    }
    let _ = writeln!(
        o,
        "max_late_commands = {}       # measured {}\nmax_rejected_messages = {}   # measured {}",
        count(summary.late_commands),
        summary.late_commands,
        count(summary.rejected_messages),
        summary.rejected_messages
    );

    // Windows: the whole run first (unless a requested window covers it), then the requested ones.
    let t_end = fig.end_time_s().unwrap_or(f64::NEG_INFINITY);
    let covered = windows.iter().any(|w| w[0] <= t0 && w[1] >= t_end);
    let mut ws: Vec<Option<[f64; 2]>> = if covered { vec![] } else { vec![None] };
    for w in windows {
        if !ws.contains(&Some(*w)) {
            ws.push(Some(*w));
        }
    }

    o += "\n# The paper's objectives from the scenario (summary.json), when the run held them.\n";
    if summary.delta_held {
        let _ = writeln!(
            o,
            "[[spacing_error]]                # |e_i| <= delta throughout\nmax_abs_m = {}",
            lit(summary.delta_m)
        );
    } else {
        let _ = writeln!(
            o,
            "# |e_i| <= delta = {} m throughout: not held by this run, omitted",
            summary.delta_m
        );
    }
    let settle = summary.settle_window_s;
    if summary.eps_held_on_settle_window {
        let _ = writeln!(
            o,
            "\n[[spacing_error]]                # |e_i| <= eps on the settle window\n{}max_abs_m = {}",
            window_key(Some(settle)),
            lit(summary.eps_m)
        );
    } else {
        let _ = writeln!(
            o,
            "# |e_i| <= eps = {} m on [{}, {}] s: not held by this run, omitted",
            summary.eps_m, settle[0], settle[1]
        );
    }

    o += "\n# Measured |e_i| per follower, plus the margin.\n";
    for &w in &ws {
        let peaks: Vec<f64> = (1..=n as u32)
            .map(|i| fig.on(i, w).peak_abs_error_m.map_or(0.0, |p| p.0))
            .collect();
        let bounds: Vec<String> = peaks.iter().map(|&x| upper(x, rel, m.floor_m)).collect();
        let _ = writeln!(
            o,
            "[[spacing_error]]                # measured {}\n{}max_abs_m = {}\n",
            measured(&peaks),
            window_key(w),
            list(&bounds)
        );
    }

    o += "# Measured least gap per follower, minus the margin.\n";
    let gaps: Vec<f64> = (1..=n as u32)
        .map(|i| fig.whole(i).min_gap_m.map_or(0.0, |p| p.0))
        .collect();
    let bounds: Vec<String> = gaps.iter().map(|&x| lower(x, rel, m.floor_m)).collect();
    let _ = writeln!(
        o,
        "[[gap]]                          # measured {}\nmin_m = {}\n",
        measured(&gaps),
        list(&bounds)
    );

    o += "# Measured max |u| per follower, plus the margin.\n";
    for &w in &ws {
        let peaks: Vec<f64> = (1..=n as u32)
            .map(|i| fig.on(i, w).peak_abs_force_n.map_or(0.0, |p| p.0))
            .collect();
        let bounds: Vec<String> = peaks
            .iter()
            .map(|&x| upper(x, rel, m.floor_force_n))
            .collect();
        let _ = writeln!(
            o,
            "[[control_effort]]               # measured {}\n{}max_abs_force_n = {}\n",
            measured(&peaks),
            window_key(w),
            list(&bounds)
        );
    }

    let counted: Vec<(u32, u64, u64)> = (1..=n as u32)
        .filter_map(|i| triggers_in(fig, i, None).map(|(c, n)| (i, c, n)))
        .collect();
    if counted.is_empty() {
        o += "# No follower has an event-triggered ESO: no trigger bounds.\n\n";
    } else {
        let bounds: Vec<u64> = counted
            .iter()
            .map(|&(_, c, _)| (c as f64 + (rel * c as f64).max(m.floor_count)).ceil() as u64)
            .collect();
        let shares: Vec<String> = counted
            .iter()
            .zip(&bounds)
            .map(|(&(_, _, n), &b)| {
                let share = (1.0 - b as f64 / n.max(1) as f64).max(0.0);
                decimal((share * 1e4).floor() as i64, -4)
            })
            .collect();
        o += "# ESO triggers per follower over the whole run, plus the margin; the share of\n";
        o += "# time-triggered updates saved follows from the count bound (1 - max_count / samples).\n";
        let _ = writeln!(
            o,
            "[[triggers]]                     # measured {}",
            counted
                .iter()
                .map(|c| c.1.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
        if counted.len() != n {
            let _ = writeln!(
                o,
                "followers = [{}]",
                counted
                    .iter()
                    .map(|c| c.0.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        let _ = writeln!(
            o,
            "max_count = [{}]\nmin_saved_share = {}\n",
            bounds
                .iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(", "),
            list(&shares)
        );
    }

    if n >= 2 {
        o += "# String stability: peak|e_i| <= peak|e_(i-1)| + tolerance_m on each window after the\n";
        o += "# initial errors; the tolerance is the largest measured growth plus the margin.\n";
        for w in ws.iter().flatten().filter(|w| w[0] > t0 + 1e-9) {
            let peaks: Vec<f64> = (1..=n as u32)
                .map(|i| fig.on(i, Some(*w)).peak_abs_error_m.map_or(0.0, |p| p.0))
                .collect();
            let growth = peaks
                .windows(2)
                .map(|p| p[1] - p[0])
                .fold(f64::NEG_INFINITY, f64::max);
            let g = growth.max(0.0);
            let _ = writeln!(
                o,
                "[[string_stability]]             # largest measured growth {} m\n{}tolerance_m = {}\n",
                shown(growth),
                window_key(Some(*w)),
                upper(g, rel, m.floor_m)
            );
        }
    }
    Ok(o.trim_end().to_string() + "\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimals_are_toml_floats() {
        assert_eq!(decimal(751, -4), "0.0751");
        assert_eq!(decimal(150, -2), "1.5");
        assert_eq!(decimal(-123, -1), "-12.3");
        assert_eq!(decimal(142, 4), "1.42e6");
        assert_eq!(decimal(100, 4), "1.0e6");
        assert_eq!(decimal(978, 0), "978.0");
        assert_eq!(decimal(874, 2), "8.74e4");
        assert_eq!(decimal(0, -3), "0.0");
    }

    #[test]
    fn rounding_stays_on_the_safe_side() {
        for x in [
            0.0625,
            0.07500000000000001,
            1.0,
            1.2461,
            9.99e-5,
            1.4194e6,
            -0.851,
        ] {
            let up: f64 = round3(x, true).parse().unwrap();
            let down: f64 = round3(x, false).parse().unwrap();
            assert!(up >= x && down <= x, "{x}: {up} {down}");
            assert!((up - x).abs() <= 0.011 * x.abs() && (x - down).abs() <= 0.011 * x.abs());
        }
        assert_eq!(upper(0.0, 0.2, 0.001), "0.001");
        assert_eq!(upper(0.0625, 0.2, 0.001), "0.075");
        assert_eq!(lower(2.754, 0.2, 0.001), "2.2");
    }
}
