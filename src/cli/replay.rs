//! `platoon replay`: a finished SUMO run shown again in sumo-gui from its trace (trace.csv, or
//! trace.parquet for a run that wrote only that). No controller runs: each recorded step places
//! the vehicles and colours the followers by their spacing error.

use std::path::{Path, PathBuf};

use clap::Args;

use super::gui::{self, Screenshot};
use crate::envelope::RunRecord;
use crate::error::InputError;
use crate::record::trace;
use crate::scenario::Scenario;
use crate::world::sumo_gui::{FrameVehicles, Replay};

/// `platoon replay <run-dir>`.
#[derive(Args, Debug, Clone)]
pub struct ReplayArgs {
    /// Run directory of a `platoon run` (holding trace.csv or trace.parquet, and summary.json)
    pub run_dir: PathBuf,
    /// Scenario file the run was made from [default: the scenario of the run's name under
    /// ./sumo_scenarios/]; refused unless summary.json's scenario_fingerprint matches it
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Simulated seconds per wall-clock second (1: real time, 0: as fast as sumo-gui draws)
    #[arg(long, value_name = "X", default_value_t = 1.0, value_parser = gui::parse_speed)]
    pub speed: f64,
    /// Save a sumo-gui screenshot (PNG) at simulated time TIME_S [default: the end]
    #[arg(long, value_name = "FILE[@TIME_S]", value_parser = gui::parse_screenshot)]
    pub gui_screenshot: Option<Screenshot>,
}

/// Replays the run; exit 2 when the run directory or the scenario does not fit.
pub fn replay(args: &ReplayArgs) -> anyhow::Result<i32> {
    let run = RunRecord::load(&args.run_dir)?;
    let summary_path = args.run_dir.join("summary.json");
    let s = &run.summary;
    if s.backend != "sumo" {
        return Err(InputError::new(
            &summary_path,
            "backend",
            format!(
                "is {:?}: only a SUMO run (`platoon run`) can be replayed in sumo-gui",
                s.backend
            ),
        )
        .into());
    }
    if let Some(fleet) = &s.fleet {
        return Err(InputError::new(
            &summary_path,
            "fleet",
            format!("is {fleet:?}: replaying a platoon of a fleet is not supported yet"),
        )
        .into());
    }
    let (trace_path, _) = run.trace_file();
    if !trace_path.is_file() {
        return Err(InputError::new(
            &trace_path,
            "(file)",
            "missing: the run directory has no trace to replay",
        )
        .into());
    }
    let scenario = scenario_of(args, &run)?;
    gui::require_display(&args.run_dir, "platoon replay")?;
    let options = gui::options(args.speed, args.gui_screenshot.as_ref());
    let n = scenario.follower_count();
    let ids: Vec<String> = (0..=n).map(|i| scenario.vehicle_id(i)).collect();
    let step_s = scenario.control_period_s * s.trace_every as f64;
    let mut player = Replay::open(&scenario, step_s, &options, &ids)?;
    play(&trace_path, &scenario, &mut player)?;
    player.close()?;
    gui::check_screenshot(Some(&options))?;
    Ok(0)
}

/// The scenario of the run: --scenario, or the one of its name under ./sumo_scenarios/; either
/// must give the run's fingerprint (under its comparison law).
fn scenario_of(args: &ReplayArgs, run: &RunRecord) -> Result<Scenario, InputError> {
    let path = match &args.scenario {
        Some(p) => p.clone(),
        None => super::check::scenario_by_name(&run.summary.scenario).ok_or_else(|| {
            InputError::new(
                &args.run_dir,
                "--scenario",
                format!(
                    "no scenario named {:?} under ./sumo_scenarios: pass --scenario FILE",
                    run.summary.scenario
                ),
            )
        })?,
    };
    let scenario = Scenario::load(&path)?;
    let scenario = match &run.summary.law {
        Some(law) => scenario.with_comparison_law(law)?,
        None => scenario,
    };
    run.made_from(&scenario)?;
    if scenario.sections.sumo.is_none() {
        return Err(InputError::new(
            &path,
            "sumo",
            "missing: a replay needs a [sumo] section",
        ));
    }
    Ok(scenario)
}

/// Streams the trace (trace.csv or trace.parquet) step by step into the player.
fn play(trace_path: &Path, scenario: &Scenario, player: &mut Replay) -> anyhow::Result<()> {
    let offset_m = scenario
        .sections
        .sumo
        .as_ref()
        .map_or(0.0, |s| s.position_offset_m);
    let n = scenario.follower_count();
    let mut frame = Frame::new(n);
    trace::for_each_row(trace_path, |_, row| -> anyhow::Result<()> {
        let v = row.vehicle as usize;
        if v > n {
            return Err(InputError::new(
                trace_path,
                "vehicle",
                format!("{v} at step {}: the scenario has {n} followers", row.step),
            )
            .into());
        }
        if frame.step != Some(row.step) {
            frame.show(player)?;
            frame.step = Some(row.step);
        }
        frame.time_s = row.time_s;
        let f = &mut frame.vehicles;
        f.route_m[v] = row.position_m + offset_m;
        f.speeds_mps[v] = row.speed_mps;
        f.present[v] = row.present;
        if v > 0 {
            f.errors_m[v - 1] = row.spacing_error_m;
        }
        Ok(())
    })?;
    frame.show(player)
}

/// One recorded step as the player takes it.
struct Frame {
    step: Option<u64>,
    time_s: f64,
    vehicles: FrameVehicles,
}

impl Frame {
    fn new(followers: usize) -> Self {
        Self {
            step: None,
            time_s: 0.0,
            vehicles: FrameVehicles {
                route_m: vec![0.0; followers + 1],
                speeds_mps: vec![0.0; followers + 1],
                present: vec![false; followers + 1],
                errors_m: vec![None; followers],
            },
        }
    }

    fn show(&self, player: &mut Replay) -> anyhow::Result<()> {
        if self.step.is_none() {
            return Ok(());
        }
        player.frame(self.time_s, &self.vehicles)
    }
}
