//! What an envelope check found: one outcome per bound and follower, as a table, JSON or JUnit XML.

use std::fmt::Write as _;
use std::path::PathBuf;

use quick_junit::{NonSuccessKind, Property, TestCase, TestCaseStatus, TestSuite};
use serde::Serialize;

/// Which side of the limit holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Sense {
    /// worst <= limit
    AtMost,
    /// worst >= limit
    AtLeast,
}

impl Sense {
    fn symbol(self) -> &'static str {
        match self {
            Sense::AtMost => "<=",
            Sense::AtLeast => ">=",
        }
    }
}

/// One bound checked for one follower (or for the run) on one window.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Outcome {
    /// The envelope table it comes from, rules numbered from 1 in file order: "spacing_error[2]".
    pub rule: String,
    /// What was measured, with its unit: "|e| m", "gap m", "|u| N", "triggers", ...
    pub quantity: String,
    /// Follower index (1-based); None for run-level conditions.
    pub follower: Option<u32>,
    /// The closed time window, s; None is the whole run.
    pub window_s: Option<[f64; 2]>,
    pub sense: Sense,
    /// The bound; None when it has nothing to stand on (string stability behind a follower
    /// without a finite peak on the window), which fails.
    pub limit: Option<f64>,
    /// The worst value on the window; None when there was nothing to measure (which fails).
    pub worst: Option<f64>,
    /// When the worst value occurred, s.
    pub at_time_s: Option<f64>,
    /// How far beyond the limit the worst value lies (positive when violated).
    pub excess: Option<f64>,
    pub held: bool,
    #[serde(skip_serializing_if = "String::is_empty")]
    pub detail: String,
}

impl Outcome {
    pub(crate) fn new(
        rule: &str,
        quantity: &str,
        follower: Option<u32>,
        window_s: Option<[f64; 2]>,
        sense: Sense,
        limit: Option<f64>,
    ) -> Self {
        Self {
            rule: rule.to_string(),
            quantity: quantity.to_string(),
            follower,
            window_s,
            sense,
            limit,
            worst: None,
            at_time_s: None,
            excess: None,
            held: false,
            detail: String::new(),
        }
    }

    /// Sets the measured worst value and its time, and decides whether the bound held.
    pub(crate) fn with(mut self, worst: Option<f64>, at_time_s: Option<f64>) -> Self {
        self.worst = worst;
        self.at_time_s = at_time_s;
        self.excess = worst.zip(self.limit).map(|(w, l)| match self.sense {
            Sense::AtMost => w - l,
            Sense::AtLeast => l - w,
        });
        // NaN compares false, so a NaN sample fails; so does a missing limit.
        self.held = worst
            .zip(self.limit)
            .is_some_and(|(w, l)| match self.sense {
                Sense::AtMost => w <= l,
                Sense::AtLeast => w >= l,
            });
        if worst.is_none() && self.detail.is_empty() {
            self.detail = "no samples on the window".to_string();
        }
        self
    }

    pub(crate) fn detail(mut self, d: String) -> Self {
        if !d.is_empty() {
            self.detail = d;
        }
        self
    }

    /// "[6, 12] s", or "whole run".
    pub fn window_label(&self) -> String {
        self.window_s.map_or("whole run".to_string(), |w| {
            format!("[{}, {}] s", w[0], w[1])
        })
    }

    /// The bound for people: "-" where there is none.
    pub fn limit_label(&self) -> String {
        self.limit.map_or("-".to_string(), num)
    }

    /// "follower 3", or "run".
    pub fn follower_label(&self) -> String {
        self.follower
            .map_or("run".to_string(), |i| format!("follower {i}"))
    }

    /// One line for logs and JUnit: what, where, when, by how much.
    pub fn sentence(&self) -> String {
        let mut s = format!(
            "{}: {} on {}: {} = {} {} {} ",
            self.rule,
            self.follower_label(),
            self.window_label(),
            self.quantity,
            self.worst.map_or("-".to_string(), num),
            if self.held { "within" } else { "violates" },
            self.sense.symbol(),
        );
        s += &self.limit_label();
        if let Some(t) = self.at_time_s {
            let _ = write!(s, " at t = {t:.3} s");
        }
        if let (false, Some(x)) = (self.held, self.excess) {
            let _ = write!(s, " (by {})", num(x));
        }
        if !self.detail.is_empty() {
            let _ = write!(s, "; {}", self.detail);
        }
        s
    }
}

