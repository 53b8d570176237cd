//! Evaluates an envelope against a run's figures and summary, and checks before a run that an
//! envelope fits it. Pure: no I/O, no clock. A NaN or a window without samples fails its bound.

use std::path::Path;

use super::file::Envelope;
use super::report::{Outcome, Report, Sense};
use super::rule::{Limit, Rule};
use crate::error::InputError;
use crate::record::figures::{Figures, Window, EDGE_S};
use crate::record::Summary;
use crate::world::EventRecord;

/// Every window the envelope's rules name, for `Figures::new`.
pub fn windows(env: &Envelope) -> Vec<Window> {
    env.rules.iter().map(|r| r.window_s).collect()
}

/// Checks, before a run, that the envelope fits a run of `n` followers over [0, `duration_s`]:
/// its platoon size, the followers its rules name, the lengths of per-follower arrays, and
/// windows that overlap the run.
pub fn fit(env: &Envelope, n: usize, duration_s: f64) -> Result<(), InputError> {
    if let Some(want) = env.header.followers.filter(|&w| w != n) {
        return Err(InputError::new(
            &env.path,
            "envelope.followers",
            format!("is {want}, but the run has {n} followers"),
        ));
    }
    env.sized(Some(n), "the run")?;
    for r in &env.rules {
        if let Some(w) = r
            .window_s
            .filter(|w| w[0] > duration_s + EDGE_S || w[1] < -EDGE_S)
        {
            let reason = format!(
                "[{}, {}] s lies outside the run, which lasts {duration_s} s",
                w[0], w[1]
            );
            return Err(InputError::new(
                &env.path,
                format!("{}.window_s", r.name),
                reason,
            ));
        }
    }
    Ok(())
}

/// Refuses an envelope whose `scenario_fingerprint` is not the run's.
fn same_run(env: &Envelope, summary: &Summary, run_dir: &Path) -> Result<(), InputError> {
    let Some(want) = &env.header.scenario_fingerprint else {
        return Ok(());
    };
    let got = &summary.scenario_fingerprint;
    if want == got {
        return Ok(());
    }
    Err(InputError::new(
        &env.path,
        "envelope.scenario_fingerprint",
        format!(
            "is {want}, but {} has {got}: this copy was made for another run than the one in the folder; pass the scenario's envelope with --envelope",
            run_dir.join("summary.json").display()
        ),
    ))
}

/// A run-level count against its bound.
fn run_count(rule: &str, what: &str, sense: Sense, limit: f64, value: f64) -> Outcome {
    Outcome::new(rule, what, None, None, sense, Some(limit)).with(Some(value), None)
}

fn no_events(out: &mut Vec<Outcome>, rule: &str, what: &str, events: &[EventRecord]) {
    if events.is_empty() {
        out.push(run_count(rule, what, Sense::AtMost, 0.0, 0.0));
    }
    for e in events {
        out.push(
            Outcome::new(
                rule,
                what,
                e.event.follower(),
                None,
                Sense::AtMost,
                Some(0.0),
            )
            .with(Some(1.0), Some(e.time_s))
            .detail(e.event.to_string()),
        );
    }
}

