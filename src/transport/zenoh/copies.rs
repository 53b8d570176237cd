//! The observers' copies of the lock-step traffic (see `keys`): put at low priority, and dropped
//! rather than queued when an observer's link is full, so that no observer can hold up a step.
//! What a slow observer misses it can tell from the step numbers (`seq`) the copies carry.

use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::{Session, Wait};

/// One key's copy.
pub struct Copy {
    publisher: Publisher<'static>,
}

impl Copy {
    /// Declares the publisher of `key`'s copies on `session`.
    pub fn declare(session: &Session, key: String) -> anyhow::Result<Self> {
        let publisher = session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Drop)
            .priority(Priority::DataLow)
            .wait()
            .map_err(|e| anyhow::anyhow!("declaring the observers' copy {key}: {e}"))?;
        Ok(Self { publisher })
    }

    /// Puts `payload`; Zenoh drops it for any observer whose link is congested.
    pub fn put(&self, payload: &[u8]) -> anyhow::Result<()> {
        self.publisher
            .put(payload.to_vec())
            .wait()
            .map_err(|e| anyhow::anyhow!("publishing on {}: {e}", self.publisher.key_expr()))
    }
}
