//! A controller node's shared state: its hosted followers (slots) and what the subscriber callbacks
//! do with each measurement, broadcast, gain request and run status. A follower steps when its
//! step-k measurement and the step-(k-1) broadcasts it reads are in; then its broadcast and
//! command go out.

use std::sync::Mutex;

use zenoh::key_expr::KeyExpr;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::Locality;
use zenoh::{Session, Wait};

use crate::core::{Link, Measurement, V2v, V2vUse};
use crate::onboard::Onboard;
use crate::transport::zenoh::copies::Copy;
use crate::transport::zenoh::keys::{Keys, Topic};
use crate::transport::zenoh::signing::{self, Signer};
use crate::transport::zenoh::{wire, zerr};
use crate::transport::RunState;

/// The last two broadcasts of one sender, by step parity: step k needs k - 1 while k may already be in.
#[derive(Clone, Copy, Default)]
struct Heard([Option<V2v>; 2]);

impl Heard {
    fn put(&mut self, v: V2v) {
        self.0[(v.seq % 2) as usize] = Some(v);
    }

    /// The broadcast sent at step `k - 1`: Ok(None) at step 0, Err(()) while it is not in yet.
    fn for_step(&self, k: u64) -> Result<Option<V2v>, ()> {
        let Some(prev) = k.checked_sub(1) else {
            return Ok(None);
        };
        match self.0[(prev % 2) as usize] {
            Some(v) if v.seq == prev => Ok(Some(v)),
            _ => Err(()),
        }
    }
}

/// One hosted follower.
pub(super) struct Slot {
    vehicle: u32,
    pub(super) onboard: Onboard,
    pub(super) v2v: V2vUse,
    command_key: KeyExpr<'static>,
    /// Where this follower's own broadcast goes, and its observers' copy, when the platoon's radio is on.
    broadcast_key: Option<(KeyExpr<'static>, Copy)>,
    /// Whether a follower of another process reads this follower's broadcast: then it goes
    /// through Zenoh, signed.
    read_elsewhere: bool,
    /// Where the answers to gain requests go (an observers' key: the operator reads it there).
    reply: Copy,
    measurement: Option<(Measurement, Option<Link>)>,
    /// What it heard from each sender ahead of it (index: the sender, 0 the leader).
    heard: Vec<Heard>,
    /// The last step answered: a measurement for it or an earlier one is out of order.
    answered: Option<u64>,
}

pub(super) struct State {
    session: Session,
    pub(super) slots: Vec<Slot>,
    /// The step the node is answering, and how many of its followers have answered it.
    step: u64,
    answered_in_step: usize,
    pub(super) commands_sent: u64,
    pub(super) rejected: u64,
    buf: Vec<u8>,
    /// Broadcasts between followers of this node, delivered directly: (sender, receiving slot).
    pub(super) local_links: Vec<(u32, usize)>,
    /// Attached to every command: only this session knows it; its claims carry its digest.
    secret: zenoh::bytes::ZBytes,
    /// Signs the broadcasts that go through Zenoh; its claims carry the verifying key.
    signer: Signer,
    /// Vehicle j's broadcasts' verifying key (index j), from the bridge's "running" status.
    senders: Vec<Option<ed25519_dalek::VerifyingKey>>,
    /// Per sender, the last broadcast and signature that verified: every slot that reads it
    /// hears the same sample, and one check is enough.
    verified: Vec<Option<(Vec<u8>, Vec<u8>)>>,
    pub(super) forged: u64,
}

impl State {
    pub(super) fn reject(&mut self, key: &str, reason: &str) {
        self.rejected += 1;
        if self.rejected <= 5 {
            eprintln!("zenoh controllers: rejected a message on {key}: {reason}");
        }
    }

    pub(super) fn on_measurement(&mut self, j: usize, key: &str, bytes: &[u8]) {
        let (m, link) = match wire::decode_step(bytes) {
            Ok(step) => step,
            Err(e) => return self.reject(key, &e),
        };
        // Only the next step's measurement: one for any other step is not this exchange's.
        let expected = self.slots[j].answered.map_or(0, |a| a + 1);
        if m.seq != expected {
            return self.reject(
                key,
                &format!(
                    "measurement for step {} while step {expected} is due",
                    m.seq
                ),
            );
        }
        let v = self.slots[j].vehicle;
        if let Some(l) = link.filter(|l| l.v2v_from >= v || l.v2v_leader >= v) {
            let why = format!(
                "link's V2V senders {} and {} are not both ahead",
                l.v2v_from, l.v2v_leader
            );
            return self.reject(key, &why);
        }
        self.slots[j].measurement = Some((m, link));
        self.try_step(j);
    }

