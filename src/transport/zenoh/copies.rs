//! The observers' copies of the lock-step traffic (see `keys`): put at low priority, and dropped
//! rather than queued when an observer's link is full, so that no observer can hold up a step.
//! What a slow observer misses it can tell from the step numbers (`seq`) the copies carry.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::{Session, Wait};

/// One key's copy.
pub struct Copy {
    publisher: Publisher<'static>,
    /// Whether any subscriber matches: kept by Zenoh's matching listener, which runs a moment after
    /// a subscription arrives, and by [`Copy::refresh`] at once.
    matching: Arc<AtomicBool>,
    /// When set, every copy is put whoever listens (a node cannot tell when an observer joins).
    always: bool,
}

impl Copy {
    /// Declares the publisher of `key`'s copies on `session`, put only while a subscriber matches.
    pub fn declare(session: &Session, key: String) -> anyhow::Result<Self> {
        Self::declare_as(session, key, false)
    }

    /// Declares the publisher of `key`'s copies on `session`, put whoever listens.
    pub fn declare_always(session: &Session, key: String) -> anyhow::Result<Self> {
        Self::declare_as(session, key, true)
    }

    fn declare_as(session: &Session, key: String, always: bool) -> anyhow::Result<Self> {
        let zerr = |e: zenoh::Error| anyhow::anyhow!("declaring the observers' copy {key}: {e}");
        let publisher = session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Drop)
            .priority(Priority::DataLow)
            .wait()
            .map_err(zerr)?;
        let matching = Arc::new(AtomicBool::new(true));
        if !always {
            let flag = matching.clone();
            publisher
                .matching_listener()
                .callback(move |s| flag.store(s.matching(), Ordering::Relaxed))
                .background()
                .wait()
                .map_err(zerr)?;
        }
        let copy = Self {
            publisher,
            matching,
            always,
        };
        copy.refresh()?;
        Ok(copy)
    }

    /// Asks Zenoh now whether a subscriber matches (after an observer's token: its subscriptions
    /// came first on its link, so they are in).
    pub fn refresh(&self) -> anyhow::Result<()> {
        if !self.always {
            let status = self
                .publisher
                .matching_status()
                .wait()
                .map_err(|e| anyhow::anyhow!("matching {}: {e}", self.publisher.key_expr()))?;
            self.matching.store(status.matching(), Ordering::Relaxed);
        }
        Ok(())
    }

    /// Whether a subscriber may listen: when not, a caller need not even encode the copy.
    pub fn wanted(&self) -> bool {
        self.matching.load(Ordering::Relaxed)
    }

    /// Puts `payload` when someone may listen; Zenoh drops it for any observer whose link is congested.
    pub fn put(&self, payload: &[u8]) -> anyhow::Result<()> {
        if !self.wanted() {
            return Ok(());
        }
        self.publisher
            .put(payload.to_vec())
            .wait()
            .map_err(|e| anyhow::anyhow!("publishing on {}: {e}", self.publisher.key_expr()))
    }
}
