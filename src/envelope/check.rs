//! Evaluates an envelope against a run held in memory (trace and summary). Pure: no I/O, no clock.

use std::path::Path;

use super::file::{Envelope, PerFollower};
use super::report::{Outcome, Report, Sense};
use crate::error::InputError;
use crate::record::trace::FollowerSeries;
use crate::record::{Summary, Trace};
use crate::world::EventRecord;

/// Time tolerance at window edges, s (as the summary uses).
const EDGE_S: f64 = 1e-9;

/// Whether `t` lies in the closed window (a missing window is the whole run).
pub(crate) fn in_window(t: f64, w: Option<[f64; 2]>) -> bool {
    w.is_none_or(|w| t >= w[0] - EDGE_S && t <= w[1] + EDGE_S)
}

/// The largest |x| on the window and its time; None when the window holds no sample.
pub(crate) fn peak_abs(time_s: &[f64], xs: &[f64], w: Option<[f64; 2]>) -> Option<(f64, f64)> {
    let mut best: Option<(f64, f64)> = None;
    for (&t, &x) in time_s.iter().zip(xs) {
        if in_window(t, w) && best.is_none_or(|(b, _)| x.abs() > b || x.is_nan()) {
            best = Some((x.abs(), t));
            if x.is_nan() {
                break;
            }
        }
    }
    best
}

/// The smallest x on the window and its time; None when the window holds no sample.
pub(crate) fn min_of(time_s: &[f64], xs: &[f64], w: Option<[f64; 2]>) -> Option<(f64, f64)> {
    let mut best: Option<(f64, f64)> = None;
    for (&t, &x) in time_s.iter().zip(xs) {
        if in_window(t, w) && best.is_none_or(|(b, _)| x < b || x.is_nan()) {
            best = Some((x, t));
            if x.is_nan() {
                break;
            }
        }
    }
    best
}

/// ESO triggers and samples on the window; None when the follower's law has no event-triggered ESO.
pub(crate) fn triggers_in(s: &FollowerSeries, w: Option<[f64; 2]>) -> Option<(u64, u64)> {
    if !s.q_hat_mps3.iter().any(Option::is_some) {
        return None;
    }
    let (mut fired, mut samples) = (0, 0);
    for (&t, &x) in s.time_s.iter().zip(&s.triggered) {
        if in_window(t, w) {
            samples += 1;
            fired += u64::from(x);
        }
    }
    Some((fired, samples))
}

/// Followers a rule applies to, checked against the run.
fn selection(
    env: &Envelope,
    key: &str,
    followers: &Option<Vec<u32>>,
    n: usize,
) -> Result<Vec<u32>, InputError> {
    match followers {
        None => Ok((1..=n as u32).collect()),
        Some(f) => {
            if let Some(i) = f.iter().find(|&&i| i as usize > n) {
                return Err(InputError::new(
                    &env.path,
                    format!("{key}.followers"),
                    format!("follower {i} does not exist: the run has {n} followers"),
                ));
            }
            Ok(f.clone())
        }
    }
}

fn fits(
    env: &Envelope,
    key: &str,
    b: &PerFollower,
    selected: usize,
    listed: bool,
) -> Result<(), InputError> {
    match b {
        PerFollower::Each(xs) if xs.len() != selected => Err(InputError::new(
            &env.path,
            key,
            format!(
                "has {} entries but the rule covers {selected} followers ({})",
                xs.len(),
                if listed {
                    "those listed in `followers`"
                } else {
                    "every follower of the run"
                }
            ),
        )),
        _ => Ok(()),
    }
}

fn no_events(out: &mut Vec<Outcome>, rule: &str, what: &str, events: &[EventRecord]) {
    if events.is_empty() {
        out.push(Outcome::new(rule, what, None, None, Sense::AtMost, 0.0).with(Some(0.0), None));
    }
    for e in events {
        out.push(
            Outcome::new(rule, what, e.event.follower(), None, Sense::AtMost, 0.0)
                .with(Some(1.0), Some(e.time_s))
                .detail(e.event.to_string()),
        );
    }
}

