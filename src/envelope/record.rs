//! Writes a new envelope from a measured run: each measured figure plus a stated margin, as
//! generic rules written with their "# measured ..." comments through toml_edit. Pure: the
//! caller reads the run and passes the date and command line in.

use toml_edit::{Array, ArrayOfTables, DocumentMut, Item, Table, Value};

use super::report::Sense;
use super::rule::{self, Limit, PerFollower, Quantity, Rule, Unit};
use crate::record::figures::{max_nan, Figures, Window, EDGE_S};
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

impl Margin {
    /// The least slack on a quantity counted in `unit`.
    fn floor(&self, unit: Unit) -> f64 {
        match unit {
            Unit::Metre | Unit::Rate => self.floor_m,
            Unit::Newton => self.floor_force_n,
            Unit::Count | Unit::Share => self.floor_count,
        }
    }

    /// `x` moved by the margin to the side `sense` leaves room on: rounded outward to three
    /// significant digits, or up to a whole count.
    fn bound(&self, x: f64, unit: Unit, sense: Sense) -> f64 {
        let slack = (self.relative * x.abs()).max(self.floor(unit));
        match (unit, sense) {
            (Unit::Count, _) => (x + slack).ceil(),
            (_, Sense::AtMost) => round3(x + slack, true),
            (_, Sense::AtLeast) => round3(x - slack, false),
        }
    }
}

/// `x` rounded to three significant digits, upwards (`up`) or downwards, to the nearest double
/// of a short decimal that lies on the stated side of `x`.
fn round3(x: f64, up: bool) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return 0.0;
    }
    let k = x.abs().log10().floor() as i32 - 2;
    let scaled = x / 10f64.powi(k);
    let mut m = if up { scaled.ceil() } else { scaled.floor() } as i64;
    loop {
        let v: f64 = format!("{m}e{k}").parse().expect("a decimal literal");
        if (up && v >= x) || (!up && v <= x) {
            return v;
        }
        m += if up { 1 } else { -1 };
    }
}

/// A float as a TOML literal (always with a point or an exponent).
fn float(x: f64) -> String {
    let s = format!("{x}");
    if s.contains(['.', 'e', 'n']) {
        s
    } else {
        format!("{s}.0")
    }
}

/// A bound as a TOML value: a whole count as an integer, 1e3 and above as "2.73e3".
fn literal(x: f64, unit: Unit) -> Value {
    let text = match unit {
        Unit::Count => format!("{}", x as i64),
        _ if x.abs() >= 1e3 => {
            let s = format!("{x:e}");
            if s.contains('.') {
                s
            } else {
                s.replacen('e', ".0e", 1)
            }
        }
        _ => float(x),
    };
    text.parse().expect("a TOML number")
}

