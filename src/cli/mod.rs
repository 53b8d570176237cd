//! The command line: argument parsing and the exit-code contract (0 ok, 1 run failed, 2 bad input).

pub mod acl;
pub mod check;
pub mod compare;
pub mod control;
pub mod dashboard;
pub mod design;
pub mod gui;
pub mod out;
pub mod preflight;
pub mod replay;
pub mod report;
pub mod router;
pub mod run;
pub mod sim;
pub mod sweep;

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use clap::{Parser, Subcommand};

use crate::record::TraceFormat;

/// Platoon control with an event-triggered ESO, in a pure model or in SUMO.
#[derive(Parser, Debug)]
#[command(name = "platoon", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// Flags shared by every command that runs a scenario.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// Scenario file (TOML), e.g. sumo_scenarios/paper_straight/eps_0_1.toml
    pub scenario: PathBuf,
    /// Run every follower under this `[comparison.laws]` entry of the scenario instead of its own laws
    #[arg(long, value_name = "NAME")]
    pub law: Option<String>,
    /// Replay the gain edits a run's controllers took (its directory or summary.json), each at its step
    #[arg(long, value_name = "RUN")]
    pub gain_edits: Option<PathBuf>,
    /// Put the safety supervisor under every follower's law: an empty `[supervisor]` (its
    /// defaults) when the scenario has none
    #[arg(long)]
    pub supervisor: bool,
    /// Output directory for trace.csv, summary.json and the PNG figures [default: runs/<scenario name>]
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Do not draw the PNG figures
    #[arg(long)]
    pub no_plots: bool,
    /// Also write spacing_errors.gif: ~10 s of animation of every follower's spacing error
    /// along the platoon over the run (one per platoon of a fleet); drawn even with --no-plots
    #[arg(long)]
    pub animate: bool,
    /// Do not show a progress bar, even on a terminal
    #[arg(long)]
    pub quiet: bool,
    /// Do not check the run against the scenario's envelope (<stem>.envelope.toml) afterwards
    #[arg(long)]
    pub no_check: bool,
    /// How measurements and commands travel [default: local for sim, zenoh for run]
    #[arg(long, value_enum)]
    pub transport: Option<TransportKind>,
    /// Do not host the controllers: wait for `platoon control` processes (implies --transport zenoh)
    #[arg(long)]
    pub external_controllers: bool,
    /// Write only every K-th step to the trace (step 0 and the last step always); the summary
    /// is still computed from every step
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub trace_every: u64,
    /// Which trace files to write: trace.csv, trace.parquet (zstd-compressed, the same columns)
    /// or both
    #[arg(long, value_enum, value_name = "FORMAT", default_value_t = TraceFormat::Csv)]
    pub trace_format: TraceFormat,
    /// Refuse a run whose trace files could exceed this many GB (1 GB = 1e9 bytes)
    #[arg(long, value_name = "GB", default_value_t = preflight::DEFAULT_MAX_TRACE_GB)]
    pub max_trace_gb: f64,
    /// Pace the run at wall-clock speed (for controllers on real hardware) and report the
    /// overruns: steps that took longer than the control period
    #[arg(long)]
    pub real_time: bool,
    #[command(flatten)]
    pub zenoh: crate::transport::zenoh::ZenohArgs,
    #[command(flatten)]
    pub gui: gui::GuiArgs,
}

/// Loads a scenario or fleet file, under the comparison law `law` when one is named, with the
/// gain edits a run recorded (`gain_edits`: its directory or summary.json) replayed, under the
/// safety supervisor when `supervisor`.
pub fn load_fleet(
    path: &std::path::Path,
    law: Option<&str>,
    gain_edits: Option<&std::path::Path>,
    supervisor: bool,
) -> anyhow::Result<crate::scenario::Fleet> {
    let mut f = crate::scenario::Fleet::load(path)?;
    if let Some(name) = law {
        f = f.with_comparison_law(name)?;
    }
    if supervisor {
        f = f.supervised()?;
    }
    if let Some(source) = gain_edits {
        if f.is_named() {
            return Err(crate::InputError::new(
                path,
                "--gain-edits",
                "replays one platoon's edits: a fleet's platoons each have their own run folder",
            )
            .into());
        }
        let s = f.first();
        let edits = crate::scenario::tuning::recorded_edits(source, &s.name)?;
        f.platoons[0] = s.with_gain_edits(&edits, source)?;
    }
    Ok(f)
}

