//! A follower's queue of live gain requests: bounded, one taken per step, overflow refused and
//! counted. Shared by the controllers (`Onboard`) and the bridge (followers SUMO drives). No I/O.

use std::collections::VecDeque;

use crate::core::Gain;

/// The most live gain requests a follower holds before refusing more (one is taken per step).
pub const MAX_PENDING_REQUESTS: usize = 64;

/// Follower `i`'s pending live gain requests, oldest first.
#[derive(Clone, Debug, Default)]
pub struct GainRequests {
    queue: VecDeque<(Gain, f64)>,
    /// Refused for a full queue since the last `take_overflowed`.
    overflowed: u32,
}

impl GainRequests {
    /// Queues a request; Err(reason) when MAX_PENDING_REQUESTS are already waiting (counted).
    pub fn push(&mut self, vehicle: usize, gain: Gain, value: f64) -> Result<(), String> {
        if self.queue.len() >= MAX_PENDING_REQUESTS {
            self.overflowed = self.overflowed.saturating_add(1);
            return Err(overflow_reason(vehicle));
        }
        self.queue.push_back((gain, value));
        Ok(())
    }

    /// The oldest request, to be handled at this step boundary.
    pub fn pop(&mut self) -> Option<(Gain, f64)> {
        self.queue.pop_front()
    }

    /// How many were refused for a full queue since the last call.
    pub fn take_overflowed(&mut self) -> u32 {
        std::mem::take(&mut self.overflowed)
    }

    /// Requests still waiting.
    pub fn len(&self) -> usize {
        self.queue.len()
    }

    /// Whether none is waiting.
    pub fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }
}

/// Why a request was refused for a full queue.
pub fn overflow_reason(vehicle: usize) -> String {
    format!(
        "{MAX_PENDING_REQUESTS} requests are already waiting for follower {vehicle}: one is taken per step"
    )
}

/// Why a request for a follower that SUMO's CC model drives is refused.
pub fn in_world_reason(vehicle: usize) -> String {
    format!(
        "follower {vehicle} is driven by SUMO's CC model inside the world (sumo_cc): no controller of ours takes gains"
    )
}
