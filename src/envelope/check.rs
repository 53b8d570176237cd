//! Evaluates an envelope against a run's figures (streamed from its trace) and summary, and checks
//! before a run that an envelope fits it. Pure: no I/O, no clock.

use std::path::Path;

use super::file::{Envelope, PerFollower};
use super::report::{Outcome, Report, Sense};
use crate::error::InputError;
use crate::record::figures::{Figures, Window, EDGE_S};
use crate::record::Summary;
use crate::world::EventRecord;

/// ESO triggers and samples of follower `i` on the window; None when its law has no event-triggered ESO.
pub(crate) fn triggers_in(fig: &Figures, i: u32, w: Window) -> Option<(u64, u64)> {
    let on = fig.on(i, w);
    fig.followers[i as usize - 1]
        .has_eso
        .then_some((on.triggers, on.samples))
}

/// Every window the envelope's rules name, for `Figures::new`.
pub fn windows(env: &Envelope) -> Vec<Window> {
    let f = &env.file;
    f.spacing_error
        .iter()
        .map(|r| r.window_s)
        .chain(f.gap.iter().map(|r| r.window_s))
        .chain(f.control_effort.iter().map(|r| r.window_s))
        .chain(f.triggers.iter().map(|r| r.window_s))
        .chain(f.string_stability.iter().map(|r| r.window_s))
        .collect()
}

/// A rule as `fit` sees it: its name, followers, window and per-follower bounds by key.
type RuleShape<'a> = (
    String,
    &'a Option<Vec<u32>>,
    Window,
    Vec<(&'static str, &'a PerFollower)>,
);

/// Checks, before a run, that the envelope fits a run of `n` followers over [0, `duration_s`]:
/// its platoon size, the followers its rules name, the lengths of per-follower arrays, and
/// windows that overlap the run.
pub fn fit(env: &Envelope, n: usize, duration_s: f64) -> Result<(), InputError> {
    let f = &env.file;
    if let Some(want) = f.envelope.followers.filter(|&w| w != n) {
        return Err(InputError::new(
            &env.path,
            "envelope.followers",
            format!("is {want}, but the run has {n} followers"),
        ));
    }
    let mut rules: Vec<RuleShape> = Vec::new();
    for (k, r) in f.spacing_error.iter().enumerate() {
        let bounds = vec![("max_abs_m", &r.max_abs_m)];
        rules.push((
            format!("spacing_error[{}]", k + 1),
            &r.followers,
            r.window_s,
            bounds,
        ));
    }
    for (k, r) in f.gap.iter().enumerate() {
        let bounds = vec![("min_m", &r.min_m)];
        rules.push((format!("gap[{}]", k + 1), &r.followers, r.window_s, bounds));
    }
    for (k, r) in f.control_effort.iter().enumerate() {
        let bounds = vec![("max_abs_force_n", &r.max_abs_force_n)];
        rules.push((
            format!("control_effort[{}]", k + 1),
            &r.followers,
            r.window_s,
            bounds,
        ));
    }
    for (k, r) in f.triggers.iter().enumerate() {
        let bounds = [
            ("max_count", &r.max_count),
            ("min_saved_share", &r.min_saved_share),
        ]
        .into_iter()
        .filter_map(|(name, b)| b.as_ref().map(|b| (name, b)))
        .collect();
        rules.push((
            format!("triggers[{}]", k + 1),
            &r.followers,
            r.window_s,
            bounds,
        ));
    }
    for (k, r) in f.string_stability.iter().enumerate() {
        rules.push((
            format!("string_stability[{}]", k + 1),
            &r.followers,
            r.window_s,
            vec![],
        ));
    }
    for (rule, followers, window, bounds) in rules {
        let sel = selection(env, &rule, followers, n)?;
        for (name, b) in bounds {
            fits(
                env,
                &format!("{rule}.{name}"),
                b,
                sel.len(),
                followers.is_some(),
            )?;
        }
        if let Some(w) = window.filter(|w| w[0] > duration_s + EDGE_S || w[1] < -EDGE_S) {
            return Err(InputError::new(
                &env.path,
                format!("{rule}.window_s"),
                format!(
                    "[{}, {}] s lies outside the run, which lasts {duration_s} s",
                    w[0], w[1]
                ),
            ));
        }
    }
    Ok(())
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

/// Checks a run (its figures on `windows(env)`, read from its trace, and its summary) against the
/// envelope, which must `fit` the run.
pub fn evaluate(
    env: &Envelope,
    fig: &Figures,
    summary: &Summary,
    run_dir: &Path,
) -> Result<Report, InputError> {
    let n = fig.followers.len();
    // Windows are not checked against the run here: one the run did not reach is a violation.
    fit(env, n, f64::INFINITY)?;
    let f = &env.file;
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
    if summary.trace_every > 1 {
        notes.push(format!(
            "trace.csv holds every {}th step and the last (trace_every = {}): the trace figures checked here are over those steps only; summary.json's are over every step",
            summary.trace_every, summary.trace_every
        ));
    }
    let mut out = Vec::new();
    // A failed run fails its check whatever the envelope asks.
    if let Some(why) = &summary.failure {
        out.push(
            Outcome::new("run.failure", "run failed", None, None, Sense::AtMost, 0.0)
                .with(Some(1.0), None)
                .detail(why.clone()),
        );
    }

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
        for (j, &i) in sel.iter().enumerate() {
            let (worst, at) = fig.on(i, r.window_s).peak_abs_error_m.unzip();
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
        for (j, &i) in sel.iter().enumerate() {
            let (worst, at) = fig.on(i, r.window_s).min_gap_m.unzip();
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
        for (j, &i) in sel.iter().enumerate() {
            let (worst, at) = fig.on(i, r.window_s).peak_abs_force_n.unzip();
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
        for (j, &i) in sel.iter().enumerate() {
            let measured = triggers_in(fig, i, r.window_s);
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
            .map(|&i| fig.on(i, r.window_s).peak_abs_error_m)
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
