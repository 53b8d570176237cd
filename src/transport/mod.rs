//! Transports carry each step's sensed data (measurements, the leader's broadcast) to the
//! controllers, the controllers' V2V broadcasts between them, and their commands back. They never
//! see the truth. Only `zenoh/` knows Zenoh; `local.rs` calls the controllers in process.

pub mod local;
pub mod zenoh;

use crate::core::Command;
use crate::world::Sensed;

/// Counters a transport keeps over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct TransportStats {
    /// Commands that missed the deadline and were replaced by the held previous command.
    pub late_commands: u64,
    /// Messages that failed to decode or did not match the step, rejected and never applied.
    pub rejected_messages: u64,
}

/// Lock-step exchange: step k's sensed data out, step k's commands (or their fallbacks) back.
///
/// V2V timing is the same on every transport: a broadcast sent at step k (the leader's with the
/// step-k data, a follower's with its step-k command) reaches its receivers for step k + 1.
pub trait Transport {
    /// Fills `commands` with one command per follower, in follower order.
    fn exchange(&mut self, sensed: &Sensed, commands: &mut Vec<Command>) -> anyhow::Result<()>;
    /// Counters so far.
    fn stats(&self) -> TransportStats;
    /// Short name for summaries.
    fn name(&self) -> &'static str;
    /// Tells the far side the run is over.
    fn finish(&mut self, _status: &str) {}
}
