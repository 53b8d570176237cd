//! `platoon run`: the SUMO world, with the controllers behind the chosen transport.

use super::sim::options;
use super::RunArgs;
use crate::runner;
use crate::scenario::Scenario;
use crate::transport::local::LocalTransport;
use crate::world::sumo::SumoWorld;

/// Runs the scenario in SUMO and prints its envelope table; exit 1 when the run is not ok.
pub fn run(args: &RunArgs) -> anyhow::Result<i32> {
    let scenario = Scenario::load(&args.scenario)?;
    let mut world = SumoWorld::new(&scenario)?;
    let mut transport = LocalTransport::new(scenario.controllers());
    let opts = options(args, &scenario);
    let result = runner::run(&scenario, &mut world, &mut transport, &opts)?;
    print!("{}", result.summary.table());
    println!("wrote {}", opts.out_dir.display());
    Ok(if result.summary.ok { 0 } else { 1 })
}
