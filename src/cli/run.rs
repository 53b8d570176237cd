//! `platoon run`: the SUMO world, with the controllers behind Zenoh by default.

use super::sim::{options, select_transport};
use super::{RunArgs, TransportKind};
use crate::runner;
use crate::scenario::Scenario;
use crate::world::sumo::SumoWorld;

/// Runs the scenario in SUMO, then checks its envelope; exit 1 when either fails.
pub fn run(args: &RunArgs) -> anyhow::Result<i32> {
    let scenario = Scenario::load(&args.scenario)?;
    let mut world = SumoWorld::new(&scenario)?;
    let mut transport = select_transport(args, &scenario, TransportKind::Zenoh)?;
    let opts = options(args, &scenario);
    let result = runner::run(&scenario, &mut world, transport.as_dyn(), &opts);
    let joined = transport.join();
    let result = result?;
    joined?;
    super::report::finish(args, &scenario, &opts, &result.summary)
}
