//! The end of every run command: the envelope table, the end-of-run envelope check and the exit code.

use std::path::Path;

use anyhow::Context;

use super::RunArgs;
use crate::envelope::{self, Envelope};
use crate::record::fleet::{FleetSummary, PlatoonLine};
use crate::record::summary::RealTime;
use crate::record::Summary;
use crate::runner::RunResult;
use crate::scenario::{Fleet, Scenario};

/// Prints the run's table and, unless `--no-check`, its report against `envelope` (found and
/// fitted before the run); 0 when both held, else 1.
pub fn finish(
    args: &RunArgs,
    scenario: &Scenario,
    envelope: Option<&Envelope>,
    out_dir: &Path,
    result: &RunResult,
) -> anyhow::Result<i32> {
    let summary = &result.summary;
    print!("{}", summary.table());
    if let Some(rt) = &summary.real_time {
        println!("{}", real_time_line(rt));
    }
    if let Some(w) = &summary.lock_step {
        println!("{}", lock_step_line(w));
    }
    let mut code = if summary.ok { 0 } else { 1 };
    if !args.no_check {
        match envelope {
            Some(env) => {
                let report = envelope::check_after_run(env, summary, &result.figures, out_dir)?;
                print!("{}", report.table());
                if !report.passed() {
                    code = 1;
                }
            }
            None => println!("no envelope file next to {}", scenario.path.display()),
        }
    }
    println!("wrote {}", out_dir.display());
    Ok(code)
}

/// The end of a fleet's run: each platoon checked against `envelope` in its folder, the fleet's
/// summary.json and table; 0 when every platoon held, else 1. A platoon whose run failed fails
/// the command, after the summaries are written.
pub fn finish_fleet(
    args: &RunArgs,
    fleet: &Fleet,
    envelope: Option<&Envelope>,
    out_dir: &Path,
    results: Vec<RunResult>,
    joined: anyhow::Result<Vec<()>>,
) -> anyhow::Result<i32> {
    let mut lines = Vec::with_capacity(results.len());
    for (s, r) in fleet.platoons.iter().zip(&results) {
        let name = s.platoon.as_deref().unwrap_or(&s.name);
        let held = match (envelope, args.no_check, &r.error) {
            (Some(env), false, None) => {
                let dir = crate::runner::platoon_dir(out_dir, s);
                let report = envelope::check_after_run(env, &r.summary, &r.figures, &dir)?;
                if !report.passed() {
                    println!("platoon {name}:");
                    print!("{}", report.table());
                }
                Some(report.passed())
            }
            _ => None,
        };
        lines.push(PlatoonLine::new(name, &r.summary, held));
    }
    let summaries: Vec<&Summary> = results.iter().map(|r| &r.summary).collect();
    let fleet_summary = FleetSummary::new(&fleet.name, &summaries, lines);
    let path = out_dir.join("summary.json");
    let text = serde_json::to_string_pretty(&fleet_summary)?;
    std::fs::write(&path, text + "\n").with_context(|| format!("writing {}", path.display()))?;
    print!("{}", fleet_summary.table());
    if let Some(rt) = &fleet_summary.real_time {
        println!("{}", real_time_line(rt));
    }
    if envelope.is_none() && !args.no_check {
        println!("no envelope file next to {}", fleet.path.display());
    }
    println!("wrote {}", out_dir.display());
    // The runner's error names the platoon it came from.
    if let Some(e) = results.into_iter().find_map(|r| r.error) {
        return Err(e);
    }
    joined?;
    Ok(if fleet_summary.ok { 0 } else { 1 })
}

/// Where the Zenoh bridge's lock-step loop spent its time.
pub fn lock_step_line(w: &crate::transport::LockStepWaits) -> String {
    format!(
        "lock step: {:.3} s waiting for controllers, {:.3} s serving observers ({:.3} s of it CPU); blocked in {} of {} observer sections ({:.3} ms)",
        w.waiting_for_controllers_s,
        w.observer_work_s,
        w.observer_cpu_s,
        w.observer_blocked_sections,
        w.observer_sections,
        w.observer_blocked_s * 1e3
    )
}

/// How a `--real-time` run kept to the wall clock.
pub fn real_time_line(rt: &RealTime) -> String {
    format!(
        "real time: {} overruns (steps longer than the {} ms period), longest step {:.3} ms, furthest behind the wall clock {:.3} ms",
        rt.overruns,
        rt.control_period_s * 1e3,
        rt.worst_step_ms,
        rt.worst_lag_ms
    )
}
