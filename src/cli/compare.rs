//! `platoon compare`: one or more scenarios under several `[comparison.laws]`, each (scenario,
//! law) run as its own child process of this binary (libsumo allows one simulation per process),
//! then each scenario's comparison table and figures and, with several scenarios, the table and
//! figure across them. Everything is validated before anything is written; the figures
//! themselves are computed in record/compare.rs and record/across.rs, never here.

use std::io::IsTerminal;
use std::num::NonZeroUsize;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Duration;

use anyhow::{anyhow, Context};
use indicatif::{ProgressBar, ProgressStyle};

use crate::core::law::sumo_cc::{CcModel, SumoCcSpec};
use crate::core::LawSpec;
use crate::envelope::RunRecord;
use crate::error::InputError;
use crate::record::across::{Across, AcrossRow};
use crate::record::compare::{self, EnvelopeCheck, LawRun, NamedRun, Table};
use crate::record::figures::{Figures, Window};
use crate::record::series::PlotSeries;
use crate::record::TraceFormat;
use crate::scenario::Scenario;
use crate::world::pure::PureWorld;

/// Flags of `platoon compare`.
#[derive(clap::Args, Debug, Clone)]
pub struct CompareArgs {
    /// Scenario files (TOML) with `[comparison.laws.<name>]` tables; with several, every law
    /// runs on each (same number of followers) and across.csv, across.md and
    /// across_max_error.png compare them
    #[arg(required = true, num_args = 1..)]
    pub scenarios: Vec<PathBuf>,
    /// The `[comparison.laws]` entries to compare, comma-separated, e.g. et_eso_dsc,acc,ploeg
    #[arg(long, value_delimiter = ',', required = true, num_args = 1..)]
    pub laws: Vec<String>,
    /// Where each law runs [default: sumo when the scenario has a [sumo] section, else pure]
    #[arg(long, value_enum)]
    pub backend: Option<Backend>,
    /// Output directory: one run directory per law, table.csv, table.md and the figures; with
    /// several scenarios, those under <out>/<scenario file stem>/ and the across files
    /// [default: runs/<scenario name>/compare; with several scenarios, runs/compare_across]
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// How many runs go at once [default: the number of CPUs]
    #[arg(long)]
    pub jobs: Option<NonZeroUsize>,
    /// Do not show a progress bar, even on a terminal
    #[arg(long)]
    pub quiet: bool,
    /// Run every law under the safety supervisor (`platoon sim --supervisor`)
    #[arg(long)]
    pub supervisor: bool,
    /// Write only every K-th step to each law's trace (step 0 and the last step always);
    /// summary.json's figures are over every step, the table's and plots' read back from the
    /// traces over those steps
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub trace_every: u64,
    /// Which trace files each law's run writes: trace.csv, trace.parquet or both
    #[arg(long, value_enum, value_name = "FORMAT", default_value_t = TraceFormat::Csv)]
    pub trace_format: TraceFormat,
}

/// Where the laws run.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// The pure model (`platoon sim`)
    Pure,
    /// SUMO (`platoon run`)
    Sumo,
}

impl Backend {
    /// The run command of this backend.
    fn verb(self) -> &'static str {
        match self {
            Backend::Pure => "sim",
            Backend::Sumo => "run",
        }
    }
}

/// A validated comparison of one scenario, ready to run.
struct Plan {
    scenario: Scenario,
    backend: Backend,
    out: PathBuf,
    laws: Vec<(String, LawSpec)>,
    /// Every law under the safety supervisor (`--supervisor`).
    supervisor: bool,
    /// Each law's `--trace-every` and `--trace-format`.
    trace_every: u64,
    trace_format: TraceFormat,
    /// The scenario's file stem when several scenarios are compared, else None.
    stem: Option<String>,
}

impl Plan {
    /// The run directory of law `name`.
    fn law_dir(&self, name: &str) -> PathBuf {
        self.out.join(name)
    }

    /// How messages name law `name`'s run: `law <name>`, after the scenario's stem when several.
    fn who(&self, name: &str) -> String {
        match &self.stem {
            Some(stem) => format!("{stem}: law {name}"),
            None => format!("law {name}"),
        }
    }

