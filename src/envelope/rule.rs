//! The one envelope rule: a quantity read from a run's figures, on a window, for some followers,
//! with a bound per follower from above or below. The table of quantities says where each lives
//! in the envelope file and how the figures give it. Pure.

use super::report::Sense;
use crate::record::comfort::Comfort;
use crate::record::figures::{Figures, Window};

/// What a quantity is counted in: it picks the recording floor and how a bound is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    Metre,
    Newton,
    Count,
    Share,
    /// m/s^2, m/s^3, 1/s or s: recorded with the metre's floor.
    Rate,
}

/// A value and, when known, the time it was seen, s.
pub type Reading = Option<(f64, Option<f64>)>;

/// A bounded quantity: its file table and key, its report label, and how to read it.
#[derive(Debug)]
pub struct Quantity {
    /// The `[[table]]` that holds its rules.
    pub table: &'static str,
    /// The key of its bound in that table.
    pub key: &'static str,
    /// How reports name it, with its unit: "|e| m".
    pub label: &'static str,
    pub unit: Unit,
    pub sense: Sense,
    /// The least and greatest bound a file may state.
    pub range: [f64; 2],
    /// Only a follower whose law has an event-triggered ESO has it.
    pub needs_eso: bool,
    /// Its worst value for follower `i` on a window; None when there is nothing to measure.
    pub read: fn(&Figures, u32, Window) -> Reading,
}

fn abs_error(f: &Figures, i: u32, w: Window) -> Reading {
    f.on(i, w).peak_abs_error_m.map(|(x, t)| (x, Some(t)))
}

fn gap(f: &Figures, i: u32, w: Window) -> Reading {
    f.on(i, w).min_gap_m.map(|(x, t)| (x, Some(t)))
}

fn abs_force(f: &Figures, i: u32, w: Window) -> Reading {
    f.on(i, w).peak_abs_force_n.map(|(x, t)| (x, Some(t)))
}

fn triggers(f: &Figures, i: u32, w: Window) -> Reading {
    f.triggers(i, w).map(|n| (n as f64, None))
}

fn saved_share(f: &Figures, i: u32, w: Window) -> Reading {
    f.saved_share(i, w).map(|x| (x, None))
}

const POSITIVE: [f64; 2] = [0.0, f64::INFINITY];

/// |e_i| <= max_abs_m.
pub static SPACING_ERROR: Quantity = Quantity {
    table: "spacing_error",
    key: "max_abs_m",
    label: "|e| m",
    unit: Unit::Metre,
    sense: Sense::AtMost,
    range: POSITIVE,
    needs_eso: false,
    read: abs_error,
};

/// Bumper-to-bumper gap >= min_m.
pub static GAP: Quantity = Quantity {
    table: "gap",
    key: "min_m",
    label: "gap m",
    unit: Unit::Metre,
    sense: Sense::AtLeast,
    range: [f64::NEG_INFINITY, f64::INFINITY],
    needs_eso: false,
    read: gap,
};

/// |u_i| <= max_abs_force_n.
pub static CONTROL_EFFORT: Quantity = Quantity {
    table: "control_effort",
    key: "max_abs_force_n",
    label: "|u| N",
    unit: Unit::Newton,
    sense: Sense::AtMost,
    range: POSITIVE,
    needs_eso: false,
    read: abs_force,
};

/// ESO triggering instants <= max_count.
pub static TRIGGERS: Quantity = Quantity {
    table: "triggers",
    key: "max_count",
    label: "triggers",
    unit: Unit::Count,
    sense: Sense::AtMost,
    range: POSITIVE,
    needs_eso: true,
    read: triggers,
};

/// 1 - triggers / samples >= min_saved_share.
pub static SAVED_SHARE: Quantity = Quantity {
    table: "triggers",
    key: "min_saved_share",
    label: "saved share",
    unit: Unit::Share,
    sense: Sense::AtLeast,
    range: [0.0, 1.0],
    needs_eso: true,
    read: saved_share,
};

fn comfort(f: &Figures, i: u32, w: Window) -> Comfort {
    f.on(i, w).comfort.comfort()
}

fn rms_jerk(f: &Figures, i: u32, w: Window) -> Reading {
    comfort(f, i, w).rms_jerk_mps3.map(|x| (x, None))
}

fn jerk_1s(f: &Figures, i: u32, w: Window) -> Reading {
    comfort(f, i, w).max_abs_jerk_1s_mps3.map(|x| (x, None))
}

fn decel_2s(f: &Figures, i: u32, w: Window) -> Reading {
    comfort(f, i, w).max_decel_2s_mps2.map(|x| (x, None))
}

/// A law without limits of its own is never on them.
fn on_law_limits(f: &Figures, i: u32, w: Window) -> Reading {
    let c = comfort(f, i, w);
    c.on_law_limits_share
        .or(c.rms_force_n.map(|_| 0.0))
        .map(|x| (x, None))
}

/// A car without an actuator model is never on its limits.
fn on_actuator_limits(f: &Figures, i: u32, w: Window) -> Reading {
    let c = comfort(f, i, w);
    c.on_actuator_limits_share
        .or(c.rms_force_n.map(|_| 0.0))
        .map(|x| (x, None))
}

fn reversals(f: &Figures, i: u32, w: Window) -> Reading {
    comfort(f, i, w).force_reversals_per_s.map(|x| (x, None))
}

/// A `[[comfort]]` bound from above; on the whole run, after `objectives.transient_s`.
const fn comfort_bound(
    key: &'static str,
    label: &'static str,
    unit: Unit,
    read: fn(&Figures, u32, Window) -> Reading,
) -> Quantity {
    Quantity {
        table: "comfort",
        key,
        label,
        unit,
        sense: Sense::AtMost,
        range: if matches!(unit, Unit::Share) {
            [0.0, 1.0]
        } else {
            POSITIVE
        },
        needs_eso: false,
        read,
    }
}

