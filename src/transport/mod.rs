//! Transports carry each step's measurements to the controllers and their commands back.
//! Only `zenoh.rs` knows Zenoh; `local.rs` calls the controllers in process.

pub mod local;
pub mod zenoh;

use crate::core::Command;
use crate::world::Observation;

/// Counters a transport keeps over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct TransportStats {
    /// Commands that missed the deadline and were replaced by the held previous force.
    pub late_commands: u64,
    /// Messages that failed to decode or did not match the step, rejected and never applied.
    pub rejected_messages: u64,
}

/// Lock-step exchange: step k's measurements out, step k's commands (or their fallbacks) back.
pub trait Transport {
    /// Fills `commands` with one command per follower, in follower order.
    fn exchange(&mut self, obs: &Observation, commands: &mut Vec<Command>) -> anyhow::Result<()>;
    /// Triggers per follower, as far as the transport knows them.
    fn stats(&self) -> TransportStats;
    /// Short name for summaries.
    fn name(&self) -> &'static str;
    /// Tells the far side the run is over.
    fn finish(&mut self, _status: &str) {}
}
