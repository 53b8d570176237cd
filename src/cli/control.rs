//! `platoon control`: hosts followers' controllers in this process and serves a bridge over Zenoh.

use std::path::PathBuf;

use crate::scenario::Scenario;
use crate::transport::zenoh::{ControllerNode, ZenohArgs};
use crate::transport::RunState;
use crate::InputError;

/// Arguments of `platoon control`.
#[derive(clap::Args, Debug, Clone)]
pub struct ControlArgs {
    /// Scenario file (TOML): the same one the bridge runs
    pub scenario: PathBuf,
    /// The `[comparison.laws]` entry the bridge runs under (`platoon bridge --law`)
    #[arg(long, value_name = "NAME")]
    pub law: Option<String>,
    /// The recorded gain edits the bridge replays (`platoon run --gain-edits`)
    #[arg(long, value_name = "RUN")]
    pub gain_edits: Option<PathBuf>,
    /// The safety supervisor under every law, as the bridge's `--supervisor`
    #[arg(long)]
    pub supervisor: bool,
    /// Followers to control, e.g. 1,2,5 [default: every follower]
    #[arg(long, value_delimiter = ',', value_name = "LIST")]
    pub vehicles: Vec<usize>,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// Serves until the bridge's run status says finished (exit 0) or failed (exit 1).
pub fn control(args: &ControlArgs) -> anyhow::Result<i32> {
    let fleet = super::load_fleet(
        &args.scenario,
        args.law.as_deref(),
        args.gain_edits.as_deref(),
        args.supervisor,
    )?;
    if fleet.is_named() {
        return Err(InputError::new(
            &args.scenario,
            "platoons",
            "a fleet's controllers run inside `platoon run`; `platoon control` serves a lone platoon's bridge",
        )
        .into());
    }
    let scenario = fleet.first();
    if let Some(e) = args.zenoh.listen.first() {
        return Err(InputError::new(
            &args.scenario,
            "--listen",
            format!("{e}: a controller is a client of the bridge and never listens; use --connect"),
        )
        .into());
    }
    let vehicles = hosted_vehicles(args, scenario)?;
    let node = ControllerNode::open(&args.zenoh, scenario, &vehicles)?;
    eprintln!(
        "platoon control: serving follower(s) {} of platoon '{}' as Zenoh session {}",
        vehicles
            .iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(","),
        args.zenoh.platoon.as_deref().unwrap_or(&scenario.name),
        node.zid()
    );
    let report = node.serve(super::stop_flag())?;
    println!(
        "run {}: {} commands sent, {} messages rejected ({} forged broadcasts)",
        report.run_status.map_or("stopped", RunState::as_str),
        report.commands_sent,
        report.rejected_messages,
        report.forged_broadcasts
    );
    if let Some(reason) = &report.reason {
        eprintln!("platoon control: the bridge says: {reason}");
    }
    Ok(match report.run_status {
        Some(RunState::Refused) => 2,
        Some(RunState::Failed) => 1,
        _ => 0,
    })
}

/// The followers `--vehicles` lists (every one with a controller, when it lists none): each a
/// follower of `scenario`, listed once, with a law a controller runs (not SUMO's).
fn hosted_vehicles(args: &ControlArgs, scenario: &Scenario) -> Result<Vec<usize>, InputError> {
    let n = scenario.follower_count();
    let hosted = crate::assemble::controllers(scenario);
    let vehicles: Vec<usize> = if args.vehicles.is_empty() {
        (1..=n).filter(|i| hosted[i - 1].is_some()).collect()
    } else {
        args.vehicles.clone()
    };
    if let Some(v) = vehicles.iter().find(|v| !(1..=n).contains(*v)) {
        return Err(InputError::new(
            &args.scenario,
            "--vehicles",
            format!("{v} is not a follower: this scenario has followers 1..={n}"),
        ));
    }
    if let Some(v) = vehicles
        .iter()
        .enumerate()
        .find_map(|(k, v)| vehicles[..k].contains(v).then_some(v))
    {
        return Err(InputError::new(
            &args.scenario,
            "--vehicles",
            format!("follower {v} is listed twice"),
        ));
    }
    if let Some(v) = vehicles.iter().find(|&&v| hosted[v - 1].is_none()) {
        return Err(InputError::new(
            &args.scenario,
            "--vehicles",
            format!(
                "follower {v}'s law is sumo_cc: SUMO drives it, there is no controller to host"
            ),
        ));
    }
    Ok(vehicles)
}