    /// How the progress bar names law `name`'s run.
    fn tag(&self, name: &str) -> String {
        match &self.stem {
            Some(stem) => format!("{stem}/{name}"),
            None => name.to_string(),
        }
    }
}

/// Validates the arguments against every scenario; nothing is written.
fn plans(args: &CompareArgs) -> Result<Vec<Plan>, InputError> {
    let [path] = args.scenarios.as_slice() else {
        return plans_across(args);
    };
    let plan = plan(args, path, None)?;
    Ok(vec![plan])
}

/// Several scenarios: each planned into `<out>/<file stem>/`, with distinct stems and the same
/// number of followers.
fn plans_across(args: &CompareArgs) -> Result<Vec<Plan>, InputError> {
    let out = across_out(args);
    let mut plans: Vec<Plan> = Vec::new();
    for path in &args.scenarios {
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .filter(|s| !s.is_empty())
            .ok_or_else(|| {
                InputError::new(
                    path,
                    "(file)",
                    "cannot name a run directory: the file has no UTF-8 stem",
                )
            })?;
        if let Some(first) = plans.iter().find(|p| p.stem.as_deref() == Some(stem)) {
            return Err(InputError::new(
                path,
                "(file)",
                format!(
                    "has the file stem `{stem}` of {}: the runs of both would go to {}",
                    first.scenario.path.display(),
                    out.join(stem).display()
                ),
            ));
        }
        let plan = plan(args, path, Some((&out, stem)))?;
        if let Some(first) = plans.first() {
            let (n, n0) = (
                plan.scenario.followers.len(),
                first.scenario.followers.len(),
            );
            if n != n0 {
                return Err(InputError::new(
                    path,
                    "platoon.followers",
                    format!(
                        "is {n}, but {} has {n0}: the scenarios compared must have the same number of followers",
                        first.scenario.path.display()
                    ),
                ));
            }
        }
        plans.push(plan);
    }
    Ok(plans)
}

/// Where several scenarios' comparison goes: `--out`, or runs/compare_across.
fn across_out(args: &CompareArgs) -> PathBuf {
    args.out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join("compare_across"))
}

/// Validates the arguments against the scenario at `path`, to be written to `<out>/<stem>/` when
/// `across` is Some((out, stem)); nothing is written.
fn plan(
    args: &CompareArgs,
    path: &Path,
    across: Option<(&Path, &str)>,
) -> Result<Plan, InputError> {
    let scenario = Scenario::load(path)?;
    let mut laws: Vec<(String, LawSpec)> = Vec::new();
    for name in &args.laws {
        let law = scenario.comparison_law(name)?;
        if laws.iter().any(|(n, _)| n == name) {
            return Err(InputError::new(
                path,
                "--laws",
                format!("names `{name}` twice"),
            ));
        }
        if !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(InputError::new(
                path,
                format!("comparison.laws.{name}"),
                "cannot name a run directory: use letters, digits, '_' and '-'",
            ));
        }
        laws.push((name.clone(), law));
    }
    if args.supervisor {
        scenario.supervised()?;
    }
    let has_sumo = scenario.sections.sumo.is_some();
    let backend = args.backend.unwrap_or(if has_sumo {
        Backend::Sumo
    } else {
        Backend::Pure
    });
    match backend {
        Backend::Sumo if !has_sumo => {
            return Err(InputError::new(
                path,
                "sumo",
                "--backend sumo needs a [sumo] section in the scenario",
            ))
        }
        Backend::Pure => check_pure(&scenario, &laws)?,
        Backend::Sumo => {}
    }
    let out = match across {
        Some((out, stem)) => out.join(stem),
        None => args
            .out
            .clone()
            .unwrap_or_else(|| Path::new("runs").join(&scenario.name).join("compare")),
    };
    Ok(Plan {
        scenario,
        backend,
        out,
        laws,
        supervisor: args.supervisor,
        trace_every: args.trace_every,
        trace_format: args.trace_format,
        stem: across.map(|(_, stem)| stem.to_string()),
    })
}