/// A number for people: small whole numbers as they are, four decimals in [0.001, 1000), else
/// four significant digits.
pub(crate) fn num(x: f64) -> String {
    let a = x.abs();
    if x.fract() == 0.0 && a < 1e5 {
        format!("{x}")
    } else if (1e-3..1e3).contains(&a) {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}

/// The result of checking one run against one envelope.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    pub envelope: PathBuf,
    pub run_dir: PathBuf,
    pub scenario: String,
    pub backend: String,
    /// Remarks that do not fail the check (the run's scenario or backend differs from the envelope's).
    pub notes: Vec<String>,
    pub outcomes: Vec<Outcome>,
}

/// The JSON shape of `platoon check --format json`.
#[derive(Serialize)]
struct JsonReport<'a> {
    passed: bool,
    checks: usize,
    violations: usize,
    #[serde(flatten)]
    report: &'a Report,
}

impl Report {
    /// True when every bound held.
    pub fn passed(&self) -> bool {
        self.outcomes.iter().all(|o| o.held)
    }

    /// The outcomes that did not hold.
    pub fn violations(&self) -> impl Iterator<Item = &Outcome> {
        self.outcomes.iter().filter(|o| !o.held)
    }

    /// The violations as a table (follower, window, bound, worst value, time, excess), then a verdict line.
    pub fn table(&self) -> String {
        self.table_with(false)
    }

    /// Like `table`, listing every outcome when `all` is true.
    pub fn table_with(&self, all: bool) -> String {
        let mut out = String::new();
        for n in &self.notes {
            let _ = writeln!(out, "note: {n}");
        }
        let rows: Vec<&Outcome> = self.outcomes.iter().filter(|o| all || !o.held).collect();
        if !rows.is_empty() {
            let _ = writeln!(
                out,
                "{:<9} {:<13} {:<28} {:>12} {:>10} {:>12} {:<5} rule",
                "follower", "window", "bound", "worst", "at t [s]", "excess", ""
            );
            for o in rows {
                let _ = writeln!(
                    out,
                    "{:<9} {:<13} {:<28} {:>12} {:>10} {:>12} {:<5} {}{}",
                    o.follower.map_or("run".to_string(), |i| i.to_string()),
                    o.window_s
                        .map_or("whole run".to_string(), |w| format!("[{}, {}]", w[0], w[1])),
                    format!("{} {} {}", o.quantity, o.sense.symbol(), o.limit_label()),
                    o.worst.map_or("-".to_string(), num),
                    o.at_time_s.map_or("-".to_string(), |t| format!("{t:.3}")),
                    o.excess
                        .filter(|_| !o.held)
                        .map_or("-".to_string(), |x| format!("+{}", num(x))),
                    if o.held { "ok" } else { "FAIL" },
                    o.rule,
                    if o.detail.is_empty() {
                        String::new()
                    } else {
                        format!(" ({})", o.detail)
                    }
                );
            }
        }
        let bad = self.violations().count();
        let _ = writeln!(
            out,
            "envelope {}: {} ({} of {} checks violated; run {}, scenario {}, backend {})",
            self.envelope.display(),
            if bad == 0 { "held" } else { "VIOLATED" },
            bad,
            self.outcomes.len(),
            self.run_dir.display(),
            self.scenario,
            self.backend
        );
        out
    }

    /// The report as pretty JSON, with `passed`, `checks` and `violations` counts on top.
    pub fn json(&self) -> String {
        serde_json::to_string_pretty(&JsonReport {
            passed: self.passed(),
            checks: self.outcomes.len(),
            violations: self.violations().count(),
            report: self,
        })
        .expect("a report serializes")
    }

