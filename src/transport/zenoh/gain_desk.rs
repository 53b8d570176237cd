//! Gain requests that no controller of ours answers, answered by the bridge: a follower driven by
//! SUMO's CC model gets a refusal at a step boundary (one per step, queued and bounded as on a
//! controller, and recorded as a refused edit); a key naming no follower is refused at once.
//! Replies are dropped rather than wait for an operator that does not read: the run never waits.

use std::sync::{Arc, Mutex};

use zenoh::pubsub::Subscriber;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::{Session, Wait};

use super::keys::Keys;
use super::wire::{self, GainReply};
use crate::core::{Command, GainEdit};
use crate::onboard::requests::{in_world_reason, GainRequests};

struct Desk {
    session: Session,
    keys: Keys,
    /// Whether follower i (index i - 1) has a controller of ours, which answers it.
    hosted: Vec<bool>,
    /// Per follower driven inside the world (index i - 1), its waiting requests.
    queues: Vec<GainRequests>,
    /// Requests refused because they name no follower.
    unknown: u64,
    buf: Vec<u8>,
}

impl Desk {
    fn reply(&mut self, reply: &GainReply) {
        wire::encode(reply, &mut self.buf);
        let sent = self
            .session
            .put(self.keys.gain_reply(reply.vehicle), self.buf.clone())
            .congestion_control(CongestionControl::Drop)
            .priority(Priority::Data)
            .wait();
        if let Err(e) = sent {
            eprintln!("zenoh bridge: answering a gain request: {e}");
        }
    }

    fn on_request(&mut self, vehicle: usize, bytes: &[u8]) {
        let n = self.hosted.len();
        let known = (1..=n).contains(&vehicle);
        if known && self.hosted[vehicle - 1] {
            return;
        }
        let request = wire::decode_gain_request(bytes);
        let queued = match (&request, known) {
            (_, false) => {
                self.unknown += 1;
                Err(format!(
                    "there is no follower {vehicle} in platoon '{}': followers are 1..={n}",
                    self.keys.name()
                ))
            }
            (Ok(r), true) => self.queues[vehicle - 1].push(vehicle, r.gain, r.value),
            (Err(e), true) => Err(e.clone()),
        };
        if let Err(reason) = queued {
            let r = request.ok();
            self.reply(&GainReply {
                vehicle,
                gain: r.map(|r| r.gain),
                value: r.map(|r| r.value),
                step: None,
                accepted: false,
                reason: Some(reason),
            });
        }
    }
}

/// The bridge's answers to gain requests that no controller of ours takes.
pub struct GainDesk {
    desk: Arc<Mutex<Desk>>,
    _subscriber: Subscriber<()>,
}

impl GainDesk {
    /// Subscribes to every gain request of platoon `keys`; `hosted[i - 1]`: follower i has a controller.
    pub fn open(session: &Session, keys: &Keys, hosted: &[bool]) -> anyhow::Result<Self> {
        let desk = Arc::new(Mutex::new(Desk {
            session: session.clone(),
            keys: keys.clone(),
            hosted: hosted.to_vec(),
            queues: vec![GainRequests::default(); hosted.len()],
            unknown: 0,
            buf: Vec::with_capacity(256),
        }));
        let (d, k) = (desk.clone(), keys.clone());
        let subscriber = session
            .declare_subscriber(keys.every_gain())
            .callback(move |s| {
                if let Some(vehicle) = k.parse_gain(s.key_expr().as_str()) {
                    let mut d = d.lock().unwrap_or_else(|p| p.into_inner());
                    d.on_request(vehicle, &s.payload().to_bytes());
                }
            })
            .wait()
            .map_err(|e| anyhow::anyhow!("subscribing to gain requests: {e}"))?;
        Ok(Self {
            desk,
            _subscriber: subscriber,
        })
    }

    /// At step `seq`: each follower driven inside the world refuses its oldest request, in its
    /// placeholder command (index i - 1) with the requests refused for a full queue since.
    pub fn at_step(&self, seq: u64, commands: &mut [Command]) {
        let mut d = self.desk.lock().unwrap_or_else(|p| p.into_inner());
        for (i, c) in commands.iter_mut().enumerate() {
            if d.hosted[i] {
                continue;
            }
            c.gain_requests_overflowed += d.queues[i].take_overflowed();
            let Some((gain, value)) = d.queues[i].pop() else {
                continue;
            };
            c.gain_edit = Some(GainEdit {
                gain,
                value,
                accepted: false,
            });
            d.reply(&GainReply {
                vehicle: i + 1,
                gain: Some(gain),
                value: Some(value),
                step: Some(seq),
                accepted: false,
                reason: Some(in_world_reason(i + 1)),
            });
        }
    }

    /// Requests refused because they named no follower.
    pub fn unknown_followers(&self) -> u64 {
        self.desk.lock().unwrap_or_else(|p| p.into_inner()).unknown
    }
}