/// Every law can run in the pure model: no sumo_cc, and the world builds.
fn check_pure(s: &Scenario, laws: &[(String, LawSpec)]) -> Result<(), InputError> {
    for (name, law) in laws {
        if law.in_world() {
            return Err(InputError::new(
                &s.path,
                format!("comparison.laws.{name}.kind"),
                "sumo_cc is SUMO's own CC car-following model and runs only in SUMO: use --backend sumo, or leave it out of --laws",
            ));
        }
        PureWorld::new(std::slice::from_ref(&s.with_comparison_law(name)?))?;
    }
    Ok(())
}

/// The law's kind for the table, with SUMO's model for sumo_cc.
fn kind_label(law: &LawSpec) -> String {
    let kind = law.name();
    match law {
        LawSpec::SumoCc(SumoCcSpec { model, .. }) => {
            let model = match model {
                CcModel::Acc => "acc",
                CcModel::PathCacc => "path_cacc",
                CcModel::Ploeg => "ploeg",
            };
            format!("{kind} ({model})")
        }
        LawSpec::EtEsoDsc(_)
        | LawSpec::Linear(_)
        | LawSpec::Acc(_)
        | LawSpec::PathCacc(_)
        | LawSpec::Ploeg(_)
        | LawSpec::DegradedCacc(_) => kind.to_string(),
    }
}

/// Runs one law as a child process; Ok(exit code) when it ran to a summary (0 held, 1 failed).
fn run_law(plan: &Plan, exe: &Path, name: &str) -> anyhow::Result<i32> {
    let dir = plan.law_dir(name);
    let out = Command::new(exe)
        .arg(plan.backend.verb())
        .arg(&plan.scenario.path)
        .args(["--law", name, "--out"])
        .arg(&dir)
        .args(["--no-plots", "--quiet"])
        .args(plan.supervisor.then_some("--supervisor"))
        .args(trace_flags(plan))
        .stdin(Stdio::null())
        .output()
        .with_context(|| format!("{}: starting {}", plan.who(name), exe.display()))?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    let cmd = format!("platoon {} --law {name}", plan.backend.verb());
    let who = plan.who(name);
    match out.status.code() {
        Some(code @ (0 | 1)) if dir.join("summary.json").is_file() => Ok(code),
        Some(1) => Err(anyhow!(
            "{who}: `{cmd}` failed without a summary (exit 1):\n{stderr}"
        )),
        Some(2) => Err(anyhow!(
            "{who}: `{cmd}` refused its input (exit 2):\n{stderr}"
        )),
        _ => Err(anyhow!(
            "{who}: `{cmd}` crashed ({}):\n{stderr}",
            out.status
        )),
    }
}

/// A law's run's trace flags: none at their defaults, so that its command stays the plain one.
fn trace_flags(plan: &Plan) -> Vec<String> {
    let mut flags = Vec::new();
    if plan.trace_every > 1 {
        flags.extend(["--trace-every".to_string(), plan.trace_every.to_string()]);
    }
    if plan.trace_format != TraceFormat::Csv {
        let name = plan.trace_format.as_str();
        flags.extend(["--trace-format".to_string(), name.to_string()]);
    }
    flags
}

/// The progress bar over `runs` runs of `unit` (laws, or runs across scenarios), hidden unless
/// `on` (stderr is a terminal).
fn progress(runs: usize, unit: &str, on: bool) -> ProgressBar {
    if !on {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(runs as u64);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} {{elapsed_precise}} [{{bar:30}}] {{pos}}/{{len}} {unit} {{msg}}"
        ))
        .expect("static template")
        .progress_chars("=> "),
    );
    bar.enable_steady_tick(Duration::from_millis(200));
    bar
}

