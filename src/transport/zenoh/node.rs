//! A controller node: hosts some followers' controllers and answers each measurement with a command.
//!
//! The controllers step inside the subscriber callbacks (no thread hop): a follower steps when its
//! step-k measurement is in and, for V2V laws, the step-(k-1) broadcasts of the vehicles it reads
//! (one control period of latency, as on every transport). Each follower then publishes its own
//! broadcast on `platoon/<p>/@lockstep/<i>/v2v` (and its observers' copy) and its command, with
//! its claim's secret attached; the node's last command of a step is sent express, which flushes
//! the step's messages in one batch. A broadcast that another process reads is signed, and one
//! heard from another process counts only under its sender's signature (`signing`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use zenoh::key_expr::KeyExpr;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::{Locality, SampleKind};
use zenoh::{Session, Wait};

use super::copies::Copy;
use super::keys::{self, Claim, Keys, Topic};
use super::signing::{self, Signer};
use super::wire;
use super::{Role, ZenohArgs};
use crate::core::{Link, Measurement, V2v, V2vUse};
use crate::onboard::Onboard;
use crate::scenario::Scenario;

/// What a node did over a run.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct NodeReport {
    /// Follower numbers served.
    pub vehicles: Vec<usize>,
    /// Commands published.
    pub commands_sent: u64,
    /// Measurements or V2V messages that failed to decode or were out of order, never used.
    pub rejected_messages: u64,
    /// Of those, broadcasts without their sender's signature (another process with the login?).
    pub forged_broadcasts: u64,
    /// The run status that ended the node: "finished", "failed", "refused" or "stopped" (by the stop flag).
    pub run_status: String,
    /// The bridge's reason, when it gave one (a refused claim, say).
    pub reason: Option<String>,
    /// This node's Zenoh session id, as its claims name it.
    pub zid: String,
    /// Event-triggered observer updates per served follower.
    pub triggers: Vec<u64>,
}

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
struct Slot {
    vehicle: u32,
    onboard: Onboard,
    v2v: V2vUse,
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

struct State {
    session: Session,
    slots: Vec<Slot>,
    /// The step the node is answering, and how many of its followers have answered it.
    step: u64,
    answered_in_step: usize,
    commands_sent: u64,
    rejected: u64,
    buf: Vec<u8>,
    /// Broadcasts between followers of this node, delivered directly: (sender, receiving slot).
    local_links: Vec<(u32, usize)>,
    /// Attached to every command: only this session knows it; its claims carry its digest.
    secret: zenoh::bytes::ZBytes,
    /// Signs the broadcasts that go through Zenoh; its claims carry the verifying key.
    signer: Signer,
    /// Vehicle j's broadcasts' verifying key (index j), from the bridge's "running" status.
    senders: Vec<Option<ed25519_dalek::VerifyingKey>>,
    /// Per sender, the last broadcast and signature that verified: every slot that reads it
    /// hears the same sample, and one check is enough.
    verified: Vec<Option<(Vec<u8>, Vec<u8>)>>,
    forged: u64,
}

impl State {
    fn reject(&mut self, key: &str, reason: &str) {
        self.rejected += 1;
        if self.rejected <= 5 {
            eprintln!("zenoh controllers: rejected a message on {key}: {reason}");
        }
    }

