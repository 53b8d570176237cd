//! The Zenoh side of the dashboard: one client session of the run that subscribes to its live
//! frames, status and gain replies, declares an observer token and puts operators' gain edits.

use std::sync::Arc;

use zenoh::Wait;

use super::history::{Hub, Kind};
use crate::transport::zenoh::wire::{self, GainRequest};
use crate::transport::zenoh::{Keys, Role, ZenohArgs};

/// An open feed; dropping it closes the session and withdraws the observer token.
pub struct Feed {
    session: zenoh::Session,
    keys: Keys,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    _token: zenoh::liveliness::LivelinessToken,
}

/// This process's observer token key.
pub fn observer_key(keys: &Keys) -> String {
    format!(
        "{}/observer/dashboard-{}",
        keys.prefix(),
        std::process::id()
    )
}

impl Feed {
    /// Connects as the run's operator and feeds `hub`.
    pub fn open(args: &ZenohArgs, keys: &Keys, hub: Arc<Hub>) -> anyhow::Result<Self> {
        let session = args.open(Role::Operator, keys)?.session;
        Self::on(session, keys, hub)
    }

    /// Feeds `hub` from an open session.
    pub fn on(session: zenoh::Session, keys: &Keys, hub: Arc<Hub>) -> anyhow::Result<Self> {
        let mut subscribers = Vec::new();
        for (key, kind) in [
            (keys.live(), Kind::Frame),
            (keys.status(), Kind::Status),
            (keys.every_gain_reply(), Kind::Reply),
        ] {
            let hub = hub.clone();
            let sub = session
                .declare_subscriber(key.clone())
                .callback(move |sample| {
                    let bytes = sample.payload().to_bytes();
                    if let Err(e) = hub.push(kind, &bytes) {
                        eprintln!(
                            "platoon dashboard: ignored a message on {}: {e}",
                            sample.key_expr()
                        );
                    }
                })
                .wait()
                .map_err(|e| anyhow::anyhow!("subscribing to {key}: {e}"))?;
            subscribers.push(sub);
        }
        let token_key = observer_key(keys);
        let token = session
            .liveliness()
            .declare_token(token_key.clone())
            .wait()
            .map_err(|e| anyhow::anyhow!("declaring the observer token {token_key}: {e}"))?;
        Ok(Self {
            session,
            keys: keys.clone(),
            _subscribers: subscribers,
            _token: token,
        })
    }

    /// Puts one gain request on follower `vehicle`'s gain key.
    pub fn put_gain(&self, vehicle: usize, request: GainRequest) -> anyhow::Result<String> {
        let key = self.keys.gain(vehicle);
        let mut body = Vec::new();
        wire::encode(&request, &mut body);
        self.session
            .put(key.clone(), body)
            .wait()
            .map_err(|e| anyhow::anyhow!("putting on {key}: {e}"))?;
        Ok(key)
    }
}
