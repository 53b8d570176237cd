//! `platoon check` and `platoon envelope record`: envelopes against run directories.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, Subcommand, ValueEnum};

use crate::envelope::{self, Envelope, Margin, Provenance, RunRecord};
use crate::error::InputError;
use crate::record::figures::Figures;

/// How `platoon check` prints its report.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// The violations as a table, then a verdict line
    Text,
    /// The whole report as JSON on stdout
    Json,
}

/// `platoon check <run-dir>`.
#[derive(Args, Debug, Clone)]
pub struct CheckArgs {
    /// Run directory (holding trace.csv or trace.parquet, and summary.json)
    pub run_dir: PathBuf,
    /// Envelope file [default: the run dir's envelope.toml, else the envelope next to the
    /// scenario of the same name under ./sumo_scenarios/]
    #[arg(long)]
    pub envelope: Option<PathBuf>,
    /// Output format
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Also write the report as JUnit XML to this file
    #[arg(long)]
    pub junit: Option<PathBuf>,
    /// List every check in the table, not only the violations
    #[arg(long)]
    pub all: bool,
    /// Scenario file the run was made from: the run is refused unless summary.json's
    /// scenario_fingerprint matches it (under the run's comparison law)
    #[arg(long)]
    pub scenario: Option<PathBuf>,
}

/// `platoon envelope ...`.
#[derive(Subcommand, Debug, Clone)]
pub enum EnvelopeCommand {
    /// Write a new envelope from a run: every measured figure plus a margin
    Record(RecordArgs),
}

/// `platoon envelope record <run-dir>`.
#[derive(Args, Debug, Clone)]
pub struct RecordArgs {
    /// Run directory (holding trace.csv or trace.parquet, and summary.json) of a complete run
    pub run_dir: PathBuf,
    /// Relative margin: bound = measured + max(margin * |measured|, floor)
    #[arg(long, default_value_t = 0.2)]
    pub margin: f64,
    /// Least slack on spacing errors, gaps and string-stability tolerances, m
    #[arg(long, default_value_t = 0.001)]
    pub floor_m: f64,
    /// Least slack on |u|, N
    #[arg(long, default_value_t = 10.0)]
    pub floor_force_n: f64,
    /// Least slack on trigger counts
    #[arg(long, default_value_t = 10.0)]
    pub floor_count: f64,
    /// A time window to bound, "FROM,TO" in s (repeatable) [default: the scenario's windows from summary.json]
    #[arg(long = "window", value_parser = parse_window)]
    pub windows: Vec<[f64; 2]>,
    /// Write the envelope here instead of stdout
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn parse_window(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [a, b] = parts[..] else {
        return Err(format!("expected FROM,TO in seconds, got {s:?}"));
    };
    let (a, b): (f64, f64) = (
        a.parse().map_err(|_| format!("{a:?} is not a number"))?,
        b.parse().map_err(|_| format!("{b:?} is not a number"))?,
    );
    if !(a.is_finite() && b.is_finite() && a <= b) {
        return Err(format!("window [{a}, {b}] must be finite with FROM <= TO"));
    }
    Ok([a, b])
}

/// The scenario file named `name` under ./sumo_scenarios/*/, if there is one.
pub(crate) fn scenario_by_name(name: &str) -> Option<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir("sumo_scenarios")
        .ok()?
        .flatten()
        .map(|d| d.path())
        .collect();
    dirs.sort();
    for d in dirs {
        let Ok(files) = std::fs::read_dir(&d) else {
            continue;
        };
        let mut files: Vec<PathBuf> = files.flatten().map(|f| f.path()).collect();
        files.sort();
        for p in files {
            let file = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            if !file.ends_with(".toml") || file.ends_with(".envelope.toml") {
                continue;
            }
            let named = std::fs::read_to_string(&p)
                .ok()
                .and_then(|t| toml::from_str::<toml::Table>(&t).ok())
                .and_then(|t| t.get("name").and_then(|n| n.as_str()).map(String::from));
            if named.as_deref() == Some(name) {
                return Some(p);
            }
        }
    }
    None
}

/// Finds the envelope for a run directory without --envelope.
fn locate(run_dir: &Path) -> Result<PathBuf, InputError> {
    let copy = run_dir.join(envelope::RUN_DIR_ENVELOPE);
    if copy.is_file() {
        return Ok(copy);
    }
    let run = RunRecord::load(run_dir)?;
    scenario_by_name(&run.summary.scenario)
        .and_then(|p| {
            let law = run.summary.law.as_deref();
            envelope::find_envelope(&p, law, Some(&run.summary.backend))
        })
        .ok_or_else(|| {
            InputError::new(
                run_dir,
                "--envelope",
                format!(
                    "no envelope found: {} does not exist and no scenario named {:?} with an envelope is under ./sumo_scenarios; pass --envelope FILE",
                    copy.display(),
                    run.summary.scenario
                ),
            )
        })
}