    pub(super) fn on_v2v(
        &mut self,
        j: usize,
        from: u32,
        key: &str,
        bytes: &[u8],
        signature: Option<&[u8]>,
    ) {
        if let Err(why) = self.signed_by(from as usize, bytes, signature) {
            self.forged += 1;
            return self.reject(key, &why);
        }
        let v = match wire::decode_v2v(bytes) {
            Ok(v) => v,
            Err(e) => return self.reject(key, &e),
        };
        if v.vehicle != from {
            return self.reject(
                key,
                &format!("broadcast claims to be vehicle {}", v.vehicle),
            );
        }
        self.hear(j, key, v);
    }

    /// Whether `bytes` carry vehicle `from`'s signature, under the key the bridge named for it.
    fn signed_by(
        &mut self,
        from: usize,
        bytes: &[u8],
        signature: Option<&[u8]>,
    ) -> Result<(), String> {
        let Some(signature) = signature else {
            return Err(
                "an unsigned broadcast (another process with the controller login?)".into(),
            );
        };
        if let Some(Some((b, s))) = self.verified.get(from) {
            if b == bytes && s == signature {
                return Ok(());
            }
        }
        let Some(Some(key)) = self.senders.get(from) else {
            return Err(format!(
                "a broadcast before the bridge named vehicle {from}'s sender"
            ));
        };
        if !signing::verifies(key, bytes, signature) {
            return Err(format!("a broadcast without vehicle {from}'s sender's signature (another process with the controller login?)"));
        }
        if let Some(slot) = self.verified.get_mut(from) {
            *slot = Some((bytes.to_vec(), signature.to_vec()));
        }
        Ok(())
    }

    /// Takes the senders' verifying keys from the bridge's "running" status.
    pub(super) fn on_status(&mut self, status: &wire::RunStatus) {
        if status.state == RunState::Running && !status.senders.is_empty() {
            self.senders = status
                .senders
                .iter()
                .map(|k| signing::verifying_key(k))
                .collect();
        }
    }

    fn hear(&mut self, j: usize, key: &str, v: V2v) {
        let slot = &mut self.slots[j];
        if slot.answered.is_some_and(|a| v.seq < a) {
            return self.reject(key, &format!("broadcast of step {} is stale", v.seq));
        }
        if let Some(h) = slot.heard.get_mut(v.vehicle as usize) {
            h.put(v);
        }
        self.try_step(j);
    }

    fn try_step(&mut self, j: usize) {
        let s = &mut self.slots[j];
        let Some((m, link)) = s.measurement else {
            return;
        };
        let heard = |from: usize, wanted: bool| {
            if wanted {
                s.heard[from].for_step(m.seq)
            } else {
                Ok(None)
            }
        };
        let ahead = link.map_or(s.vehicle - 1, |l| l.v2v_from) as usize;
        let head = link.map_or(0, |l| l.v2v_leader) as usize;
        let (Ok(predecessor), Ok(leader)) = (
            heard(ahead, s.v2v.predecessor()),
            heard(head, s.v2v.leader()),
        ) else {
            return;
        };
        let command = s.onboard.step(&m, link.as_ref(), predecessor, leader);
        if let Some((edit, reason)) = s.onboard.take_answer() {
            let reply = wire::GainReply {
                vehicle: s.vehicle as usize,
                gain: Some(edit.gain),
                value: Some(edit.value),
                step: Some(m.seq),
                accepted: edit.accepted,
                reason,
            };
            self.reply(j, &reply);
        }
        let s = &mut self.slots[j];
        s.measurement = None;
        s.answered = Some(m.seq);
        if m.seq != self.step || self.answered_in_step == 0 {
            self.step = m.seq;
            self.answered_in_step = 0;
        }
        self.answered_in_step += 1;
        let express = self.answered_in_step == self.slots.len();
        let slot = &self.slots[j];
        if let Some((key, copy)) = &slot.broadcast_key {
            let b = V2v::of_follower(slot.vehicle, &m, &command);
            wire::encode(&b, &mut self.buf);
            // Other processes through Zenoh, signed; this node's own followers directly (a local
            // put would call back into this locked state).
            if slot.read_elsewhere {
                let signature = self.signer.sign(&self.buf);
                self.publish(key, false, Locality::Remote, Some(signature));
            }
            if let Err(e) = copy.put(&self.buf) {
                eprintln!("zenoh controllers: {e:#}");
            }
            let links: Vec<usize> = self
                .local_links
                .iter()
                .filter(|l| l.0 == b.vehicle)
                .map(|l| l.1)
                .collect();
            for r in links {
                self.hear(r, "(this node)", b);
            }
        }
        wire::encode(&command, &mut self.buf);
        let secret = Some(self.secret.clone());
        if self.publish(&self.slots[j].command_key, express, Locality::Any, secret) {
            self.commands_sent += 1;
        }
    }

