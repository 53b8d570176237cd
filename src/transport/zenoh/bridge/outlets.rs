//! What the bridge itself publishes in the lock-step exchange: each follower's measurement, the
//! broadcasts of the vehicles it speaks for (signed), the run status and the live frames.

use zenoh::key_expr::KeyExpr;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::{Session, Wait};

use crate::core::V2v;
use crate::transport::zenoh::keys::{Keys, Topic};
use crate::transport::zenoh::signing::Signer;
use crate::transport::zenoh::{wire, zerr};

/// The bridge's declared keys and the signer of its broadcasts.
pub(super) struct Outlets {
    session: Session,
    /// Per follower, where its measurement goes.
    measurements: Vec<KeyExpr<'static>>,
    /// Vehicle j's radio (index j) for the vehicles without a controller of ours: the leader and
    /// followers driven inside the world, published on their behalf when the platoon's radio is on.
    broadcasts: Vec<Option<KeyExpr<'static>>>,
    status: KeyExpr<'static>,
    live: KeyExpr<'static>,
    /// Signs the broadcasts sent on behalf of the leader and the followers driven in the world.
    signer: Signer,
}

impl Outlets {
    /// Declares the keys of `followers` followers, and of vehicle j's broadcasts where `broadcasting[j]`.
    pub fn declare(
        session: &Session,
        keys: &Keys,
        followers: usize,
        broadcasting: &[bool],
    ) -> anyhow::Result<Self> {
        let declare = |k: String| {
            session
                .declare_keyexpr(k)
                .wait()
                .map_err(zerr("declaring a key"))
        };
        let measurements = (1..=followers)
            .map(|i| declare(keys.lockstep(i, Topic::Measurement)))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let broadcasts = broadcasting
            .iter()
            .enumerate()
            .map(|(j, &on)| {
                on.then(|| declare(keys.lockstep(j, Topic::V2v)))
                    .transpose()
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(Self {
            session: session.clone(),
            measurements,
            broadcasts,
            status: declare(keys.lockstep_status())?,
            live: declare(keys.live())?,
            signer: Signer::new(),
        })
    }

    /// Whether the platoon's radio is on: the leader's radio is the bridge's whenever it is.
    pub fn radio_on(&self) -> bool {
        self.broadcasts[0].is_some()
    }

    /// The verifying key of the broadcasts the bridge signs, hex.
    pub fn own_key(&self) -> String {
        self.signer.public_hex()
    }

    /// Sends `b`, signed, when the bridge speaks for its vehicle.
    pub fn broadcast(&self, b: &V2v, buf: &mut Vec<u8>) -> anyhow::Result<()> {
        let Some(Some(key)) = self.broadcasts.get(b.vehicle as usize) else {
            return Ok(());
        };
        wire::encode(b, buf);
        let signature = self.signer.sign(buf);
        self.put(key, buf.clone(), false, Some(signature))
    }

    /// Sends follower `i + 1`'s encoded step message; the express one flushes the step's batch.
    pub fn measurement(&self, i: usize, encoded: &[u8], express: bool) -> anyhow::Result<()> {
        self.put(&self.measurements[i], encoded.to_vec(), express, None)
    }

    /// Sends an encoded run status, express.
    pub fn status(&self, encoded: &[u8]) -> anyhow::Result<()> {
        self.put(&self.status, encoded.to_vec(), true, None)
    }

    /// At low priority, dropped rather than queued when a watcher's link is full: never waits.
    pub fn live(&self, encoded: &[u8]) -> anyhow::Result<()> {
        let key = &self.live;
        self.session
            .put(key, encoded.to_vec())
            .congestion_control(CongestionControl::Drop)
            .priority(Priority::DataLow)
            .wait()
            .map_err(|e| anyhow::anyhow!("publishing on {key}: {e}"))
    }

    fn put(
        &self,
        key: &KeyExpr<'static>,
        payload: Vec<u8>,
        express: bool,
        attachment: Option<zenoh::bytes::ZBytes>,
    ) -> anyhow::Result<()> {
        self.session
            .put(key, payload)
            .congestion_control(CongestionControl::Block)
            .priority(Priority::RealTime)
            .express(express)
            .attachment(attachment)
            .wait()
            .map_err(|e| anyhow::anyhow!("publishing on {key}: {e}"))
    }
}
