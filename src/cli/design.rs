//! `platoon design <scenario>`: prints Lemma 1, Theorem 1 (C1-C3) and the discrete loop's
//! conditions for a scenario's gains; exit 0 when all hold, 1 when one fails, 2 for bad input.

use std::fmt::Write;
use std::path::PathBuf;

use clap::Args;

use crate::design::{evaluate, Condition, DesignInput, Report};
use crate::scenario::Scenario;

/// `platoon design <scenario>`.
#[derive(Args, Debug, Clone)]
pub struct DesignArgs {
    /// Scenario file (TOML) whose followers run et_eso_dsc behind a virtual leader
    pub scenario: PathBuf,
    /// Print the report as JSON (one object per condition, with the bounds behind them)
    #[arg(long)]
    pub json: bool,
}

/// Evaluates and prints the design report.
pub fn design(args: &DesignArgs) -> anyhow::Result<i32> {
    let scenario = Scenario::load(&args.scenario)?;
    let input = DesignInput::from_scenario(&scenario)?;
    let report = evaluate(&input);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", text(&args.scenario, &input, &report));
    }
    Ok(if report.all_hold() { 0 } else { 1 })
}

/// A number to 6 significant digits, fixed or scientific by size.
fn num(x: f64) -> String {
    let a = x.abs();
    if !x.is_finite() {
        format!("{x}")
    } else if a == 0.0 || (1e-3..1e5).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        let fixed = format!("{x:.decimals$}");
        match fixed.contains('.') {
            true => fixed
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_string(),
            false => fixed,
        }
    } else {
        format!("{x:.5e}")
    }
}