    /// A gain request for slot j: queued for its next step, or answered at once when unreadable
    /// or when too many are waiting.
    pub(super) fn on_gain(&mut self, j: usize, bytes: &[u8]) {
        let vehicle = self.slots[j].vehicle as usize;
        let refuse = |gain, value, reason: String| wire::GainReply {
            vehicle,
            gain,
            value,
            step: None,
            accepted: false,
            reason: Some(reason),
        };
        let reply = match wire::decode_gain_request(bytes) {
            Ok(r) => match self.slots[j].onboard.request(vehicle, r.gain, r.value) {
                Ok(()) => return,
                Err(e) => refuse(Some(r.gain), Some(r.value), e),
            },
            Err(e) => refuse(None, None, e),
        };
        self.reply(j, &reply);
    }

    /// Dropped rather than wait: a blocking put inside a callback stalls this session's
    /// receiving, and a flood of requests then deadlocks it (seen at about 1000 requests).
    fn reply(&mut self, j: usize, reply: &wire::GainReply) {
        wire::encode(reply, &mut self.buf);
        if let Err(e) = self.slots[j].reply.put(&self.buf) {
            eprintln!("zenoh controllers: {e:#}");
        }
    }

    /// Puts the encoded buffer on `key`; false (and a message) when Zenoh refuses.
    fn publish(
        &self,
        key: &KeyExpr<'static>,
        express: bool,
        to: Locality,
        attachment: Option<zenoh::bytes::ZBytes>,
    ) -> bool {
        let sent = self
            .session
            .put(key, self.buf.clone())
            .congestion_control(CongestionControl::Block)
            .priority(Priority::RealTime)
            .express(express)
            .allowed_destination(to)
            .attachment(attachment)
            .wait();
        match sent {
            Ok(()) => true,
            Err(e) => {
                eprintln!("zenoh controllers: publishing on {key}: {e}");
                false
            }
        }
    }
}

impl Slot {
    /// Follower `v`'s slot: its command key, and its broadcast's key and copy with the radio on.
    pub(super) fn declare(
        session: &Session,
        keys: &Keys,
        v: usize,
        onboard: Onboard,
        radio_on: bool,
        read_elsewhere: bool,
    ) -> anyhow::Result<Self> {
        let declare = |key: String, what: &'static str| {
            session.declare_keyexpr(key).wait().map_err(zerr(what))
        };
        let broadcast_key = if radio_on {
            Some((
                declare(keys.lockstep(v, Topic::V2v), "declaring a V2V key")?,
                Copy::declare_always(session, keys.vehicle(v, Topic::V2v))?,
            ))
        } else {
            None
        };
        Ok(Self {
            vehicle: v as u32,
            v2v: onboard.v2v_use(),
            onboard,
            command_key: declare(keys.lockstep(v, Topic::Command), "declaring a command key")?,
            broadcast_key,
            read_elsewhere,
            reply: Copy::declare_always(session, keys.gain_reply(v))?,
            measurement: None,
            heard: vec![Heard::default(); v],
            answered: None,
        })
    }
}

impl State {
    /// Nothing answered yet, for `slots` of a platoon of `n` followers.
    pub(super) fn new(
        session: &Session,
        slots: Vec<Slot>,
        secret: &str,
        signer: Signer,
        n: usize,
    ) -> Self {
        Self {
            session: session.clone(),
            slots,
            step: 0,
            answered_in_step: 0,
            commands_sent: 0,
            rejected: 0,
            buf: Vec::with_capacity(256),
            local_links: Vec::new(),
            secret: secret.to_string().into_bytes().into(),
            signer,
            senders: Vec::new(),
            verified: vec![None; n + 1],
            forged: 0,
        }
    }
}

/// The shared state, whoever panicked while holding it.
pub(super) fn lock(state: &Mutex<State>) -> std::sync::MutexGuard<'_, State> {
    state.lock().unwrap_or_else(|p| p.into_inner())
}