/// A measured value for a comment: four decimals in [0.001, 1000), else four significant digits.
fn shown(x: f64, unit: Unit) -> String {
    if unit == Unit::Count {
        format!("{x}")
    } else if x == 0.0 {
        "0".to_string()
    } else if (1e-3..1e3).contains(&x.abs()) {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}

/// The envelope document as it is written; notes wait for the table they precede.
struct Writer {
    doc: DocumentMut,
    notes: String,
}

impl Writer {
    fn note(&mut self, line: &str) {
        self.notes += &format!("# {line}\n");
    }

    /// The pending notes, after a blank line unless they open the document.
    fn prefix(&mut self) -> String {
        let blank = if self.doc.is_empty() { "" } else { "\n" };
        format!("{blank}{}", std::mem::take(&mut self.notes))
    }

    /// A `[name]` table after the pending notes.
    fn table(&mut self, name: &str, mut t: Table) {
        t.decor_mut().set_prefix(self.prefix());
        self.doc.insert(name, Item::Table(t));
    }

    /// One `[[...]]` table holding `rules` (which share their table, window and followers),
    /// with `comment` on its header line.
    fn rules(&mut self, rules: &[Rule], comment: &str) {
        let r = &rules[0];
        let mut t = Table::new();
        if let Some(w) = r.window_s {
            let w: Array = w
                .iter()
                .map(|&x| float(x).parse::<Value>().expect("a float"))
                .collect();
            t.insert("window_s", Item::Value(Value::Array(w)));
        }
        if let Some(f) = &r.followers {
            let f: Array = f.iter().map(|&i| i64::from(i)).collect();
            t.insert("followers", Item::Value(Value::Array(f)));
        }
        for r in rules {
            let unit = r.quantity.unit;
            let value = match &r.limit {
                Limit::Fixed(PerFollower::All(x)) => literal(*x, unit),
                Limit::Fixed(PerFollower::Each(xs)) => {
                    Value::Array(xs.iter().map(|&x| literal(x, unit)).collect())
                }
                Limit::Preceding { tolerance_m, .. } => literal(*tolerance_m, unit),
            };
            t.insert(r.quantity.key, Item::Value(value));
        }
        let table = r.quantity.table;
        let pad = 33usize.saturating_sub(table.len() + 4);
        t.decor_mut().set_prefix(self.prefix());
        t.decor_mut().set_suffix(format!("{:pad$}# {comment}", ""));
        let item = self
            .doc
            .entry(table)
            .or_insert(Item::ArrayOfTables(ArrayOfTables::new()));
        item.as_array_of_tables_mut()
            .expect("rule tables are arrays of tables")
            .push(t);
    }

    fn finish(mut self) -> String {
        let trailing = std::mem::take(&mut self.notes);
        self.doc.set_trailing(trailing);
        self.doc.to_string().trim_end().to_string() + "\n"
    }
}

/// A rule over every follower on one window.
fn rule(q: &'static Quantity, window_s: Window, limit: Limit) -> Rule {
    Rule {
        name: q.table.to_string(),
        quantity: q,
        window_s,
        followers: None,
        limit,
    }
}

/// Each selected follower's measured `q` on `w` (0 without samples) and the rule bounding it by
/// the margin; a NaN refuses the recording.
fn measured(
    q: &'static Quantity,
    fig: &Figures,
    followers: Option<Vec<u32>>,
    w: Window,
    margin: &Margin,
) -> Result<(Rule, String), String> {
    let mut r = rule(q, w, Limit::Fixed(PerFollower::All(0.0)));
    r.followers = followers;
    let mut xs = Vec::new();
    for i in r.selection(fig.followers.len()) {
        let x = (q.read)(fig, i, w).map_or(0.0, |v| v.0);
        if x.is_nan() {
            let on = w.map_or("the whole run".to_string(), |w| {
                format!("[{}, {}] s", w[0], w[1])
            });
            return Err(format!(
                "follower {i}'s {} is NaN on {on}: record an envelope from a run with finite figures",
                q.label
            ));
        }
        xs.push(x);
    }
    let bounds = xs
        .iter()
        .map(|&x| margin.bound(x, q.unit, q.sense))
        .collect();
    r.limit = Limit::Fixed(PerFollower::Each(bounds));
    let shown: Vec<String> = xs.iter().map(|&x| shown(x, q.unit)).collect();
    Ok((r, format!("measured {}", shown.join(", "))))
}

/// The header comment: what the envelope is for, how it was made and how to check it.
fn header(summary: &Summary, margin: &Margin, from: &Provenance) -> String {
    let law = summary.law.as_ref();
    let mut lines = vec![
        format!(
            "Spacing-error envelope for scenario {:?}{}, recorded from a {} run ({} transport, {} steps).",
            summary.scenario,
            law.map(|l| format!(" under its comparison law {l:?}")).unwrap_or_default(),
            summary.backend,
            summary.transport,
            summary.steps_recorded
        ),
        format!("Made by:  {}", from.command),
        format!("Run dir:  {}", from.run_dir),
    ];
    if let Some(f) = &from.scenario_file {
        let verb = if summary.backend == "pure" {
            "sim"
        } else {
            "run"
        };
        let law = law.map(|l| format!(" --law {l}")).unwrap_or_default();
        lines.push(format!(
            "Run by:   platoon {verb} {f}{law} --out {} --no-plots   (the {} backend)",
            from.run_dir, summary.backend
        ));
    }
    lines.extend([
        format!("Date:     {}", from.date),
        format!("Backend:  {}", summary.backend),
        format!(
            "Margin:   bound = measured + max({} * |measured|, floor), rounded outward to 3 digits;",
            margin.relative
        ),
        format!(
            "          floors {} m, {} N, {} triggers. Check with: platoon check <run-dir> --envelope <this file>",
            margin.floor_m, margin.floor_force_n, margin.floor_count
        ),
        "Rules are numbered from 1 in file order in check reports (spacing_error[1], ...).".to_string(),
    ]);
    lines.iter().map(|l| format!("# {l}\n")).collect()
}

/// `[safety]`: complete, no collision or teleport when the run had none, late and rejected
/// messages bounded by the margin.
fn safety(summary: &Summary, margin: &Margin) -> Table {
    let mut t = Table::new();
    t.insert("require_complete", toml_edit::value(true));
    let mut omitted = String::new();
    for (key, what, events) in [
        ("no_collision", "collisions", &summary.collisions),
        ("no_teleport", "teleports", &summary.teleports),
    ] {
        if events.is_empty() {
            t.insert(key, toml_edit::value(true));
        } else {
            omitted += &format!("# {key} omitted: the run had {} {what}\n", events.len());
        }
    }
    if !summary.manoeuvres.is_empty() {
        if summary.manoeuvres.iter().all(|m| m.completed) {
            t.insert("manoeuvres_complete", toml_edit::value(true));
        } else {
            omitted += "# manoeuvres_complete omitted: a manoeuvre of the run did not complete\n";
        }
    }
    for (key, pad, x) in [
        ("max_late_commands", 7, summary.late_commands),
        ("max_rejected_messages", 3, summary.rejected_messages),
    ] {
        let bound = if x == 0 {
            0.0
        } else {
            margin.bound(x as f64, Unit::Count, Sense::AtMost)
        };
        let mut v = literal(bound, Unit::Count);
        v.decor_mut()
            .set_suffix(format!("{:pad$}# measured {x}", ""));
        t.insert(key, Item::Value(v));
    }
    if let Some(mut k) = t.key_mut("max_late_commands") {
        k.leaf_decor_mut().set_prefix(omitted);
    }
    t
}

/// The envelope file text for a run: the paper's bounds when they held, then every measured
/// figure per follower on the whole run and on `windows` plus the margin.
///
/// `fig` holds the run's figures on `windows`, the closed windows to bound (e.g. the scenario's).
/// String stability is bounded on those not starting at the run's first sample, where the errors
/// are the scenario's initial ones. Fails when the run did not complete (an envelope is made from
/// a whole run) or a figure is NaN.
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
            summary.steps_recorded, summary.steps_planned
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
    let mut w = Writer {
        doc: DocumentMut::new(),
        notes: String::new(),
    };
    let mut head = Table::new();
    head.insert("scenario", toml_edit::value(summary.scenario.as_str()));
    head.insert("backend", toml_edit::value(summary.backend.as_str()));
    head.insert("followers", toml_edit::value(n as i64));
    w.notes = header(summary, margin, from) + "\n";
    w.table("envelope", head);
    w.table("safety", safety(summary, margin));

    let ws = windows_to_bound(fig, windows, t0);
    objectives(&mut w, fig, summary);
    w.note("Measured |e_i| per follower, plus the margin.");
    for &win in &ws {
        let (r, comment) = measured(&rule::SPACING_ERROR, fig, sampled(fig, win), win, margin)?;
        w.rules(&[r], &comment);
    }
    w.note("Measured least gap per follower, minus the margin.");
    let (r, comment) = measured(&rule::GAP, fig, sampled(fig, None), None, margin)?;
    w.rules(&[r], &comment);
    w.note("Measured max |u| per follower, plus the margin.");
    for &win in &ws {
        let (r, comment) = measured(&rule::CONTROL_EFFORT, fig, sampled(fig, win), win, margin)?;
        w.rules(&[r], &comment);
    }
    triggers(&mut w, fig, margin)?;
    if n >= 2 {
        string_stability(&mut w, fig, &ws, t0, margin);
    }
    Ok(w.finish())
}