    fn on_measurement(&mut self, j: usize, key: &str, bytes: &[u8]) {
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

    fn on_v2v(&mut self, j: usize, from: u32, key: &str, bytes: &[u8], signature: Option<&[u8]>) {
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
    fn on_status(&mut self, status: &wire::RunStatus) {
        if status.state == "running" && !status.senders.is_empty() {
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
    fn on_gain(&mut self, j: usize, bytes: &[u8]) {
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

/// Events the node's serving loop waits for.
enum Event {
    Status(Result<wire::RunStatus, String>),
    Bridge(bool),
}

/// The senders follower `v`'s law may read: the leader and its predecessor, or in a platoon
/// that changes, every vehicle ahead of it (the nearest member ahead, the head of its part).
fn senders(v2v: V2vUse, v: usize, changing: bool) -> Vec<usize> {
    if v2v == V2vUse::None {
        return Vec::new();
    }
    if changing {
        return (0..v).collect();
    }
    let mut from = Vec::new();
    if v2v.leader() {
        from.push(0);
    }
    if v2v.predecessor() {
        from.push(v - 1);
    }
    from.dedup();
    from
}

/// Hosts one or more followers' controllers (`crate::assemble::onboard(&scenario)[i - 1]` for follower i).
pub struct ControllerNode {
    session: Session,
    keys: Keys,
    state: Arc<Mutex<State>>,
    events: mpsc::Receiver<Event>,
    vehicles: Vec<usize>,
    zid: String,
    startup_timeout: Duration,
    _subscribers: Vec<Subscriber<()>>,
    _tokens: Vec<LivelinessToken>,
}

impl ControllerNode {
    /// Opens the session, subscribes for `vehicles` (follower numbers 1..=N) and declares their liveliness.
    pub fn open(args: &ZenohArgs, scenario: &Scenario, vehicles: &[usize]) -> anyhow::Result<Self> {
        let n = scenario.follower_count();
        anyhow::ensure!(!vehicles.is_empty(), "no vehicles to control");
        let mut seen = vec![false; n + 1];
        for &v in vehicles {
            anyhow::ensure!(
                (1..=n).contains(&v),
                "vehicle {v} is not a follower of this scenario (followers are 1..={n})"
            );
            anyhow::ensure!(!seen[v], "vehicle {v} is listed twice");
            seen[v] = true;
        }
        let keys = args.keys(scenario)?;
        let session = args.open(Role::Controllers, &keys)?.session;
        let zid = session.zid().to_string();
        let fingerprint = scenario.fingerprint();
        // Only this session knows it: its commands carry it, its claims its digest.
        let secret = keys::new_secret();
        let zerr = |what: &'static str| move |e: zenoh::Error| anyhow::anyhow!("{what}: {e}");
        let mut all = crate::assemble::onboard(scenario);
        let radio_on = scenario.radio_on();
        // In a platoon that changes, the nearest member ahead may be any vehicle ahead.
        let changing = !scenario.file.manoeuvres.is_empty();
        let read_elsewhere = |v: usize| {
            all.iter().enumerate().any(|(k, o)| {
                let u = k + 1;
                !vehicles.contains(&u)
                    && o.as_ref()
                        .is_some_and(|o| senders(o.v2v_use(), u, changing).contains(&v))
            })
        };
        let elsewhere: Vec<bool> = vehicles.iter().map(|&v| read_elsewhere(v)).collect();
        let signer = Signer::new();
        let mut slots = Vec::with_capacity(vehicles.len());
        for (&v, &read_elsewhere) in vehicles.iter().zip(&elsewhere) {
            let Some(onboard) = all[v - 1].take() else {
                anyhow::bail!(
                    "follower {v}'s law runs inside SUMO (sumo_cc): there is no controller to host"
                );
            };
            slots.push(Slot {
                vehicle: v as u32,
                v2v: onboard.v2v_use(),
                onboard,
                command_key: session
                    .declare_keyexpr(keys.lockstep(v, Topic::Command))
                    .wait()
                    .map_err(zerr("declaring a command key"))?,
                broadcast_key: if radio_on {
                    Some((
                        session
                            .declare_keyexpr(keys.lockstep(v, Topic::V2v))
                            .wait()
                            .map_err(zerr("declaring a V2V key"))?,
                        Copy::declare_always(&session, keys.vehicle(v, Topic::V2v))?,
                    ))
                } else {
                    None
                },
                read_elsewhere,
                reply: Copy::declare_always(&session, keys.gain_reply(v))?,
                measurement: None,
                heard: vec![Heard::default(); v],
                answered: None,
            });
        }
        let uses: Vec<V2vUse> = slots.iter().map(|s| s.v2v).collect();
        let broadcast_key = signer.public_hex();
        let state = Arc::new(Mutex::new(State {
            session: session.clone(),
            slots,
            step: 0,
            answered_in_step: 0,
            commands_sent: 0,
            rejected: 0,
            buf: Vec::with_capacity(256),
            local_links: Vec::new(),
            secret: secret.clone().into_bytes().into(),
            signer,
            senders: Vec::new(),
            verified: vec![None; n + 1],
            forged: 0,
        }));
        let (tx, events) = mpsc::channel();
        let mut subscribers = Vec::new();
        for (j, &v) in vehicles.iter().enumerate() {
            let st = state.clone();
            subscribers.push(
                session
                    .declare_subscriber(keys.lockstep(v, Topic::Measurement))
                    .callback(move |s| {
                        let mut st = st.lock().unwrap_or_else(|p| p.into_inner());
                        st.on_measurement(j, s.key_expr().as_str(), &s.payload().to_bytes());
                    })
                    .wait()
                    .map_err(zerr("subscribing to measurements"))?,
            );
            let st = state.clone();
            subscribers.push(
                session
                    .declare_subscriber(keys.gain(v))
                    .callback(move |s| {
                        let mut st = st.lock().unwrap_or_else(|p| p.into_inner());
                        st.on_gain(j, &s.payload().to_bytes());
                    })
                    .wait()
                    .map_err(zerr("subscribing to gain requests"))?,
            );
            for from in senders(uses[j], v, changing) {
                if vehicles.contains(&from) {
                    let mut st = state.lock().unwrap_or_else(|p| p.into_inner());
                    st.local_links.push((from as u32, j));
                    continue;
                }
                let st = state.clone();
                subscribers.push(
                    session
                        .declare_subscriber(keys.lockstep(from, Topic::V2v))
                        .callback(move |s| {
                            let mut st = st.lock().unwrap_or_else(|p| p.into_inner());
                            let (key, bytes) = (s.key_expr().as_str(), s.payload().to_bytes());
                            let signature = s.attachment().map(|a| a.to_bytes());
                            st.on_v2v(j, from as u32, key, &bytes, signature.as_deref());
                        })
                        .wait()
                        .map_err(zerr("subscribing to V2V"))?,
                );
            }
        }
        let (t, st) = (tx.clone(), state.clone());
        subscribers.push(
            session
                .declare_subscriber(keys.lockstep_status())
                .callback(move |s| {
                    let status = wire::decode_status(&s.payload().to_bytes());
                    // Here, not in the serving loop: it comes before step 0's first broadcast.
                    if let Ok(status) = &status {
                        st.lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .on_status(status);
                    }
                    let _ = t.send(Event::Status(status));
                })
                .wait()
                .map_err(zerr("subscribing to the run status"))?,
        );
        subscribers.push(
            session
                .liveliness()
                .declare_subscriber(keys.bridge())
                .history(true)
                .callback(move |s| {
                    let _ = tx.send(Event::Bridge(s.kind() == SampleKind::Put));
                })
                .wait()
                .map_err(zerr("subscribing to the bridge's liveliness"))?,
        );
        // Tokens last: a bridge that sees them can rely on the subscribers above.
        let tokens = vehicles
            .iter()
            .map(|&v| {
                session
                    .liveliness()
                    .declare_token(keys.claim(
                        v,
                        &Claim {
                            fingerprint: fingerprint.clone(),
                            zid: zid.clone(),
                            digest: keys::digest(&secret),
                            broadcast_key: broadcast_key.clone(),
                        },
                    ))
                    .wait()
                    .map_err(zerr("declaring a controller's liveliness"))
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(Self {
            session,
            keys,
            state,
            events,
            vehicles: vehicles.to_vec(),
            zid,
            startup_timeout: args.startup_timeout()?,
            _subscribers: subscribers,
            _tokens: tokens,
        })
    }

    /// This node's Zenoh session id, as its claims name it.
    pub fn zid(&self) -> &str {
        &self.zid
    }

    /// Serves until the run status says finished, failed or refused, or `stop` is set.
    ///
    /// Errors when no bridge appears within the start-up timeout or the bridge disappears mid-run.
    pub fn serve(self, stop: Arc<AtomicBool>) -> anyhow::Result<NodeReport> {
        let started = Instant::now();
        let mut bridge_seen = false;
        let final_status = loop {
            if stop.load(Ordering::Relaxed) {
                break ("stopped".to_string(), None);
            }
            if !bridge_seen && started.elapsed() > self.startup_timeout {
                anyhow::bail!(
                    "no bridge for platoon '{}' within {:.1} s (is `platoon bridge`/`platoon sim --external-controllers` running, and do the endpoints match?)",
                    self.keys.prefix().trim_start_matches("platoon/"),
                    self.startup_timeout.as_secs_f64()
                );
            }
            match self.events.recv_timeout(Duration::from_millis(100)) {
                Ok(Event::Status(Ok(s))) if is_final(&s.state) => break (s.state, s.reason),
                Ok(Event::Status(Ok(_))) => {}
                Ok(Event::Status(Err(e))) => {
                    let mut st = self.state.lock().unwrap_or_else(|p| p.into_inner());
                    st.reject(&self.keys.lockstep_status(), &e);
                }
                Ok(Event::Bridge(true)) => bridge_seen = true,
                Ok(Event::Bridge(false)) => {
                    // The final status and the token's end travel separately, and a token can
                    // flicker while peers re-route: give both a moment before calling it gone.
                    if let Some(s) = self.after_bridge_loss()? {
                        break (s.state, s.reason);
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    anyhow::bail!("the Zenoh session closed")
                }
            }
        };
        let (run_status, reason) = final_status;
        let report = {
            let st = self.state.lock().unwrap_or_else(|p| p.into_inner());
            NodeReport {
                vehicles: self.vehicles.clone(),
                commands_sent: st.commands_sent,
                rejected_messages: st.rejected,
                forged_broadcasts: st.forged,
                run_status,
                reason,
                zid: self.zid.clone(),
                triggers: st.slots.iter().map(|s| s.onboard.triggers()).collect(),
            }
        };
        Ok(report)
    }
}

/// Whether a run status ends the node's service.
fn is_final(state: &str) -> bool {
    matches!(state, "finished" | "failed" | "refused")
}

/// How long a controller node waits, once the bridge's token has gone, for its final status or return.
const BRIDGE_GRACE: Duration = Duration::from_secs(1);

impl ControllerNode {
    /// After the bridge's token went away: Some(status) if the run ended meanwhile, None if the
    /// bridge came back; an error if neither happened within the grace period.
    fn after_bridge_loss(&self) -> anyhow::Result<Option<wire::RunStatus>> {
        let until = Instant::now() + BRIDGE_GRACE;
        loop {
            let left = until.saturating_duration_since(Instant::now());
            match self.events.recv_timeout(left) {
                Ok(Event::Status(Ok(s))) if is_final(&s.state) => return Ok(Some(s)),
                Ok(Event::Bridge(true)) => return Ok(None),
                Ok(_) => {}
                Err(_) => anyhow::bail!(
                    "the bridge of platoon '{}' disappeared before the run finished",
                    self.keys.prefix().trim_start_matches("platoon/")
                ),
            }
        }
    }
}

impl Drop for ControllerNode {
    /// Closes the session: the callbacks hold it through the shared state, so dropping alone would not.
    fn drop(&mut self) {
        if let Err(e) = self.session.close().wait() {
            eprintln!("zenoh controllers: closing the session: {e}");
        }
    }
}
