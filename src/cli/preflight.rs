//! Checks made before a run writes anything: that --out is usable, that its trace fits (the size limit and the free
//! space of the output filesystem), and that the scenario's envelope fits the run.

use std::path::Path;

use super::RunArgs;
use crate::envelope::{self, Envelope};
use crate::record::trace::MAX_ROW_BYTES;
use crate::record::TraceFormat;
use crate::scenario::Fleet;
use crate::InputError;

/// The default of --max-trace-gb.
pub const DEFAULT_MAX_TRACE_GB: f64 = 20.0;

/// An upper bound on the trace files' bytes: per platoon and file a header, and followers+1
/// rows of at most MAX_ROW_BYTES for step 0, every `every`-th step and the last (a fleet's
/// platoons share their steps), for each of `files` trace files.
pub fn trace_bytes_bound(fleet: &Fleet, every: u64, files: u64) -> u64 {
    let steps = fleet.first().steps / every.max(1) + 2;
    rows_per_step(fleet)
        .saturating_mul(steps)
        .saturating_mul(MAX_ROW_BYTES)
        .saturating_add(512 * fleet.platoons.len() as u64)
        .saturating_mul(files)
}

/// Trace rows a recorded step writes: each platoon's leader and followers.
fn rows_per_step(fleet: &Fleet) -> u64 {
    fleet.follower_count() as u64 + fleet.platoons.len() as u64
}

/// Free bytes on the filesystem that will hold `dir` (its nearest existing ancestor).
fn free_bytes(dir: &Path) -> Option<u64> {
    let abs = std::path::absolute(dir).ok()?;
    let existing = abs.ancestors().find(|p| p.exists())?;
    fs4::available_space(existing).ok()
}

/// Refuses a run whose traces could exceed --max-trace-gb or the free space under `out_dir`.
pub fn trace_fits(args: &RunArgs, fleet: &Fleet, out_dir: &Path) -> Result<(), InputError> {
    let every = args.trace_every;
    if !(args.max_trace_gb.is_finite() && args.max_trace_gb > 0.0) {
        return Err(InputError::new(
            Path::new("(command line)"),
            "--max-trace-gb",
            format!("must be a positive number of GB, got {}", args.max_trace_gb),
        ));
    }
    let files = args.trace_format.files();
    let bound = trace_bytes_bound(fleet, every, files);
    let limit = (args.max_trace_gb * 1e9) as u64;
    let free = free_bytes(out_dir);
    let (cap, what) = match free {
        Some(f) if f < limit => (
            f,
            format!("the {:.3} GB free under {}", gb(f), out_dir.display()),
        ),
        _ => (
            limit,
            format!("the limit of {} GB (--max-trace-gb)", args.max_trace_gb),
        ),
    };
    if bound <= cap {
        return Ok(());
    }
    let needed = least_every(fleet, cap, files);
    let hint = match needed {
        Some(k) => format!("record every K-th step with --trace-every {k} or more, "),
        None => String::new(),
    };
    let first = fleet.first();
    let names = match args.trace_format {
        TraceFormat::Csv => "trace.csv",
        TraceFormat::Parquet => "trace.parquet",
        TraceFormat::Both => "trace.csv and trace.parquet",
    };
    let names = match fleet.platoons.len() {
        1 => names.to_string(),
        n => format!("{names} over {n} platoons"),
    };
    Err(InputError::new(
        &fleet.path,
        "run.duration_s",
        format!(
            "{} s of {} steps with {} rows a step{} would write up to {:.3} GB of {names} ({MAX_ROW_BYTES} bytes a row at most), more than {what}: {hint}shorten the run, or raise --max-trace-gb",
            first.run.duration_s,
            first.steps + 1,
            rows_per_step(fleet),
            if every > 1 { format!(", every {every}th step recorded") } else { String::new() },
            gb(bound),
        ),
    ))
}

/// The least K for which `trace_bytes_bound(fleet, K, files)` fits in `cap`, if any does.
fn least_every(fleet: &Fleet, cap: u64, files: u64) -> Option<u64> {
    let per_step = rows_per_step(fleet) * MAX_ROW_BYTES;
    let cap_per_file = cap / files.max(1);
    let steps_cap = cap_per_file.saturating_sub(512 * fleet.platoons.len() as u64) / per_step;
    if steps_cap < 3 {
        return None;
    }
    let k = fleet.first().steps.div_ceil(steps_cap - 2).max(1);
    (k..k + 3).find(|&k| trace_bytes_bound(fleet, k, files) <= cap)
}

fn gb(bytes: u64) -> f64 {
    bytes as f64 / 1e9
}

/// The envelope the end-of-run check will use (None with --no-check or without one), refused
/// when it cannot fit the run.
/// A fleet's envelope sits next to the fleet file and bounds every platoon.
pub fn envelope_fits(
    args: &RunArgs,
    fleet: &Fleet,
    backend: &str,
) -> Result<Option<Envelope>, InputError> {
    if args.no_check {
        return Ok(None);
    }
    let law = fleet.first().law_name.as_deref();
    let Some(path) = envelope::find_envelope(&fleet.path, law, Some(backend)) else {
        return Ok(None);
    };
    let env = Envelope::load(&path)?;
    for s in &fleet.platoons {
        let (n, duration_s) = (s.follower_count(), s.run.duration_s);
        envelope::fit(&env, n, duration_s)?;
    }
    Ok(Some(env))
}

/// The flags a fleet refuses and both checks, before anything of the run is written; returns the envelope to check against.
pub fn check(args: &RunArgs, fleet: &Fleet, backend: &str) -> Result<Option<Envelope>, InputError> {
    fleet_flags(args, fleet)?;
    let out = out_dir(args, fleet);
    super::out::check_out(&out, "--out")?;
    trace_fits(args, fleet, &out)?;
    envelope_fits(args, fleet, backend)
}

/// Where a run writes: --out, or runs/<scenario or fleet name>[_<law>].
pub fn out_dir(args: &RunArgs, fleet: &Fleet) -> std::path::PathBuf {
    args.out.clone().unwrap_or_else(|| {
        let name = match &fleet.first().law_name {
            Some(law) => format!("{}_{law}", fleet.name),
            None => fleet.name.clone(),
        };
        std::path::Path::new("runs").join(name)
    })
}

/// What a fleet of several platoons cannot do yet: controllers in other processes, per-run
/// credentials (they cover one platoon's keys), and one key prefix for all.
pub fn fleet_flags(args: &RunArgs, fleet: &Fleet) -> Result<(), crate::InputError> {
    let refuse = |flag: &str, why: &str| {
        Err(crate::InputError::new(
            &args.scenario,
            flag,
            format!(
                "{why} (this file is a fleet of {} platoons)",
                fleet.platoons.len()
            ),
        ))
    };
    if !fleet.is_named() {
        return Ok(());
    }
    if args.external_controllers {
        return refuse(
            "--external-controllers",
            "a fleet's controllers run in this process",
        );
    }
    let z = &args.zenoh;
    let private = |e: &String| e.starts_with("unixsock-stream/");
    if !(z.insecure || z.zenoh_config.is_some() || z.listen.iter().all(private)) {
        return refuse(
            "--listen",
            "per-run credentials cover one platoon's keys: a fleet listens on a network endpoint with --zenoh-config (its access control covering every platoon) or --insecure",
        );
    }
    if args.zenoh.platoon.is_some() {
        return refuse(
            "--platoon",
            "each platoon of a fleet is keyed by its own name",
        );
    }
    Ok(())
}
