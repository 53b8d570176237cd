//! `platoon run`: the SUMO world, with the controllers behind Zenoh by default.

use super::{RunArgs, TransportKind};
use crate::world::sumo::SumoWorld;

/// Runs the scenario in SUMO, then checks its envelope; exit 1 when either fails.
pub fn run(args: &RunArgs) -> anyhow::Result<i32> {
    let scenario = super::load_scenario(&args.scenario, args.law.as_deref())?;
    let envelope = super::preflight::check(args, &scenario, "sumo")?;
    let mut world = SumoWorld::new(&scenario)?;
    let default = TransportKind::Zenoh;
    super::sim::execute(args, &scenario, envelope.as_ref(), &mut world, default)
}