/// The text report: bounds and their sources, per-follower constants, conditions, readings.
pub fn text(path: &std::path::Path, input: &DesignInput, r: &Report) -> String {
    let mut s = String::new();
    let p = &input.params;
    let b0 = &r.bounds[0];
    let _ = writeln!(
        s,
        "platoon design {}: {} followers, T = {} s, delta = {} m, eps = {} m\n",
        path.display(),
        input.followers.len(),
        input.control_period_s,
        input.delta,
        input.eps
    );
    let _ = writeln!(s, "Bounds used, and where they come from:");
    let rows = [
        (
            format!("b in [{}, {}]", num(b0.b_lo), num(b0.b_hi)),
            format!(
                "b = 1/(m tau), [vehicles] mass_kg = {:?} kg, inertial_delay_s = {:?} s (A3)",
                p.mass_kg, p.inertial_delay_s
            ),
        ),
        (
            format!("cb = {}", num(b0.cb_bar)),
            format!(
                "max{{(b_hi - b_hat)/b_hat, (b_hat - b_lo)/b_hat}}, b_hat = {} (follower 1)",
                input.followers[0].eso.b_hat
            ),
        ),
        (
            format!("sigma_1 = {} m/s^3", num(b0.sigma1)),
            "max|l1| + max|l3|, [vehicles.disturbance] (A2)".into(),
        ),
        (
            format!("sigma_2 = {} m/s^4", num(b0.sigma2)),
            "max|l1| max|l2| + max|l3| max|l4|, [vehicles.disturbance] (A2)".into(),
        ),
        (
            format!("v0bar = {} m/s", num(r.leader.v0_bar)),
            "|v_0(0)| + sum of |A| D/2 over [leader] manoeuvres (A1)".into(),
        ),
        (
            format!("u0bar = {} m/s^2", num(r.leader.u0_bar)),
            "max |a_des + tau_0 a_des'| over the run, sampled at T (A1)".into(),
        ),
        (
            format!("a0bar = {} m/s^2", num(r.leader.a0_bar)),
            "max{|a_0(0)|, u0bar}".into(),
        ),
        (
            format!(
                "c, mu, m, tau: c_hi = {}, mu_hi = {}, m_lo = {}, tau_lo = {}",
                p.air_drag_kg_per_m[1],
                p.rolling_resistance[1],
                p.mass_kg[0],
                p.inertial_delay_s[0]
            ),
            "[vehicles] bounds, worst end in each term (A3)".into(),
        ),
    ];
    for (what, from) in rows {
        let _ = writeln!(s, "  {what:<34} {from}");
    }
    let _ = writeln!(
        s,
        "\nPer follower, on the proof's set Omega (|e|, |z1|, |z2|, |eta1|, |eta2| <= delta):"
    );
    let _ = writeln!(
        s,
        "  {:>2} {:>8} {:>11} {:>11} {:>11} {:>8} {:>9} {:>11} {:>11} {:>11} {:>11} {:>11}",
        "i",
        "e(0) m",
        "u(0) N",
        "q_hat(0)",
        "e1bar",
        "vbar",
        "abar",
        "alpha3",
        "alpha4",
        "c1",
        "c2",
        "B N/s"
    );
    for (f, b) in input.followers.iter().zip(&r.bounds) {
        let _ = writeln!(
            s,
            "  {:>2} {:>8} {:>11} {:>11} {:>11} {:>8} {:>9} {:>11} {:>11} {:>11} {:>11} {:>11}",
            f.index,
            num(f.e0),
            num(f.u0),
            num(f.q_hat0),
            num(b.e1_bar),
            num(b.v_bar),
            num(b.a_bar),
            num(b.alpha3),
            num(b.alpha4),
            num(b.c1),
            num(b.c2),
            num(b.big_b)
        );
    }
    let _ = writeln!(
        s,
        "  u(0), q_hat(0): the law's first sample (s(0) = 0); e1bar from them (Lemma 1)."
    );
    let _ = writeln!(
        s,
        "\nConditions (a per-follower condition shows its worst follower):"
    );
    let mut last: Option<&Condition> = None;
    for c in &r.conditions {
        s.push_str(&condition(c, last, input.followers.len()));
        last = Some(c);
    }
    let _ = writeln!(
        s,
        "  The discrete loop: one follower linearised at e = 0, v = v* = {} m/s (the leader's v_0(0)),\n  \
         the predecessor at v*, sigma = 0, plant RK4 at {} s over T under the held force, ESO and\n  \
         filters as src/core steps them, trigger time-triggered (every sample); stable iff radius < 1.\n  \
         The slow spacing modes sit near 1 - k T, so the radius is always close to 1 at small T;\n  \
         the largest stable T is the figure to read.",
        input.cruise_speed_mps, input.plant_step_s
    );
    let _ = writeln!(s, "\nReadings of the paper (typos and open choices):");
    for line in &r.readings {
        let _ = writeln!(s, "  - {line}");
    }
    let failed: Vec<&str> = r
        .conditions
        .iter()
        .filter(|c| !c.holds)
        .map(|c| c.name.as_str())
        .collect();
    let _ = if failed.is_empty() {
        writeln!(s, "\nverdict: every condition holds")
    } else {
        writeln!(
            s,
            "\nverdict: {} of {} conditions fail: {}",
            failed.len(),
            r.conditions.len(),
            failed.join("; ")
        )
    };
    s
}

/// A condition's number; n/a where it has none (NaN).
fn shown(x: f64) -> String {
    if x.is_nan() {
        "n/a".into()
    } else {
        num(x)
    }
}

/// One condition: a line with the verdict, value and margin; then what it requires and where the
/// numbers come from, unless the previous condition said the same.
fn condition(c: &Condition, last: Option<&Condition>, n: usize) -> String {
    let mut s = String::new();
    let who = match c.follower {
        Some(i) if !c.per_follower_margin.is_empty() => format!("  (worst: follower {i} of {n})"),
        Some(i) if n > 1 => format!("  (follower {i})"),
        _ => String::new(),
    };
    let _ = writeln!(
        s,
        "  {:<5} {:<58} value {:>11}  margin {:>11}{who}",
        if c.holds { "holds" } else { "FAILS" },
        c.name,
        shown(c.value),
        shown(c.margin)
    );
    if last.is_none_or(|l| l.requires != c.requires) {
        let _ = writeln!(s, "{:8}requires: {}", "", c.requires);
    }
    if last.is_none_or(|l| l.note != c.note) {
        let _ = writeln!(s, "{:8}from: {}", "", c.note);
    }
    s
}