/// The transports a run can use.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum TransportKind {
    /// Controllers called in this process (the reference)
    Local,
    /// Every measurement and command over Zenoh
    Zenoh,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a scenario in the pure-model backend (straight road in Rust, controllers in process)
    Sim(RunArgs),
    /// Run a scenario in SUMO (libsumo embedded), headless; controllers over Zenoh in this process
    Run(RunArgs),
    /// Run SUMO and the plants only, and wait for `platoon control` processes over Zenoh
    Bridge(RunArgs),
    /// Replay a finished SUMO run in sumo-gui from its trace (no controllers run)
    Replay(replay::ReplayArgs),
    /// Check a run directory against a spacing-error envelope (exit 0 held, 1 violated, 2 bad input)
    Check(check::CheckArgs),
    /// Spacing-error envelopes: record one from a run
    #[command(subcommand)]
    Envelope(check::EnvelopeCommand),
    /// Host followers' controllers and answer a bridge over Zenoh (`--vehicles 1,2,5`)
    Control(control::ControlArgs),
    /// A live web page of a run over Zenoh, with a panel to edit followers' gains while it runs
    Dashboard(dashboard::DashboardArgs),
    /// A Zenoh router between hosts: the bridge and the controllers connect to it (runs until Ctrl-C or SIGTERM)
    Router(router::RouterArgs),
    /// Run one or more scenarios under several `[comparison.laws]` (one process each) and tabulate and plot them
    Compare(compare::CompareArgs),
    /// Run a scenario over a grid of seeds and keys (`--seeds 1..1000 --set controller.k3=100,300`), on every core; `sweep merge` joins shards
    Sweep(sweep::SweepCommand),
    /// One run of a SUMO sweep (started by `platoon sweep --backend sumo`)
    #[command(hide = true)]
    SweepWorker(sweep::WorkerArgs),
    /// Check the paper's stability conditions (Lemma 1, Theorem 1 C1–C3) and the discrete loop for a scenario's gains
    Design(design::DesignArgs),
    /// Print the access-control section of a secured bridge's or router's Zenoh configuration (mTLS by certificate name)
    ZenohAcl(acl::AclArgs),
}

/// This process's command line, as a shell would read it back (words with spaces quoted).
pub fn command_line() -> String {
    std::iter::once("platoon".to_string())
        .chain(std::env::args().skip(1))
        .map(|a| {
            if a.contains(char::is_whitespace) {
                format!("{a:?}")
            } else {
                a
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Installs the Ctrl-C handler once; the runner polls the flag every step.
pub fn stop_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    // A second installation (in tests) fails harmlessly; the flag then never trips.
    let _ = ctrlc::set_handler(move || f.store(true, std::sync::atomic::Ordering::Relaxed));
    flag
}

/// Runs the parsed command and returns the process exit code.
pub fn main(cli: Cli) -> i32 {
    let result = match cli.command {
        Command::Sim(args) => sim::sim(&args),
        Command::Control(args) => control::control(&args),
        Command::Router(args) => router::router(&args),
        Command::Dashboard(args) => dashboard::dashboard(&args),
        Command::Run(args) => run::run(&args),
        Command::Bridge(mut args) => {
            args.external_controllers = true;
            run::run(&args)
        }
        Command::Check(args) => check::check(&args),
        Command::Replay(args) => replay::replay(&args),
        Command::Compare(args) => compare::compare(&args),
        Command::ZenohAcl(args) => acl::zenoh_acl(&args),
        Command::Sweep(cmd) => sweep::sweep(&cmd),
        Command::SweepWorker(args) => sweep::worker(&args),
        Command::Envelope(cmd) => check::envelope(&cmd),
        Command::Design(args) => design::design(&args),
    };
    if let Some(line) = crate::transport::zenoh::refusals::summary() {
        eprintln!("{line}");
    }
    match result {
        Ok(code) => code,
        Err(e) => {
            let input = e.downcast_ref::<crate::InputError>().is_some();
            eprintln!("error: {e:#}");
            if input {
                2
            } else {
                1
            }
        }
    }
}