fn write_file(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// With --scenario, checks that the run was made from it.
fn made_from(args: &CheckArgs) -> Result<(), InputError> {
    let Some(path) = &args.scenario else {
        return Ok(());
    };
    let run = RunRecord::load(&args.run_dir)?;
    let scenario = crate::scenario::Scenario::load(path)?;
    let scenario = match &run.summary.law {
        Some(law) => scenario.with_comparison_law(law)?,
        None => scenario,
    };
    run.made_from(&scenario)
}

/// `platoon check`: exit 0 when the run holds its envelope, 1 when it violates it, 2 for bad input.
pub fn check(args: &CheckArgs) -> anyhow::Result<i32> {
    let result = made_from(args)
        .and_then(|()| {
            args.envelope
                .clone()
                .map_or_else(|| locate(&args.run_dir), Ok)
        })
        .and_then(|path| Envelope::load(&path))
        .and_then(|env| envelope::check_run(&env, &args.run_dir));
    let report = match result {
        Ok(r) => r,
        Err(e) => {
            if let Some(j) = &args.junit {
                write_file(
                    j,
                    &envelope::report::junit_error(
                        &format!("envelope check of {}", args.run_dir.display()),
                        &e.to_string(),
                    ),
                )?;
            }
            if args.format == Format::Json {
                let err = serde_json::json!({
                    "passed": false,
                    "error": { "file": e.file, "key": e.key, "reason": e.reason },
                });
                println!("{}", serde_json::to_string_pretty(&err)?);
            }
            return Err(e.into());
        }
    };
    if let Some(j) = &args.junit {
        write_file(j, &report.junit())?;
    }
    match args.format {
        Format::Text => print!("{}", report.table_with(args.all)),
        Format::Json => println!("{}", report.json()),
    }
    Ok(if report.passed() { 0 } else { 1 })
}

/// Days since 1970-01-01 to (year, month, day), proleptic Gregorian (H. Hinnant's algorithm).
fn civil(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64);
    let (y, m, d) = civil(secs.div_euclid(86_400));
    let s = secs.rem_euclid(86_400);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        s / 3600,
        s / 60 % 60,
        s % 60
    )
}

/// The run in `dir`, or each platoon's run of the fleet run in `dir` (its summary.json lists them).
fn fleet_runs(dir: &Path) -> Result<Vec<RunRecord>, InputError> {
    let path = dir.join("summary.json");
    let listed: Option<Vec<String>> = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| {
            let lines = v.get("per_platoon")?.as_array()?.clone();
            lines
                .iter()
                .map(|l| l.get("platoon")?.as_str().map(String::from))
                .collect()
        });
    match listed {
        Some(names) if names.is_empty() => {
            Err(InputError::new(&path, "per_platoon", "lists no platoon"))
        }
        Some(names) => names
            .iter()
            .map(|p| RunRecord::load(&dir.join(p)))
            .collect(),
        None => Ok(vec![RunRecord::load(dir)?]),
    }
}

/// The summary an envelope is recorded from: the run's, or for a fleet's platoons, the first's
/// under the fleet's name, held only where every platoon held.
fn worst_summary(runs: &[RunRecord]) -> crate::record::Summary {
    let mut s = runs[0].summary.clone();
    if runs.len() == 1 {
        return s;
    }
    if let Some(fleet) = &s.fleet {
        s.scenario = fleet.clone();
    }
    for r in &runs[1..] {
        let o = &r.summary;
        s.completed &= o.completed;
        s.delta_held &= o.delta_held;
        s.eps_held_on_settle_window &= o.eps_held_on_settle_window;
        s.collisions.extend(o.collisions.iter().cloned());
        s.teleports.extend(o.teleports.iter().cloned());
        s.late_commands = s.late_commands.max(o.late_commands);
        s.rejected_messages = s.rejected_messages.max(o.rejected_messages);
        s.steps_recorded = s.steps_recorded.min(o.world_steps_recorded());
    }
    s
}

/// Every window has samples of the run: an envelope bounds what was measured. A fleet's
/// platoon that departed later runs shorter, on its own clock.
fn covers(
    run: &RunRecord,
    fig: &Figures,
    windows: &[[f64; 2]],
    settle: [f64; 2],
) -> Result<(), InputError> {
    for w in windows {
        let sampled = (1..=fig.followers.len() as u32).any(|i| fig.on(i, Some(*w)).samples > 0);
        if !sampled {
            let s = &run.summary;
            let departed = s
                .departure
                .map(|d| format!(", from its departure at {} s", d.time_s))
                .unwrap_or_default();
            let (key, fix) = if *w == settle {
                (
                    "objectives.settle_window_s",
                    "give the first platoon a settle window",
                )
            } else {
                ("--window", "give windows (--window FROM,TO)")
            };
            return Err(InputError::new(
                &run.dir,
                key,
                format!(
                    "[{}, {}] s has no sample of {}: it recorded {} steps{departed}; a fleet's envelope bounds every platoon on its own clock, so {fix} that every platoon covers",
                    w[0], w[1], s.scenario, s.steps_recorded
                ),
            ));
        }
    }
    Ok(())
}

