//! What reaches the bridge: its subscribers' callbacks turn commands, claims and observers'
//! liveliness into `Incoming` messages for the stepping thread.

use std::sync::mpsc::Sender;

use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Session, Wait};

use super::claims::Secret;
use crate::core::Command;
use crate::transport::zenoh::keys::{Claim, Keys, Topic};
use crate::transport::zenoh::{wire, zerr};

/// What the bridge's subscribers hand to the stepping thread.
pub(super) enum Incoming {
    Command(Arrived),
    Rejected {
        key: String,
        reason: String,
    },
    /// A liveliness claim on `key` (follower, and the claim when well formed).
    Claim {
        key: String,
        vehicle: usize,
        claim: Option<Claim>,
        alive: bool,
    },
    Observer {
        key: String,
        alive: bool,
    },
}

/// A command as it arrived for follower `vehicle`.
pub(super) struct Arrived {
    pub vehicle: usize,
    pub command: Command,
    /// The secret attached to the command, if it has a secret's shape.
    pub secret: Option<Secret>,
}

/// The secret attached to a sample, if it has the secret's shape.
fn secret_of(sample: &Sample) -> Option<Secret> {
    sample.attachment()?.to_bytes().as_ref().try_into().ok()
}

/// Subscribes for `followers` followers' commands, their controllers' claims and the observers.
pub(super) fn subscribe(
    session: &Session,
    keys: &Keys,
    followers: usize,
    tx: Sender<Incoming>,
) -> anyhow::Result<Vec<Subscriber<()>>> {
    // One subscriber per follower rather than one wildcard: a sample on a key the receiver has
    // declared is routed from a cached route; a wildcard leaves Zenoh matching each command
    // against every resource, O(N) per command and O(N^2) per step.
    let mut subscribers = Vec::with_capacity(followers + 2);
    for vehicle in 1..=followers {
        subscribers.push(commands(session, keys, vehicle, tx.clone())?);
    }
    subscribers.push(claims(session, keys, tx.clone())?);
    subscribers.push(observers(session, keys, tx)?);
    Ok(subscribers)
}

/// Follower `vehicle`'s commands, decoded in the callback.
fn commands(
    session: &Session,
    keys: &Keys,
    vehicle: usize,
    tx: Sender<Incoming>,
) -> anyhow::Result<Subscriber<()>> {
    session
        .declare_subscriber(keys.lockstep(vehicle, Topic::Command))
        .callback(move |s| {
            let msg = match wire::decode_command(&s.payload().to_bytes()) {
                Ok(command) => Incoming::Command(Arrived {
                    vehicle,
                    command,
                    secret: secret_of(&s),
                }),
                Err(reason) => Incoming::Rejected {
                    key: s.key_expr().as_str().to_string(),
                    reason,
                },
            };
            let _ = tx.send(msg);
        })
        .wait()
        .map_err(zerr("subscribing to commands"))
}

/// The controllers' claim tokens, those already declared included.
fn claims(session: &Session, keys: &Keys, tx: Sender<Incoming>) -> anyhow::Result<Subscriber<()>> {
    let k = keys.clone();
    session
        .liveliness()
        .declare_subscriber(keys.every_claim())
        .history(true)
        .callback(move |s| {
            let key = s.key_expr().as_str().to_string();
            if let Some((vehicle, claim)) = k.parse_claim(&key) {
                let alive = s.kind() == SampleKind::Put;
                let _ = tx.send(Incoming::Claim {
                    key,
                    vehicle,
                    claim,
                    alive,
                });
            }
        })
        .wait()
        .map_err(zerr("subscribing to controllers' liveliness"))
}

/// The observers' liveliness tokens, those already declared included.
fn observers(
    session: &Session,
    keys: &Keys,
    tx: Sender<Incoming>,
) -> anyhow::Result<Subscriber<()>> {
    session
        .liveliness()
        .declare_subscriber(keys.observers())
        .history(true)
        .callback(move |s| {
            let _ = tx.send(Incoming::Observer {
                key: s.key_expr().as_str().to_string(),
                alive: s.kind() == SampleKind::Put,
            });
        })
        .wait()
        .map_err(zerr("subscribing to observers' liveliness"))
}