/// RMS jerk <= max_rms_jerk_mps3.
pub static RMS_JERK: Quantity =
    comfort_bound("max_rms_jerk_mps3", "RMS jerk m/s^3", Unit::Rate, rms_jerk);
/// ISO 15622's jerk over 1 s <= max_abs_jerk_1s_mps3.
pub static JERK_1S: Quantity = comfort_bound(
    "max_abs_jerk_1s_mps3",
    "jerk over 1 s m/s^3",
    Unit::Rate,
    jerk_1s,
);
/// ISO 15622's deceleration over 2 s <= max_decel_2s_mps2.
pub static DECEL_2S: Quantity = comfort_bound(
    "max_decel_2s_mps2",
    "decel over 2 s m/s^2",
    Unit::Rate,
    decel_2s,
);
/// Share of steps on the law's own force limits <= max_on_law_limits_share.
pub static ON_LAW_LIMITS: Quantity = comfort_bound(
    "max_on_law_limits_share",
    "on law limits",
    Unit::Share,
    on_law_limits,
);
/// Share of steps on the actuator's limits <= max_on_actuator_limits_share.
pub static ON_ACTUATOR_LIMITS: Quantity = comfort_bound(
    "max_on_actuator_limits_share",
    "on actuator limits",
    Unit::Share,
    on_actuator_limits,
);
/// Force sign reversals per s <= max_force_reversals_per_s.
pub static FORCE_REVERSALS: Quantity = comfort_bound(
    "max_force_reversals_per_s",
    "force reversals 1/s",
    Unit::Rate,
    reversals,
);

/// Every `[[comfort]]` bound, in its table's key order.
pub static COMFORT: [&Quantity; 6] = [
    &RMS_JERK,
    &JERK_1S,
    &DECEL_2S,
    &ON_LAW_LIMITS,
    &ON_ACTUATOR_LIMITS,
    &FORCE_REVERSALS,
];

fn interventions(f: &Figures, i: u32, w: Window) -> Reading {
    let t = &f.on(i, w).supervisor;
    Some((t.interventions().interventions as f64, None))
}

fn intervened(f: &Figures, i: u32, w: Window) -> Reading {
    let t = &f.on(i, w).supervisor;
    Some((t.interventions().intervened_s, None))
}

/// Safety-supervisor episodes <= max_interventions.
pub static INTERVENTIONS: Quantity = Quantity {
    table: "supervisor",
    key: "max_interventions",
    label: "interventions",
    unit: Unit::Count,
    sense: Sense::AtMost,
    range: POSITIVE,
    needs_eso: false,
    read: interventions,
};

/// Time under the safety supervisor <= max_intervened_s.
pub static INTERVENED: Quantity = Quantity {
    table: "supervisor",
    key: "max_intervened_s",
    label: "intervened s",
    unit: Unit::Rate,
    sense: Sense::AtMost,
    range: POSITIVE,
    needs_eso: false,
    read: intervened,
};

/// peak|e_i| <= (1 + tolerance_ratio) peak|e_(i-1)| + tolerance_m.
pub static STRING_STABILITY: Quantity = Quantity {
    table: "string_stability",
    key: "tolerance_m",
    label: "peak |e| m",
    unit: Unit::Metre,
    sense: Sense::AtMost,
    range: POSITIVE,
    needs_eso: false,
    read: abs_error,
};

/// A bound given once for every selected follower, or once per selected follower in order.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(
    untagged,
    expecting = "a number, or an array with one number per follower"
)]
pub enum PerFollower {
    /// The same bound for every selected follower.
    All(f64),
    /// One bound per selected follower, in the order of `followers` (or 1..=n).
    Each(Vec<f64>),
}

impl PerFollower {
    /// The bound for the `k`-th selected follower (0-based), when the lengths agree.
    pub fn get(&self, k: usize) -> f64 {
        match self {
            PerFollower::All(x) => *x,
            PerFollower::Each(xs) => xs[k],
        }
    }

    /// Every value stated.
    pub fn values(&self) -> &[f64] {
        match self {
            PerFollower::All(x) => std::slice::from_ref(x),
            PerFollower::Each(xs) => xs,
        }
    }
}

/// How a rule's bound for one follower is set.
#[derive(Clone, Debug, PartialEq)]
pub enum Limit {
    /// Stated per follower.
    Fixed(PerFollower),
    /// (1 + tolerance_ratio) times the preceding listed follower's value, plus tolerance_m.
    Preceding {
        tolerance_m: f64,
        tolerance_ratio: f64,
    },
}

/// One bound: `quantity` of each of `followers` on `window_s`, against `limit`.
#[derive(Clone, Debug)]
pub struct Rule {
    /// Its table numbered from 1 in file order, as reports name it: "spacing_error[2]".
    pub name: String,
    pub quantity: &'static Quantity,
    /// The closed time window, s; None is the whole run.
    pub window_s: Window,
    /// The followers it applies to, in order; None is every follower of the run.
    pub followers: Option<Vec<u32>>,
    pub limit: Limit,
}

impl Rule {
    /// The followers of a run of `n` it applies to.
    pub fn selection(&self, n: usize) -> Vec<u32> {
        self.followers
            .clone()
            .unwrap_or_else(|| (1..=n as u32).collect())
    }

    /// The key its bound is stated under: "spacing_error[2].max_abs_m".
    pub fn key(&self) -> String {
        format!("{}.{}", self.name, self.quantity.key)
    }
}