/// The run-level outcomes: a failed run, then the `[safety]` conditions.
fn safety(env: &Envelope, summary: &Summary) -> Vec<Outcome> {
    let mut out = Vec::new();
    // A failed run fails its check whatever the envelope asks.
    if let Some(why) = &summary.failure {
        let failed = run_count("run.failure", "run failed", Sense::AtMost, 0.0, 1.0);
        out.push(failed.detail(why.clone()));
    }
    let s = &env.safety;
    if s.require_complete {
        let planned = summary.steps_planned as f64;
        let recorded = summary.steps_recorded as f64;
        let why = if summary.interrupted {
            "the run was interrupted".to_string()
        } else if !summary.completed {
            let last = summary.other_events.last();
            last.map(|e| e.to_string()).unwrap_or_default()
        } else {
            String::new()
        };
        let rule = "safety.require_complete";
        out.push(run_count(rule, "steps recorded", Sense::AtLeast, planned, recorded).detail(why));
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
    if s.manoeuvres_complete {
        let done = summary.manoeuvres.iter().filter(|m| m.completed).count();
        let why: Vec<String> = summary
            .manoeuvres
            .iter()
            .filter_map(|m| {
                let f = m.failure.as_ref()?;
                Some(format!("manoeuvres[{}] ({}): {f}", m.index, m.kind))
            })
            .collect();
        let rule = "safety.manoeuvres_complete";
        let n = summary.manoeuvres.len() as f64;
        out.push(
            run_count(rule, "manoeuvres completed", Sense::AtLeast, n, done as f64)
                .detail(why.join("; ")),
        );
    }
    for (rule, what, limit, value) in [
        (
            "safety.max_late_commands",
            "late commands",
            s.max_late_commands,
            summary.late_commands,
        ),
        (
            "safety.max_rejected_messages",
            "rejected messages",
            s.max_rejected_messages,
            summary.rejected_messages,
        ),
    ] {
        if let Some(m) = limit {
            out.push(run_count(rule, what, Sense::AtMost, m as f64, value as f64));
        }
    }
    out
}

/// One outcome per selected follower of `r` (string stability: per follower after the first).
fn outcomes(r: &Rule, fig: &Figures, out: &mut Vec<Outcome>) {
    let q = r.quantity;
    let sel = r.selection(fig.followers.len());
    let read: Vec<_> = sel.iter().map(|&i| (q.read)(fig, i, r.window_s)).collect();
    for (j, &i) in sel.iter().enumerate() {
        let (limit, detail) = match &r.limit {
            Limit::Fixed(b) => {
                let no_eso = q.needs_eso && !fig.followers[i as usize - 1].has_eso;
                let why = if no_eso {
                    "this follower's law has no event-triggered ESO"
                } else {
                    ""
                };
                (Some(b.get(j)), why.to_string())
            }
            Limit::Preceding { .. } if j == 0 => continue,
            Limit::Preceding {
                tolerance_m,
                tolerance_ratio,
            } => {
                // No finite peak before: no bound to hold, which fails.
                let before = read[j - 1].map(|(x, _)| x).filter(|x| x.is_finite());
                let limit = before.map(|x| (1.0 + tolerance_ratio) * x + tolerance_m);
                let peak = before.map_or("no finite peak, so no bound".to_string(), |x| {
                    format!("peak {x:.4} m")
                });
                (limit, format!("vs follower {}: {peak}", sel[j - 1]))
            }
        };
        let (worst, at) = read[j].unzip();
        out.push(
            Outcome::new(&r.name, q.label, Some(i), r.window_s, q.sense, limit)
                .with(worst, at.flatten())
                .detail(detail),
        );
    }
}

/// Checks a run (its figures, which hold `windows(env)`, and its summary) against the
/// envelope, which must `fit` the run.
pub fn evaluate(
    env: &Envelope,
    fig: &Figures,
    summary: &Summary,
    run_dir: &Path,
) -> Result<Report, InputError> {
    // Windows are not checked against the run here: one the run did not reach is a violation.
    fit(env, fig.followers.len(), f64::INFINITY)?;
    same_run(env, summary, run_dir)?;
    let h = &env.header;
    let mut notes = Vec::new();
    let fleet = summary.fleet.as_ref();
    if let Some(s) = h
        .scenario
        .as_ref()
        .filter(|s| **s != summary.scenario && Some(*s) != fleet)
    {
        notes.push(format!(
            "the envelope was recorded for scenario {s:?}, the run is {:?}",
            summary.scenario
        ));
    }
    if let Some(b) = h.backend.as_ref().filter(|b| **b != summary.backend) {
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
    let mut out = safety(env, summary);
    for r in &env.rules {
        outcomes(r, fig, &mut out);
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
    use crate::record::trace::TraceRow;
    use crate::world::{VehicleRef, WorldEvent};

    #[test]
    fn a_collision_names_its_follower_and_time() {
        let e = EventRecord {
            step: 2611,
            time_s: 2.611,
            event: WorldEvent::Collision {
                collider: VehicleRef::Platoon(6),
                victim: VehicleRef::Platoon(5),
                avoidable_by_ideal_brake: None,
            },
        };
        let mut out = Vec::new();
        no_events(&mut out, "safety.no_collision", "collisions", &[e]);
        assert_eq!((out[0].follower, out[0].at_time_s), (Some(6), Some(2.611)));
        assert!(!out[0].held);
    }

    /// Two followers over 0..=2 s with |e| = 0.05 m, gap 5 m and |u| = 1 N; follower 2 has
    /// `x` for all three at t = 1 s.
    fn figures(x: f64) -> Figures {
        let mut fig = Figures::new(2, &[None], 0.0);
        for step in 0..=2u64 {
            let row = |vehicle, v: f64, gap: f64| TraceRow {
                step,
                time_s: step as f64,
                vehicle,
                present: true,
                gap_m: Some(gap),
                spacing_error_m: Some(v),
                constant_spacing_error_m: Some(v),
                force_n: Some(v * 20.0),
                desired_accel_mps2: Some(0.0),
                q_hat_mps3: Some(0.0),
                triggered: Some(false),
                ..TraceRow::BLANK
            };
            fig.push(&row(0, 0.0, 0.0));
            fig.push(&row(1, 0.05, 5.0));
            let odd = step == 1;
            fig.push(&row(
                2,
                if odd { x } else { 0.05 },
                if odd { 100.0 * x } else { 5.0 },
            ));
        }
        fig
    }

    fn held(envelope: &str, x: f64) -> Vec<(String, bool)> {
        let env = Envelope::parse(Path::new("t.envelope.toml"), envelope).unwrap();
        let mut out = Vec::new();
        for r in &env.rules {
            outcomes(r, &figures(x), &mut out);
        }
        out.into_iter().map(|o| (o.rule, o.held)).collect()
    }

    #[test]
    fn a_nan_follower_fails_every_kind_of_rule() {
        let env = "[[spacing_error]]\nmax_abs_m = 1.0\n[[gap]]\nmin_m = 1.0\n\
                   [[control_effort]]\nmax_abs_force_n = 100.0\n\
                   [[string_stability]]\ntolerance_m = 1.0\n";
        let ok = held(env, 0.06);
        assert!(ok.iter().all(|(_, h)| *h), "{ok:?}");
        let nan = held(env, f64::NAN);
        let failed: Vec<&str> = nan
            .iter()
            .filter(|(_, h)| !h)
            .map(|(r, _)| r.as_str())
            .collect();
        assert_eq!(
            failed,
            [
                "spacing_error[1]",
                "gap[1]",
                "control_effort[1]",
                "string_stability[1]"
            ]
        );
    }
}