/// Runs every (scenario, law) pair, up to `jobs` at once; each pair's exit code or error, by
/// plan and law in plan order (None for a run not started after Ctrl-C or another run's error).
fn run_all(
    plans: &[Plan],
    jobs: usize,
    bar: &ProgressBar,
) -> Vec<Vec<Option<anyhow::Result<i32>>>> {
    let pairs: Vec<(usize, usize)> = plans
        .iter()
        .enumerate()
        .flat_map(|(p, plan)| (0..plan.laws.len()).map(move |l| (p, l)))
        .collect();
    let exe = std::env::current_exe();
    let stop = super::stop_flag();
    let next = AtomicUsize::new(0);
    let errored = AtomicBool::new(false);
    let results: Mutex<Vec<Vec<Option<anyhow::Result<i32>>>>> = Mutex::new(
        plans
            .iter()
            .map(|plan| plan.laws.iter().map(|_| None).collect())
            .collect(),
    );
    let running: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let set_running = |f: &dyn Fn(&mut Vec<String>)| {
        let mut r = running.lock().expect("running list");
        f(&mut r);
        bar.set_message(format!("running {}", r.join(", ")));
    };
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(pairs.len()) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= pairs.len()
                    || stop.load(Ordering::Relaxed)
                    || errored.load(Ordering::Relaxed)
                {
                    break;
                }
                let (p, l) = pairs[i];
                let (plan, name) = (&plans[p], &plans[p].laws[l].0);
                let tag = plan.tag(name);
                set_running(&|r| r.push(tag.clone()));
                let result = match &exe {
                    Ok(exe) => run_law(plan, exe, name),
                    Err(e) => Err(anyhow!("{}: cannot find this binary: {e}", plan.who(name))),
                };
                errored.fetch_or(result.is_err(), Ordering::Relaxed);
                set_running(&|r| r.retain(|n| *n != tag));
                bar.inc(1);
                results.lock().expect("results")[p][l] = Some(result);
            });
        }
    });
    bar.finish_and_clear();
    results.into_inner().expect("results")
}

/// The envelope check the child left in its run directory (check.json), if any.
fn envelope_check(dir: &Path) -> anyhow::Result<EnvelopeCheck> {
    #[derive(serde::Deserialize)]
    struct Check {
        passed: bool,
        violations: usize,
    }
    let path = dir.join("check.json");
    if !path.is_file() {
        return Ok(EnvelopeCheck::Absent);
    }
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let c: Check =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    Ok(if c.passed {
        EnvelopeCheck::Held
    } else {
        EnvelopeCheck::Violated(c.violations)
    })
}

/// A law's run read back: its summary, its figures on the scenario's windows and its plot series.
struct LawRecord {
    run: RunRecord,
    figures: Figures,
    series: PlotSeries,
}

/// Reads every law's run back (streaming its trace) and builds the table and figures' inputs.
fn collect(plan: &Plan, codes: &[i32]) -> anyhow::Result<(Table, Vec<LawRecord>)> {
    let windows: Vec<Window> = plan
        .scenario
        .sections
        .objectives
        .windows_s
        .iter()
        .map(|w| Some(*w))
        .collect();
    let mut records = Vec::new();
    for (name, _) in &plan.laws {
        let dir = plan.law_dir(name);
        // Not the user's input: a run this command just made that cannot be read back.
        let run = RunRecord::load(&dir).map_err(|e| anyhow!("{}: {e}", plan.who(name)))?;
        let mut series = PlotSeries::new(run.summary.followers.len());
        let (_, figures) = run
            .read(&windows, Some(&mut series))
            .map_err(|e| anyhow!("{}: {e}", plan.who(name)))?;
        records.push(LawRecord {
            run,
            figures,
            series,
        });
    }
    let mut rows = Vec::new();
    for (((name, law), rec), code) in plan.laws.iter().zip(&records).zip(codes) {
        let run = LawRun {
            name,
            kind: kind_label(law),
            v2v: law.law().v2v_use(),
            envelope: envelope_check(&rec.run.dir)
                .map_err(|e| anyhow!("{}: {e:#}", plan.who(name)))?,
            exit_code: *code,
            // The trace's sample period: the figures read back are over its steps.
            control_period_s: plan.scenario.control_period_s * rec.run.summary.trace_every as f64,
            figures: &rec.figures,
            summary: &rec.run.summary,
        };
        rows.push(compare::row(
            &run,
            &plan.scenario.sections.objectives.windows_s,
        ));
    }
    let table = Table {
        scenario: plan.scenario.name.clone(),
        windows_s: plan.scenario.sections.objectives.windows_s.clone(),
        rows,
    };
    Ok((table, records))
}

