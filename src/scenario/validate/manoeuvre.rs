//! `[[manoeuvres]]`: who, when and where, checked before anything runs. What only the network
//! knows (a lane's existence, a free vehicle id, a vType) is checked when SUMO has loaded it.

use super::{periods, Check};
use crate::error::InputError;
use crate::scenario::file::manoeuvre::{ManoeuvreSection, AT_PLACE_M};
use crate::scenario::file::ScenarioFile;
use crate::scenario::law::law_of;

/// Every manoeuvre's keys, then no two on one vehicle at once.
pub(super) fn check(c: &Check, f: &ScenarioFile) -> Result<(), InputError> {
    let n = f.platoon.followers;
    for (k, m) in f.manoeuvres.iter().enumerate() {
        let at = |key: &str| format!("manoeuvres[{}].{key}", k + 1);
        if f.sumo.is_none() {
            c.fail(&at("kind"), "a manoeuvre needs SUMO: add a [sumo] section")?;
        }
        periods(c, &at("start_s"), m.start_s(), f.run.control_period_s)?;
        if m.start_s() >= f.run.duration_s {
            c.fail(
                &at("start_s"),
                format!(
                    "{} s is after the run's end (run.duration_s = {})",
                    m.start_s(),
                    f.run.duration_s
                ),
            )?;
        }
        c.positive(&at("timeout_s"), m.timeout_s())?;
        if let Some(i) = m.follower() {
            if !(1..=n).contains(&i) {
                c.fail(
                    &at("follower"),
                    format!("follower {i} does not exist: the platoon has followers 1..={n}"),
                )?;
            }
        }
        match m {
            ManoeuvreSection::CutIn {
                vehicle_id,
                vehicle_type,
                leave_s,
                settle_s,
                start_s,
                ..
            } => {
                if vehicle_id.is_empty() {
                    c.fail(&at("vehicle_id"), "must name the car that cuts in")?;
                }
                let same = f.manoeuvres[..k].iter().position(|o| {
                    matches!(o, ManoeuvreSection::CutIn { vehicle_id: v, .. } if v == vehicle_id)
                });
                if let Some(j) = same {
                    c.fail(
                        &at("vehicle_id"),
                        format!(
                            "{vehicle_id:?} is manoeuvres[{}]'s car too: name a new one",
                            j + 1
                        ),
                    )?;
                }
                if vehicle_type.is_empty() {
                    c.fail(&at("vehicle_type"), "must name a vType of the route file")?;
                }
                c.positive(&at("settle_s"), *settle_s)?;
                if let Some(l) = leave_s {
                    periods(c, &at("leave_s"), *l, f.run.control_period_s)?;
                    if l <= start_s {
                        c.fail(
                            &at("leave_s"),
                            format!("{l} s is not after start_s = {start_s} s"),
                        )?;
                    }
                    if *l >= f.run.duration_s {
                        c.fail(
                            &at("leave_s"),
                            format!(
                                "{l} s is not before the run's end (run.duration_s = {})",
                                f.run.duration_s
                            ),
                        )?;
                    }
                }
            }
            ManoeuvreSection::Join {
                approach_mps,
                open_gap_m,
                ramp_s,
                settle_s,
                follower,
                ..
            } => {
                c.positive(&at("approach_mps"), *approach_mps)?;
                if let Some(g) = open_gap_m {
                    c.non_negative(&at("open_gap_m"), *g)?;
                }
                c.positive(&at("ramp_s"), *ramp_s)?;
                c.positive(&at("settle_s"), *settle_s)?;
                newcomer(c, f, k, *follower)?;
            }
            ManoeuvreSection::Split {
                open_gap_m,
                ramp_s,
                cruise_speed_mps,
                ..
            } => {
                c.non_negative(&at("open_gap_m"), *open_gap_m)?;
                c.positive(&at("ramp_s"), *ramp_s)?;
                if let Some(v) = cruise_speed_mps {
                    c.non_negative(&at("cruise_speed_mps"), *v)?;
                }
            }
            ManoeuvreSection::Merge {
                approach_mps,
                settle_s,
                follower,
                ..
            } => {
                c.positive(&at("approach_mps"), *approach_mps)?;
                c.positive(&at("settle_s"), *settle_s)?;
                newcomer(c, f, k, *follower)?;
                rear_group(c, f, k, *follower)?;
            }
            ManoeuvreSection::LaneChange { .. } => {}
            ManoeuvreSection::Leave {
                open_gap_m,
                ramp_s,
                settle_s,
                ..
            } => {
                c.non_negative(&at("open_gap_m"), *open_gap_m)?;
                c.positive(&at("ramp_s"), *ramp_s)?;
                c.positive(&at("settle_s"), *settle_s)?;
            }
        }
    }
    for i in 1..=n {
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
    for (k, m) in f.manoeuvres.iter().enumerate() {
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
    overlaps(c, f)
}

/// Manoeuvre k's merging `follower` starts behind its place: else there is nothing to merge.
fn rear_group(c: &Check, f: &ScenarioFile, k: usize, follower: usize) -> Result<(), InputError> {
    let x = &f.platoon.initial_position_m;
    let (Some(ahead), Some(own)) = (x.get(follower - 1), x.get(follower)) else {
        return Ok(()); // the positions' own check names them
    };
    let behind_place_m = ahead - own - f.platoon.spacing_m;
    if behind_place_m < AT_PLACE_M {
        c.fail(
            &format!("manoeuvres[{}].follower", k + 1),
            format!(
                "follower {follower} starts {behind_place_m} m behind its place (platoon.initial_position_m, spacing_m = {}): a merge brings a group that starts further back than {AT_PLACE_M} m",
                f.platoon.spacing_m
            ),
        )?;
    }
    Ok(())
}

/// Manoeuvre k's `follower` is no member until it completes: no other manoeuvre may bring it
/// in too, or concern it before.
fn newcomer(c: &Check, f: &ScenarioFile, k: usize, follower: usize) -> Result<(), InputError> {
    let at = |key: &str| format!("manoeuvres[{}].{key}", k + 1);
    let m = &f.manoeuvres[k];
    let twice = f.manoeuvres[..k]
        .iter()
        .position(|o| o.newcomer() == Some(follower));
    if let Some(j) = twice {
        let why = format!(
            "follower {follower} comes in with manoeuvres[{}] already",
            j + 1
        );
        c.fail(&at("follower"), why)?;
    }
    let before = f.manoeuvres.iter().position(|o| {
        o.newcomer().is_none() && o.follower() == Some(follower) && o.start_s() < m.start_s()
    });
    if let Some(j) = before {
        let why = format!(
            "follower {follower} is not a member before its {}, but manoeuvres[{}] concerns it at {} s",
            m.kind(),
            j + 1,
            f.manoeuvres[j].start_s()
        );
        c.fail(&at("start_s"), why)?;
    }
    Ok(())
}

/// Two manoeuvres on one vehicle whose time spans meet (a lane change concerns every vehicle).
fn overlaps(c: &Check, f: &ScenarioFile) -> Result<(), InputError> {
    let ms = &f.manoeuvres;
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
