//! `[[manoeuvres]]`: who, when and where, checked before anything runs: the keys every kind has
//! here, each kind's own keys by its module (`Spec::validate`), then no two on one vehicle at
//! once. What only the network knows (a lane's existence, a free vehicle id, a vType) is checked
//! when SUMO has loaded it.

use super::{periods, Check};
use crate::error::InputError;
use crate::manoeuvre::spec::{Checker, Keys, Spec};
use crate::scenario::file::ScenarioFile;
use crate::scenario::law::law_of;

impl Checker for Check<'_> {
    fn fail(&self, key: &str, reason: String) -> Result<(), InputError> {
        Check::fail(self, key, reason)
    }

    fn positive(&self, key: &str, x: f64) -> Result<(), InputError> {
        Check::positive(self, key, x)
    }

    fn non_negative(&self, key: &str, x: f64) -> Result<(), InputError> {
        Check::non_negative(self, key, x)
    }

    fn periods(&self, key: &str, x: f64, period_s: f64) -> Result<(), InputError> {
        periods(self, key, x, period_s).map(|_| ())
    }
}

/// Every manoeuvre's keys, then no two on one vehicle at once.
pub(super) fn check(c: &Check, f: &ScenarioFile) -> Result<(), InputError> {
    let all: Vec<&dyn Spec> = f.manoeuvres.iter().map(|m| m.spec()).collect();
    for k in 0..all.len() {
        let keys = Keys {
            checker: c,
            index: k,
            all: &all,
            duration_s: f.run.duration_s,
            control_period_s: f.run.control_period_s,
            spacing_m: f.platoon.spacing_m,
            initial_position_m: &f.platoon.initial_position_m,
        };
        common(&keys, f)?;
        all[k].validate(&keys)?;
    }
    for i in 1..=f.platoon.followers {
        if f.manoeuvres.is_empty() {
            break;
        }
        if law_of(f, i).in_world() {
            c.fail(
                "manoeuvres",
                format!(
                    "follower {i} runs SUMO's CC model, which cannot follow a changing platoon: \
                     manoeuvres need laws of ours"
                ),
            )?;
        }
    }
    for (k, m) in all.iter().enumerate() {
        let end_s = m.earliest_end_s();
        if end_s > f.run.duration_s {
            c.fail(
                &format!("manoeuvres[{}].start_s", k + 1),
                format!(
                    "it cannot complete before the run's end: with its ramp, settling and leave times it ends at {end_s} s at the earliest, after run.duration_s = {}",
                    f.run.duration_s
                ),
            )?;
        }
    }
    overlaps(c, &all)
}

/// The keys every kind has: it runs in SUMO, starts on a control period inside the run, has a
/// timeout, and names a follower of the platoon.
fn common(c: &Keys, f: &ScenarioFile) -> Result<(), InputError> {
    let m = c.all[c.index];
    let n = f.platoon.followers;
    if f.sumo.is_none() {
        c.fail("kind", "a manoeuvre needs SUMO: add a [sumo] section")?;
    }
    c.periods("start_s", m.start_s())?;
    if m.start_s() >= f.run.duration_s {
        c.fail(
            "start_s",
            format!(
                "{} s is after the run's end (run.duration_s = {})",
                m.start_s(),
                f.run.duration_s
            ),
        )?;
    }
    c.positive("timeout_s", m.timeout_s())?;
    if let Some(i) = m.follower() {
        if !(1..=n).contains(&i) {
            c.fail(
                "follower",
                format!("follower {i} does not exist: the platoon has followers 1..={n}"),
            )?;
        }
    }
    Ok(())
}

/// Two manoeuvres on one vehicle whose time spans meet (a lane change concerns every vehicle).
fn overlaps(c: &Check, ms: &[&dyn Spec]) -> Result<(), InputError> {
    for (b, mb) in ms.iter().enumerate() {
        for (a, ma) in ms.iter().enumerate().take(b) {
            let shared = match (ma.follower(), mb.follower()) {
                (Some(x), Some(y)) => x == y,
                _ => true,
            };
            let meet = ma.start_s() <= mb.latest_end_s() && mb.start_s() <= ma.latest_end_s();
            if shared && meet {
                c.fail(
                    &format!("manoeuvres[{}].start_s", b + 1),
                    format!(
                        "overlaps manoeuvres[{}] ({}, {} s to at most {} s) on the same vehicle: \
                         start it after {} s",
                        a + 1,
                        ma.kind(),
                        ma.start_s(),
                        ma.latest_end_s(),
                        ma.latest_end_s()
                    ),
                )?;
            }
        }
    }
    Ok(())
}
