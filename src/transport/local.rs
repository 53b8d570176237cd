//! The in-process transport: controllers called directly, the reference for every other transport.

use super::{Transport, TransportStats};
use crate::core::{AnyController, Command, Controller};
use crate::world::Observation;

/// Controllers owned by the runner's process.
pub struct LocalTransport {
    controllers: Vec<AnyController>,
}

impl LocalTransport {
    /// One controller per follower, in follower order.
    pub fn new(controllers: Vec<AnyController>) -> Self {
        Self { controllers }
    }
}

/// Steps each follower's controller on its measurement, with V2V only for laws that need it.
pub fn step_all(controllers: &mut [AnyController], obs: &Observation, commands: &mut Vec<Command>) {
    commands.clear();
    commands.extend(controllers.iter_mut().enumerate().map(|(i, c)| {
        let v2v = c.needs_v2v().then(|| &obs.v2v[i]);
        c.step(&obs.measurements[i], v2v)
    }));
}

impl Transport for LocalTransport {
    fn exchange(&mut self, obs: &Observation, commands: &mut Vec<Command>) -> anyhow::Result<()> {
        anyhow::ensure!(
            obs.measurements.len() == self.controllers.len(),
            "{} measurements for {} controllers",
            obs.measurements.len(),
            self.controllers.len()
        );
        step_all(&mut self.controllers, obs, commands);
        Ok(())
    }

    fn stats(&self) -> TransportStats {
        TransportStats::default()
    }

    fn name(&self) -> &'static str {
        "local"
    }
}
