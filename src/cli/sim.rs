//! `platoon sim`: the pure-model world with in-process controllers.

use std::io::IsTerminal;

use super::RunArgs;
use crate::runner::{self, RunOptions};
use crate::scenario::Scenario;
use crate::transport::local::LocalTransport;
use crate::world::pure::PureWorld;

/// Where a run writes: --out, or runs/<scenario name>.
pub fn out_dir(args: &RunArgs, scenario: &Scenario) -> std::path::PathBuf {
    args.out
        .clone()
        .unwrap_or_else(|| std::path::Path::new("runs").join(&scenario.file.name))
}

/// Options shared by every runner command.
pub fn options(args: &RunArgs, scenario: &Scenario) -> RunOptions {
    RunOptions {
        out_dir: out_dir(args, scenario),
        stop: super::stop_flag(),
        progress: !args.quiet && std::io::stderr().is_terminal(),
        plots: !args.no_plots,
    }
}

/// Runs the scenario and prints its envelope table; exit 1 when the run is not ok.
pub fn sim(args: &RunArgs) -> anyhow::Result<i32> {
    let scenario = Scenario::load(&args.scenario)?;
    let mut world = PureWorld::new(&scenario)
        .map_err(|e| crate::InputError::new(&args.scenario, "leader.kind", format!("{e:#}")))?;
    let mut transport = LocalTransport::new(scenario.controllers());
    let opts = options(args, &scenario);
    let result = runner::run(&scenario, &mut world, &mut transport, &opts)?;
    print!("{}", result.summary.table());
    println!("wrote {}", opts.out_dir.display());
    Ok(if result.summary.ok { 0 } else { 1 })
}
