//! Transports carry each step's sensed data (measurements, the leader's broadcast) to the
//! controllers, the controllers' V2V broadcasts between them, and their commands back. They never
//! see the truth. Only `zenoh/` knows Zenoh; `local.rs` calls the controllers in process.

pub mod local;
pub mod zenoh;

use crate::core::Command;
pub use crate::record::summary::LockStepWaits;
use crate::world::Sensed;

/// How a run stands, as the bridge announces it (`wire::RunStatus`); serde's names are the wire's.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, strum::IntoStaticStr,
)]
#[serde(rename_all = "lowercase")]
#[strum(serialize_all = "lowercase")]
pub enum RunState {
    Running,
    Finished,
    Failed,
    /// A controller's claim was refused before step 0.
    Refused,
}

impl RunState {
    /// Whether the run is over: it ends a controller node's service.
    pub fn is_final(self) -> bool {
        self != RunState::Running
    }

    /// The state's name, as the wire spells it.
    pub fn as_str(self) -> &'static str {
        self.into()
    }
}

/// Counters a transport keeps over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct TransportStats {
    /// Commands that missed the deadline and were replaced by the held previous command.
    pub late_commands: u64,
    /// Messages that failed to decode or did not match the step, rejected and never applied.
    pub rejected_messages: u64,
    /// Of those, commands not on their follower's claimed key (another session with the login).
    pub foreign_commands: u64,
}

/// Lock-step exchange: step k's sensed data out, step k's commands (or their fallbacks) back.
///
/// V2V timing is the same on every transport: a broadcast sent at step k (the leader's with the
/// step-k data, a follower's with its step-k command) reaches its receivers for step k + 1.
///
/// A step is `send` then `receive`; a run with several platoons sends every platoon's data
/// before it waits for any platoon's commands.
pub trait Transport {
    /// Sends step k's sensed data towards the controllers.
    fn send(&mut self, sensed: &Sensed) -> anyhow::Result<()>;
    /// Fills `commands` with step k's command per follower, in follower order, after `send`.
    fn receive(&mut self, sensed: &Sensed, commands: &mut Vec<Command>) -> anyhow::Result<()>;
    /// One step of one platoon: `send`, then `receive`.
    fn exchange(&mut self, sensed: &Sensed, commands: &mut Vec<Command>) -> anyhow::Result<()> {
        self.send(sensed)?;
        self.receive(sensed, commands)
    }
    /// Counters so far.
    fn stats(&self) -> TransportStats;
    /// Where the lock-step loop spent its time; None for a transport without observers.
    fn waits(&self) -> Option<LockStepWaits> {
        None
    }
    /// Short name for summaries.
    fn name(&self) -> &'static str;
    /// Tells the far side the run is over.
    fn finish(&mut self, _state: RunState) {}
    /// Whether watchers get live frames through this transport.
    fn carries_live(&self) -> bool {
        false
    }
    /// Hands watchers a live frame (never waits for them).
    fn publish_live(&mut self, _frame: &crate::record::live::LiveFrame) -> anyhow::Result<()> {
        Ok(())
    }
}
