//! `platoon run`: the SUMO world, with the controllers behind Zenoh by default.

use super::{RunArgs, TransportKind};
use crate::world::sumo::SumoWorld;

/// Runs the scenario or fleet in SUMO, then checks its envelope; exit 1 when either fails.
pub fn run(args: &RunArgs) -> anyhow::Result<i32> {
    let fleet = super::load_fleet(
        &args.scenario,
        args.law.as_deref(),
        args.gain_edits.as_deref(),
    )?;
    let envelope = super::preflight::check(args, &fleet, "sumo")?;
    let mut world = SumoWorld::new(&fleet.platoons)?;
    let default = TransportKind::Zenoh;
    super::sim::execute(args, &fleet, envelope.as_ref(), &mut world, default)
}