/// The windows to bound: the whole run first (unless a requested window covers it), then the
/// requested ones; `t0` is the run's first sample, s.
fn windows_to_bound(fig: &Figures, windows: &[[f64; 2]], t0: f64) -> Vec<Window> {
    let t_end = fig.end_time_s().unwrap_or(f64::NEG_INFINITY);
    let covered = windows.iter().any(|w| w[0] <= t0 && w[1] >= t_end);
    let mut ws: Vec<Window> = if covered { vec![] } else { vec![None] };
    for x in windows {
        if !ws.contains(&Some(*x)) {
            ws.push(Some(*x));
        }
    }
    ws
}

/// The followers with samples on `win` when only some have them (a vehicle that is not a member
/// over a window, after it left, has none there); None when all or none do, or when `win` is not
/// one of the run's windows (the settle window is figured only then).
fn sampled(fig: &Figures, win: Window) -> Option<Vec<u32>> {
    if !fig.windows.contains(&win) {
        return None;
    }
    let n = fig.followers.len();
    let with: Vec<u32> = (1..=n as u32)
        .filter(|&i| (rule::SPACING_ERROR.read)(fig, i, win).is_some())
        .collect();
    (with.len() != n && !with.is_empty()).then_some(with)
}

/// The paper's objectives δ throughout and ε on the settle window, as rules when the run held them.
fn objectives(w: &mut Writer, fig: &Figures, summary: &Summary) {
    w.note("The paper's objectives from the scenario (summary.json), when the run held them.");
    let settle = summary.settle_window_s;
    for (held, win, bound, what) in [
        (
            summary.delta_held,
            None,
            summary.delta_m,
            "|e_i| <= delta throughout".to_string(),
        ),
        (
            summary.eps_held_on_settle_window,
            Some(settle),
            summary.eps_m,
            "|e_i| <= eps on the settle window".to_string(),
        ),
    ] {
        let limit = Limit::Fixed(PerFollower::All(bound));
        if held {
            let mut r = rule(&rule::SPACING_ERROR, win, limit);
            r.followers = sampled(fig, win);
            w.rules(&[r], &what);
        } else {
            let on = win.map_or("throughout".to_string(), |s| {
                format!("on [{}, {}] s", s[0], s[1])
            });
            let name = if win.is_none() { "delta" } else { "eps" };
            w.note(&format!(
                "|e_i| <= {name} = {bound} m {on}: not held by this run, omitted"
            ));
        }
    }
}

