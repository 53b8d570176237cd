//! `platoon run`: the SUMO world, with the controllers behind Zenoh by default.

use super::{RunArgs, TransportKind};
use crate::world::sumo::SumoWorld;

/// Runs the scenario or fleet in SUMO, then checks its envelope; exit 1 when either fails.
pub fn run(args: &RunArgs) -> anyhow::Result<i32> {
    let fleet = super::load_fleet(
        &args.scenario,
        args.law.as_deref(),
        args.gain_edits.as_deref(),
        args.supervisor,
    )?;
    let gui = args.gui.options(&args.scenario)?;
    let envelope = super::preflight::check(args, &fleet, "sumo")?;
    let mut world = match &gui {
        Some(g) => SumoWorld::with_gui(&fleet.platoons, g)?,
        None => SumoWorld::new(&fleet.platoons)?,
    };
    let default = TransportKind::Zenoh;
    let code = super::sim::execute(args, &fleet, envelope.as_ref(), &mut world, default)?;
    drop(world); // closes sumo-gui, which saves the end screenshot
    super::gui::check_screenshot(gui.as_ref())?;
    Ok(code)
}