/// Writes table.csv, table.md and the figures, and prints the Markdown table unless the scenario
/// is one of several.
fn write_outputs(plan: &Plan, table: &Table, records: &[LawRecord]) -> anyhow::Result<()> {
    table.write_csv(&plan.out.join("table.csv"))?;
    let md = table.markdown();
    let md_path = plan.out.join("table.md");
    std::fs::write(&md_path, &md).with_context(|| format!("writing {}", md_path.display()))?;
    let runs: Vec<NamedRun> = plan
        .laws
        .iter()
        .zip(records)
        .map(|((law, _), r)| NamedRun {
            law,
            figures: &r.figures,
            series: &r.series,
        })
        .collect();
    compare::write_figures(
        &runs,
        &plan.out,
        plan.scenario.sections.objectives.transient_s,
    )?;
    if plan.stem.is_none() {
        print!("{md}");
        println!("wrote {}", plan.out.display());
    }
    Ok(())
}

/// Writes across.csv, across.md and across_max_error.png into `out`, and prints across.md.
fn write_across(plans: &[Plan], across: &Across, out: &Path) -> anyhow::Result<()> {
    across.write_csv(&out.join("across.csv"))?;
    let md = across.markdown();
    let md_path = out.join("across.md");
    std::fs::write(&md_path, &md).with_context(|| format!("writing {}", md_path.display()))?;
    let laws: Vec<&str> = plans[0].laws.iter().map(|(n, _)| n.as_str()).collect();
    let stems: Vec<&str> = plans.iter().filter_map(|p| p.stem.as_deref()).collect();
    across.max_error_figure(&laws, &stems, &out.join("across_max_error.png"))?;
    print!("{md}");
    println!("wrote {}", out.display());
    Ok(())
}

/// Runs `platoon compare`: 0 when every law held on every scenario, 1 when any failed (the
/// tables are still written).
pub fn compare(args: &CompareArgs) -> anyhow::Result<i32> {
    let plans = plans(args)?;
    let root = match plans.as_slice() {
        [one] => one.out.clone(),
        _ => across_out(args),
    };
    super::out::check_out(&root, "--out")?;
    super::out::prepare(&root)?;
    for plan in &plans {
        std::fs::create_dir_all(&plan.out)
            .with_context(|| format!("creating {}", plan.out.display()))?;
    }
    let jobs = args.jobs.map_or_else(
        || std::thread::available_parallelism().map_or(1, NonZeroUsize::get),
        NonZeroUsize::get,
    );
    let runs: usize = plans.iter().map(|p| p.laws.len()).sum();
    let unit = if plans.len() > 1 { "runs" } else { "laws" };
    let bar = progress(runs, unit, !args.quiet && std::io::stderr().is_terminal());
    let results = run_all(&plans, jobs, &bar);
    let mut codes: Vec<Vec<i32>> = Vec::new();
    let mut errors = Vec::new();
    let mut not_run = Vec::new();
    for (plan, results) in plans.iter().zip(results) {
        let mut plan_codes = Vec::new();
        for ((name, _), r) in plan.laws.iter().zip(results) {
            match r {
                Some(Ok(code)) => plan_codes.push(code),
                Some(Err(e)) => errors.push(format!("{e:#}")),
                None => not_run.push(plan.tag(name)),
            }
        }
        codes.push(plan_codes);
    }
    if !errors.is_empty() {
        return Err(anyhow!("{}", errors.join("\n")));
    }
    if !not_run.is_empty() {
        eprintln!(
            "platoon compare: interrupted before {} ran; no table written",
            not_run.join(", ")
        );
        return Ok(1);
    }
    let mut all_held = true;
    let mut across = Across { rows: Vec::new() };
    for (plan, codes) in plans.iter().zip(&codes) {
        let (table, records) = collect(plan, codes)?;
        write_outputs(plan, &table, &records)?;
        all_held &= table.rows.iter().all(|r| r.failures.is_empty());
        if let Some(stem) = &plan.stem {
            across.rows.extend(
                plan.laws
                    .iter()
                    .zip(&records)
                    .map(|((law, _), r)| AcrossRow::from_summary(law, stem, &r.run.summary)),
            );
        }
    }
    if plans.len() > 1 {
        // One row per (law, scenario): the laws in --laws order, each over the scenarios in order.
        let laws = &plans[0].laws;
        across
            .rows
            .sort_by_key(|r| laws.iter().position(|(n, _)| *n == r.law));
        write_across(&plans, &across, &across_out(args))?;
    }
    Ok(if all_held { 0 } else { 1 })
}