/// String stability, peak|e_i| <= peak|e_(i-1)| + tolerance, on each window of `ws` after the
/// initial errors (starting later than `t0` + `EDGE_S`).
fn string_stability(w: &mut Writer, fig: &Figures, ws: &[Window], t0: f64, margin: &Margin) {
    let n = fig.followers.len() as u32;
    w.note("String stability: peak|e_i| <= peak|e_(i-1)| + tolerance_m on each window after the");
    w.note("initial errors; the tolerance is the largest measured growth plus the margin.");
    for win in ws.iter().flatten().filter(|x| x[0] > t0 + EDGE_S) {
        let listed = sampled(fig, Some(*win));
        let peaks: Vec<f64> = listed
            .clone()
            .unwrap_or_else(|| (1..=n).collect())
            .into_iter()
            .map(|i| (rule::STRING_STABILITY.read)(fig, i, Some(*win)).map_or(0.0, |v| v.0))
            .collect();
        let growth = peaks
            .windows(2)
            .map(|p| p[1] - p[0])
            .fold(f64::NEG_INFINITY, max_nan);
        let limit = Limit::Preceding {
            tolerance_m: margin.bound(growth.max(0.0), Unit::Metre, Sense::AtMost),
            tolerance_ratio: 0.0,
        };
        let comment = format!("largest measured growth {} m", shown(growth, Unit::Metre));
        let mut r = rule(&rule::STRING_STABILITY, Some(*win), limit);
        r.followers = listed;
        w.rules(&[r], &comment);
    }
}

/// `[[triggers]]` over the whole run for the followers with an event-triggered ESO: the count
/// plus the margin, and the saved share that count bound leaves (1 - max_count / samples).
fn triggers(w: &mut Writer, fig: &Figures, margin: &Margin) -> Result<(), String> {
    let n = fig.followers.len();
    let counted: Vec<u32> = (1..=n as u32)
        .filter(|&i| fig.triggers(i, None).is_some())
        .collect();
    if counted.is_empty() {
        w.note("No follower has an event-triggered ESO: no trigger bounds.");
        return Ok(());
    }
    let listed = (counted.len() != n).then(|| counted.clone());
    let (count, comment) = measured(&rule::TRIGGERS, fig, listed, None, margin)?;
    let Limit::Fixed(PerFollower::Each(bounds)) = &count.limit else {
        unreachable!("measured bounds are per follower")
    };
    let shares = counted
        .iter()
        .zip(bounds)
        .map(|(&i, &b)| {
            let share = (1.0 - b / fig.whole(i).samples.max(1) as f64).max(0.0);
            let floored = format!("{}e-4", (share * 1e4).floor());
            floored.parse().expect("a decimal literal")
        })
        .collect();
    let mut share = rule(
        &rule::SAVED_SHARE,
        None,
        Limit::Fixed(PerFollower::Each(shares)),
    );
    share.followers = count.followers.clone();
    w.note("ESO triggers per follower over the whole run, plus the margin; the share of");
    w.note("time-triggered updates saved follows from the count bound (1 - max_count / samples).");
    w.rules(&[count, share], &comment);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_are_short_toml_literals() {
        let lit = |x, unit| literal(x, unit).to_string();
        assert_eq!(lit(0.0751, Unit::Metre), "0.0751");
        assert_eq!(lit(1.5, Unit::Metre), "1.5");
        assert_eq!(lit(-12.3, Unit::Metre), "-12.3");
        assert_eq!(lit(1.42e6, Unit::Newton), "1.42e6");
        assert_eq!(lit(1.0e6, Unit::Newton), "1.0e6");
        assert_eq!(lit(978.0, Unit::Newton), "978.0");
        assert_eq!(lit(744.0, Unit::Count), "744");
        assert_eq!(lit(0.0, Unit::Metre), "0.0");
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
            let (up, down) = (round3(x, true), round3(x, false));
            assert!(up >= x && down <= x, "{x}: {up} {down}");
            assert!((up - x).abs() <= 0.011 * x.abs() && (x - down).abs() <= 0.011 * x.abs());
        }
        let m = Margin::default();
        assert_eq!(m.bound(0.0, Unit::Metre, Sense::AtMost), 0.001);
        assert_eq!(m.bound(0.0625, Unit::Metre, Sense::AtMost), 0.075);
        assert_eq!(m.bound(2.754, Unit::Metre, Sense::AtLeast), 2.2);
        assert_eq!(m.bound(1405.0, Unit::Count, Sense::AtMost), 1686.0);
    }
}