/// `platoon envelope record`: writes an envelope from a complete run.
pub fn envelope(cmd: &EnvelopeCommand) -> anyhow::Result<i32> {
    let EnvelopeCommand::Record(args) = cmd;
    check_margins(args)?;
    if let Some(out) = &args.out {
        super::out::check_file(out, "--out")?;
    }
    let runs = fleet_runs(&args.run_dir)?;
    let windows = record_windows(args, &runs[0]);
    let fig = worst_figures(&runs, &windows)?;
    let summary = worst_summary(&runs);
    let text = envelope::record(
        &fig,
        &summary,
        &windows,
        &Margin {
            relative: args.margin,
            floor_m: args.floor_m,
            floor_force_n: args.floor_force_n,
            floor_count: args.floor_count,
        },
        &Provenance {
            command: super::command_line(),
            date: utc_now(),
            run_dir: args.run_dir.display().to_string(),
            scenario_file: scenario_by_name(&summary.scenario).map(|p| p.display().to_string()),
        },
    )
    .map_err(|reason| InputError::new(&args.run_dir, "(run)", reason))?;
    let checks = holds_for_its_runs(args, &runs, &text)?;
    match &args.out {
        Some(path) => {
            write_file(path, &text)?;
            eprintln!(
                "wrote {} ({checks} checks, all held by {}{})",
                path.display(),
                args.run_dir.display(),
                if runs.len() > 1 {
                    format!("'s {} platoons", runs.len())
                } else {
                    String::new()
                }
            );
        }
        None => print!("{text}"),
    }
    Ok(0)
}

/// The margins and floors are finite and non-negative.
fn check_margins(args: &RecordArgs) -> Result<(), InputError> {
    for (name, x) in [
        ("--margin", args.margin),
        ("--floor-m", args.floor_m),
        ("--floor-force-n", args.floor_force_n),
        ("--floor-count", args.floor_count),
    ] {
        if !x.is_finite() || x < 0.0 {
            return Err(InputError::new(
                Path::new("(command line)"),
                name,
                format!("must be a finite non-negative number, got {x}"),
            ));
        }
    }
    Ok(())
}

/// The windows to bound: `--window`s, or the run's objective windows and its settle window.
fn record_windows(args: &RecordArgs, run: &RunRecord) -> Vec<[f64; 2]> {
    if !args.windows.is_empty() {
        return args.windows.clone();
    }
    let mut w: Vec<[f64; 2]> = run
        .summary
        .overall
        .windows
        .iter()
        .map(|w| [w.from_s, w.to_s])
        .collect();
    if !w.contains(&run.summary.settle_window_s) {
        w.push(run.summary.settle_window_s);
    }
    w
}

/// The worst figures of every platoon's run on `windows` and the settle window, which each must
/// cover (its eps rule is written too).
fn worst_figures(runs: &[RunRecord], windows: &[[f64; 2]]) -> anyhow::Result<Figures> {
    let run = &runs[0];
    let settle = run.summary.settle_window_s;
    let mut bounded = windows.to_vec();
    if !bounded.contains(&settle) {
        bounded.push(settle);
    }
    let asked: Vec<_> = bounded.iter().map(|w| Some(*w)).collect();
    let (_, mut fig) = run.read(&asked, None)?;
    covers(run, &fig, &bounded, settle)?;
    for other in &runs[1..] {
        let (_, more) = other.read(&asked, None)?;
        covers(other, &more, &bounded, settle)?;
        fig.worst_with(&more)
            .map_err(|reason| InputError::new(&other.dir, "(run)", reason))?;
    }
    Ok(fig)
}

/// What we write must read back and hold for the runs it came from; the number of checks.
fn holds_for_its_runs(args: &RecordArgs, runs: &[RunRecord], text: &str) -> anyhow::Result<usize> {
    let origin = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("(recorded envelope)"));
    let env = Envelope::parse(&origin, text).map_err(|e| {
        anyhow::anyhow!("internal error: the recorded envelope does not parse: {e}")
    })?;
    let mut checks = 0;
    for run in runs {
        let report = envelope::check_run(&env, &run.dir)?;
        anyhow::ensure!(
            report.passed(),
            "internal error: {} does not hold its own recorded envelope:\n{}",
            run.dir.display(),
            report.table()
        );
        checks += report.outcomes.len();
    }
    Ok(checks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates() {
        assert_eq!(civil(0), (1970, 1, 1));
        assert_eq!(civil(19_723), (2024, 1, 1));
        assert_eq!(civil(19_782), (2024, 2, 29));
    }

    #[test]
    fn windows_parse() {
        assert_eq!(parse_window("4, 6"), Ok([4.0, 6.0]));
        assert!(parse_window("6,4").is_err());
        assert!(parse_window("1").is_err());
    }
}