    /// The report as JUnit XML: one test suite, one test case per outcome, a failure per violation.
    pub fn junit(&self) -> String {
        let mut suite = TestSuite::new(format!("envelope {}", self.scenario));
        suite.add_properties([
            Property::new("envelope", self.envelope.display().to_string()),
            Property::new("run_dir", self.run_dir.display().to_string()),
            Property::new("backend", self.backend.as_str()),
        ]);
        let mut names = std::collections::HashSet::new();
        for o in &self.outcomes {
            let mut name = format!("{} {} {}", o.rule, o.follower_label(), o.window_label());
            if let Some(t) = o.at_time_s.filter(|_| o.rule.starts_with("safety.")) {
                let _ = write!(name, " at t = {t} s");
            }
            let base = name.clone();
            for k in 2.. {
                if names.insert(name.clone()) {
                    break;
                }
                name = format!("{base} #{k}");
            }
            let status = if o.held {
                TestCaseStatus::success()
            } else {
                let mut s = TestCaseStatus::non_success(NonSuccessKind::Failure);
                s.set_type("envelope violation")
                    .set_message(o.sentence())
                    .set_description(o.sentence());
                s
            };
            let mut case = TestCase::new(name, status);
            case.set_classname(format!("platoon.envelope.{}", self.scenario));
            suite.add_test_case(case);
        }
        if !self.notes.is_empty() {
            let notes: String = self.notes.iter().map(|n| format!("note: {n}\n")).collect();
            suite.set_system_out(notes);
        }
        junit(suite)
    }
}

/// A JUnit document named "platoon check" holding one suite.
fn junit(suite: TestSuite) -> String {
    let mut report = quick_junit::Report::new("platoon check");
    report.add_test_suite(suite);
    report.to_string().expect("a JUnit report serialises")
}

/// JUnit XML for a check that could not run (bad input): one test case in error.
pub fn junit_error(name: &str, message: &str) -> String {
    let mut status = TestCaseStatus::non_success(NonSuccessKind::Error);
    status
        .set_type("bad input")
        .set_message(message)
        .set_description(message);
    let mut case = TestCase::new(name, status);
    case.set_classname("platoon.envelope");
    let mut suite = TestSuite::new(name);
    suite.add_test_case(case);
    junit(suite)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn junit_has_one_case_per_outcome_and_a_failure_per_violation() {
        let o = Outcome::new(
            "spacing_error[1]",
            "|e| m",
            Some(1),
            None,
            Sense::AtMost,
            Some(1.0),
        );
        let report = Report {
            envelope: PathBuf::from("e.toml"),
            run_dir: PathBuf::from("run"),
            scenario: "s<1>".to_string(),
            backend: "pure".to_string(),
            notes: vec!["a & b".to_string()],
            outcomes: vec![
                o.clone().with(Some(0.5), None),
                o.with(Some(2.0), Some(3.0)),
            ],
        };
        let xml = report.junit();
        assert!(
            xml.contains("tests=\"2\"") && xml.contains("failures=\"1\""),
            "{xml}"
        );
        assert_eq!(xml.matches("<testcase ").count(), 2);
        assert!(xml.contains("name=\"spacing_error[1] follower 1 whole run #2\""));
        assert!(xml.contains("type=\"envelope violation\"") && xml.contains("at t = 3.000 s"));
        assert!(
            xml.contains("s&lt;1&gt;") && xml.contains("a &amp; b"),
            "{xml}"
        );
    }

    #[test]
    fn outcomes_decide_with_nan_failing() {
        let o = Outcome::new("r", "|e| m", Some(1), None, Sense::AtMost, Some(1.0));
        assert!(o.clone().with(Some(1.0), None).held);
        assert!(!o.clone().with(Some(1.5), None).held);
        assert!(!o.clone().with(Some(f64::NAN), None).held);
        assert!(!o.with(None, None).held);
        let g = Outcome::new("r", "gap m", Some(1), None, Sense::AtLeast, Some(1.0));
        assert_eq!(g.with(Some(0.25), Some(3.0)).excess, Some(0.75));
        let none = Outcome::new("r", "peak |e| m", Some(2), None, Sense::AtMost, None);
        let none = none.with(Some(0.1), None);
        assert!(!none.held && none.excess.is_none());
        assert!(!none.sentence().contains("NaN"), "{}", none.sentence());
    }
}