/// Checks a run (its trace and summary) against the envelope.
///
/// Bad input is an error: a summary that does not match the trace, or an envelope that does not
/// fit the run (a follower it names does not exist, a per-follower array of the wrong length).
pub fn evaluate(
    env: &Envelope,
    trace: &Trace,
    summary: &Summary,
    run_dir: &Path,
) -> Result<Report, InputError> {
    let n = trace.followers.len();
    let summary_path = run_dir.join("summary.json");
    if summary.followers.len() != n || summary.steps_recorded != trace.steps {
        return Err(InputError::new(
            &summary_path,
            "steps_recorded",
            format!(
                "does not match trace.csv: summary has {} followers and {} steps, the trace {n} and {}",
                summary.followers.len(),
                summary.steps_recorded,
                trace.steps
            ),
        ));
    }
    let f = &env.file;
    if let Some(want) = f.envelope.followers.filter(|&w| w != n) {
        return Err(InputError::new(
            &env.path,
            "envelope.followers",
            format!("is {want}, but the run has {n} followers"),
        ));
    }
    let mut notes = Vec::new();
    if let Some(s) = f
        .envelope
        .scenario
        .as_ref()
        .filter(|s| **s != summary.scenario)
    {
        notes.push(format!(
            "the envelope was recorded for scenario {s:?}, the run is {:?}",
            summary.scenario
        ));
    }
    if let Some(b) = f
        .envelope
        .backend
        .as_ref()
        .filter(|b| **b != summary.backend)
    {
        notes.push(format!(
            "the envelope was recorded with backend {b:?}, the run used {:?}",
            summary.backend
        ));
    }
    let mut out = Vec::new();

    let s = &f.safety;
    if s.require_complete {
        out.push(
            Outcome::new(
                "safety.require_complete",
                "steps recorded",
                None,
                None,
                Sense::AtLeast,
                (summary.steps_planned + 1) as f64,
            )
            .with(Some(summary.steps_recorded as f64), None)
            .detail(if summary.interrupted {
                "the run was interrupted".to_string()
            } else if !summary.completed {
                summary
                    .other_events
                    .last()
                    .map(|e| e.to_string())
                    .unwrap_or_default()
            } else {
                String::new()
            }),
        );
    }
    if s.no_collision {
        no_events(
            &mut out,
            "safety.no_collision",
            "collisions",
            &summary.collisions,
        );
    }
    if s.no_teleport {
        no_events(
            &mut out,
            "safety.no_teleport",
            "teleports",
            &summary.teleports,
        );
    }
    if let Some(m) = s.max_late_commands {
        out.push(
            Outcome::new(
                "safety.max_late_commands",
                "late commands",
                None,
                None,
                Sense::AtMost,
                m as f64,
            )
            .with(Some(summary.late_commands as f64), None),
        );
    }
    if let Some(m) = s.max_rejected_messages {
        out.push(
            Outcome::new(
                "safety.max_rejected_messages",
                "rejected messages",
                None,
                None,
                Sense::AtMost,
                m as f64,
            )
            .with(Some(summary.rejected_messages as f64), None),
        );
    }

    for (k, r) in f.spacing_error.iter().enumerate() {
        let rule = format!("spacing_error[{}]", k + 1);
        let sel = selection(env, &rule, &r.followers, n)?;
        let key = format!("{rule}.max_abs_m");
        fits(env, &key, &r.max_abs_m, sel.len(), r.followers.is_some())?;
        for (j, &i) in sel.iter().enumerate() {
            let series = &trace.followers[i as usize - 1];
            let (worst, at) = peak_abs(&series.time_s, &series.spacing_error_m, r.window_s).unzip();
            out.push(
                Outcome::new(
                    &rule,
                    "|e| m",
                    Some(i),
                    r.window_s,
                    Sense::AtMost,
                    r.max_abs_m.get(j),
                )
                .with(worst, at),
            );
        }
    }
    for (k, r) in f.gap.iter().enumerate() {
        let rule = format!("gap[{}]", k + 1);
        let sel = selection(env, &rule, &r.followers, n)?;
        fits(
            env,
            &format!("{rule}.min_m"),
            &r.min_m,
            sel.len(),
            r.followers.is_some(),
        )?;
        for (j, &i) in sel.iter().enumerate() {
            let series = &trace.followers[i as usize - 1];
            let (worst, at) = min_of(&series.time_s, &series.gap_m, r.window_s).unzip();
            out.push(
                Outcome::new(
                    &rule,
                    "gap m",
                    Some(i),
                    r.window_s,
                    Sense::AtLeast,
                    r.min_m.get(j),
                )
                .with(worst, at),
            );
        }
    }
    for (k, r) in f.control_effort.iter().enumerate() {
        let rule = format!("control_effort[{}]", k + 1);
        let sel = selection(env, &rule, &r.followers, n)?;
        fits(
            env,
            &format!("{rule}.max_abs_force_n"),
            &r.max_abs_force_n,
            sel.len(),
            r.followers.is_some(),
        )?;
        for (j, &i) in sel.iter().enumerate() {
            let series = &trace.followers[i as usize - 1];
            let (worst, at) = peak_abs(&series.time_s, &series.force_n, r.window_s).unzip();
            out.push(
                Outcome::new(
                    &rule,
                    "|u| N",
                    Some(i),
                    r.window_s,
                    Sense::AtMost,
                    r.max_abs_force_n.get(j),
                )
                .with(worst, at),
            );
        }
    }
    for (k, r) in f.triggers.iter().enumerate() {
        let rule = format!("triggers[{}]", k + 1);
        let sel = selection(env, &rule, &r.followers, n)?;
        for (b, name) in [
            (&r.max_count, "max_count"),
            (&r.min_saved_share, "min_saved_share"),
        ] {
            if let Some(b) = b {
                fits(
                    env,
                    &format!("{rule}.{name}"),
                    b,
                    sel.len(),
                    r.followers.is_some(),
                )?;
            }
        }
        for (j, &i) in sel.iter().enumerate() {
            let measured = triggers_in(&trace.followers[i as usize - 1], r.window_s);
            let why = if measured.is_none() {
                "this follower's law has no event-triggered ESO".to_string()
            } else {
                String::new()
            };
            if let Some(b) = &r.max_count {
                out.push(
                    Outcome::new(
                        &rule,
                        "triggers",
                        Some(i),
                        r.window_s,
                        Sense::AtMost,
                        b.get(j),
                    )
                    .with(measured.map(|(c, _)| c as f64), None)
                    .detail(why.clone()),
                );
            }
            if let Some(b) = &r.min_saved_share {
                let share = measured.and_then(|(c, s)| (s > 0).then(|| 1.0 - c as f64 / s as f64));
                out.push(
                    Outcome::new(
                        &rule,
                        "saved share",
                        Some(i),
                        r.window_s,
                        Sense::AtLeast,
                        b.get(j),
                    )
                    .with(share, None)
                    .detail(why.clone()),
                );
            }
        }
    }
    for (k, r) in f.string_stability.iter().enumerate() {
        let rule = format!("string_stability[{}]", k + 1);
        let sel = selection(env, &rule, &r.followers, n)?;
        let peaks: Vec<Option<(f64, f64)>> = sel
            .iter()
            .map(|&i| {
                let s = &trace.followers[i as usize - 1];
                peak_abs(&s.time_s, &s.spacing_error_m, r.window_s)
            })
            .collect();
        for p in 1..sel.len() {
            let limit = peaks[p - 1].map_or(f64::NAN, |(x, _)| {
                (1.0 + r.tolerance_ratio) * x + r.tolerance_m
            });
            let (worst, at) = peaks[p].unzip();
            out.push(
                Outcome::new(
                    &rule,
                    "peak |e| m",
                    Some(sel[p]),
                    r.window_s,
                    Sense::AtMost,
                    limit,
                )
                .with(if limit.is_nan() { None } else { worst }, at)
                .detail(format!(
                    "vs follower {}: peak {}",
                    sel[p - 1],
                    peaks[p - 1].map_or("-".to_string(), |(x, _)| format!("{x:.4} m"))
                )),
            );
        }
    }

    Ok(Report {
        envelope: env.path.clone(),
        run_dir: run_dir.to_path_buf(),
        scenario: summary.scenario.clone(),
        backend: summary.backend.clone(),
        notes,
        outcomes: out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{VehicleRef, WorldEvent};

    #[test]
    fn peaks_and_minima_respect_closed_windows() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let x = [5.0, -2.0, 1.0, -4.0];
        assert_eq!(peak_abs(&t, &x, None), Some((5.0, 0.0)));
        assert_eq!(peak_abs(&t, &x, Some([1.0, 2.0])), Some((2.0, 1.0)));
        assert_eq!(peak_abs(&t, &x, Some([1.5, 1.6])), None);
        assert_eq!(min_of(&t, &x, Some([1.0, 3.0])), Some((-4.0, 3.0)));
    }

    #[test]
    fn a_nan_sample_is_the_worst() {
        let t = [0.0, 1.0, 2.0];
        let x = [1.0, f64::NAN, 3.0];
        assert!(peak_abs(&t, &x, None).unwrap().0.is_nan());
        assert!(min_of(&t, &x, None).unwrap().0.is_nan());
    }

    #[test]
    fn a_collision_names_its_follower_and_time() {
        let e = EventRecord {
            step: 2611,
            time_s: 2.611,
            event: WorldEvent::Collision {
                collider: VehicleRef::Platoon(6),
                victim: VehicleRef::Platoon(5),
            },
        };
        let mut out = Vec::new();
        no_events(&mut out, "safety.no_collision", "collisions", &[e]);
        assert_eq!((out[0].follower, out[0].at_time_s), (Some(6), Some(2.611)));
        assert!(!out[0].held);
    }
}
