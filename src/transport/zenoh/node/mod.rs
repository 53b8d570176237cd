//! A controller node: hosts some followers' controllers and answers each measurement with a command.
//!
//! The controllers step inside the subscriber callbacks (no thread hop): a follower steps when its
//! step-k measurement is in and, for V2V laws, the step-(k-1) broadcasts of the vehicles it reads
//! (one control period of latency, as on every transport). Each follower then publishes its own
//! broadcast on `platoon/<p>/@lockstep/<i>/v2v` (and its observers' copy) and its command, with
//! its claim's secret attached; the node's last command of a step is sent express, which flushes
//! the step's messages in one batch. A broadcast that another process reads is signed, and one
//! heard from another process counts only under its sender's signature (`signing`).
//!
//! Here the session, its subscribers and claims, and the serving loop; in `state` what the
//! callbacks do.

mod state;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use super::keys::{self, Claim, Keys, Topic};
use super::signing::Signer;
use super::wire;
use super::{zerr, Role, ZenohArgs};
use crate::core::V2vUse;
use crate::onboard::Onboard;
use crate::scenario::Scenario;
use crate::transport::RunState;
use state::{lock, Slot, State};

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
    /// The run status that ended the node; None when the stop flag stopped it.
    pub run_status: Option<RunState>,
    /// The bridge's reason, when it gave one (a refused claim, say).
    pub reason: Option<String>,
    /// This node's Zenoh session id, as its claims name it.
    pub zid: String,
    /// Event-triggered observer updates per served follower.
    pub triggers: Vec<u64>,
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

/// Checks that `vehicles` are distinct followers of a platoon of `n`.
fn check_vehicles(n: usize, vehicles: &[usize]) -> anyhow::Result<()> {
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
    Ok(())
}

/// One slot per hosted follower, with its keys declared.
fn declare_slots(
    session: &Session,
    keys: &Keys,
    scenario: &Scenario,
    vehicles: &[usize],
    changing: bool,
) -> anyhow::Result<Vec<Slot>> {
    let mut all = crate::assemble::onboard(scenario);
    // Whether a follower of another process reads vehicle v's broadcasts.
    let read_elsewhere = |all: &[Option<Onboard>], v: usize| {
        all.iter().enumerate().any(|(k, o)| {
            let u = k + 1;
            !vehicles.contains(&u)
                && o.as_ref()
                    .is_some_and(|o| senders(o.v2v_use(), u, changing).contains(&v))
        })
    };
    let elsewhere: Vec<bool> = vehicles.iter().map(|&v| read_elsewhere(&all, v)).collect();
    let mut slots = Vec::with_capacity(vehicles.len());
    for (&v, &read_elsewhere) in vehicles.iter().zip(&elsewhere) {
        let Some(onboard) = all[v - 1].take() else {
            anyhow::bail!(
                "follower {v}'s law runs inside SUMO (sumo_cc): there is no controller to host"
            );
        };
        let radio_on = scenario.radio_on();
        slots.push(Slot::declare(
            session,
            keys,
            v,
            onboard,
            radio_on,
            read_elsewhere,
        )?);
    }
    Ok(slots)
}

/// What a follower's subscribers are declared with: their callbacks step the shared state.
struct Wiring<'a> {
    session: &'a Session,
    keys: &'a Keys,
    state: &'a Arc<Mutex<State>>,
}

impl Wiring<'_> {
    /// Slot j's (follower v's) measurements and gain requests.
    fn follower(&self, j: usize, v: usize) -> anyhow::Result<[Subscriber<()>; 2]> {
        let st = self.state.clone();
        let measurements = self
            .session
            .declare_subscriber(self.keys.lockstep(v, Topic::Measurement))
            .callback(move |s| {
                lock(&st).on_measurement(j, s.key_expr().as_str(), &s.payload().to_bytes());
            })
            .wait()
            .map_err(zerr("subscribing to measurements"))?;
        let st = self.state.clone();
        let gains = self
            .session
            .declare_subscriber(self.keys.gain(v))
            .callback(move |s| lock(&st).on_gain(j, &s.payload().to_bytes()))
            .wait()
            .map_err(zerr("subscribing to gain requests"))?;
        Ok([measurements, gains])
    }

    /// Slot j's broadcasts from `senders`: through Zenoh from another process, directly from
    /// one of this node's `vehicles`.
    fn v2v(
        &self,
        j: usize,
        senders: &[usize],
        vehicles: &[usize],
    ) -> anyhow::Result<Vec<Subscriber<()>>> {
        let mut subscribers = Vec::new();
        for &from in senders {
            if vehicles.contains(&from) {
                lock(self.state).local_links.push((from as u32, j));
                continue;
            }
            let st = self.state.clone();
            subscribers.push(
                self.session
                    .declare_subscriber(self.keys.lockstep(from, Topic::V2v))
                    .callback(move |s| {
                        let mut st = lock(&st);
                        let (key, bytes) = (s.key_expr().as_str(), s.payload().to_bytes());
                        let signature = s.attachment().map(|a| a.to_bytes());
                        st.on_v2v(j, from as u32, key, &bytes, signature.as_deref());
                    })
                    .wait()
                    .map_err(zerr("subscribing to V2V"))?,
            );
        }
        Ok(subscribers)
    }
}

/// The run status and the bridge's liveliness, handed to the serving loop as events.
fn run_events(
    session: &Session,
    keys: &Keys,
    state: &Arc<Mutex<State>>,
    tx: mpsc::Sender<Event>,
) -> anyhow::Result<[Subscriber<()>; 2]> {
    let (t, st) = (tx.clone(), state.clone());
    let status = session
        .declare_subscriber(keys.lockstep_status())
        .callback(move |s| {
            let status = wire::decode_status(&s.payload().to_bytes());
            // Here, not in the serving loop: it comes before step 0's first broadcast.
            if let Ok(status) = &status {
                lock(&st).on_status(status);
            }
            let _ = t.send(Event::Status(status));
        })
        .wait()
        .map_err(zerr("subscribing to the run status"))?;
    let bridge = session
        .liveliness()
        .declare_subscriber(keys.bridge())
        .history(true)
        .callback(move |s| {
            let _ = tx.send(Event::Bridge(s.kind() == SampleKind::Put));
        })
        .wait()
        .map_err(zerr("subscribing to the bridge's liveliness"))?;
    Ok([status, bridge])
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
        check_vehicles(n, vehicles)?;
        let keys = args.keys(scenario)?;
        let session = args.open(Role::Controllers, &keys)?.session;
        let zid = session.zid().to_string();
        // Only this session knows it: its commands carry it, its claims its digest.
        let secret = keys::new_secret();
        // In a platoon that changes, the nearest member ahead may be any vehicle ahead.
        let changing = !scenario.sections.manoeuvres.is_empty();
        let slots = declare_slots(&session, &keys, scenario, vehicles, changing)?;
        let uses: Vec<V2vUse> = slots.iter().map(|s| s.v2v).collect();
        let signer = Signer::new();
        let claim = Claim {
            fingerprint: scenario.fingerprint(),
            zid: zid.clone(),
            digest: keys::digest(&secret),
            broadcast_key: signer.public_hex(),
        };
        let state = Arc::new(Mutex::new(State::new(&session, slots, &secret, signer, n)));
        let (tx, events) = mpsc::channel();
        let mut subscribers = Vec::new();
        for (j, &v) in vehicles.iter().enumerate() {
            let wiring = Wiring {
                session: &session,
                keys: &keys,
                state: &state,
            };
            subscribers.extend(wiring.follower(j, v)?);
            let senders = senders(uses[j], v, changing);
            subscribers.extend(wiring.v2v(j, &senders, vehicles)?);
        }
        subscribers.extend(run_events(&session, &keys, &state, tx)?);
        // Tokens last: a bridge that sees them can rely on the subscribers above.
        let tokens = vehicles
            .iter()
            .map(|&v| {
                session
                    .liveliness()
                    .declare_token(keys.claim(v, &claim))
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
                break (None, None);
            }
            if !bridge_seen && started.elapsed() > self.startup_timeout {
                anyhow::bail!(
                    "no bridge for platoon '{}' within {:.1} s (is `platoon bridge`/`platoon sim --external-controllers` running, and do the endpoints match?)",
                    self.keys.prefix().trim_start_matches("platoon/"),
                    self.startup_timeout.as_secs_f64()
                );
            }
            match self.events.recv_timeout(Duration::from_millis(100)) {
                Ok(Event::Status(Ok(s))) if s.state.is_final() => break (Some(s.state), s.reason),
                Ok(Event::Status(Ok(_))) => {}
                Ok(Event::Status(Err(e))) => {
                    let mut st = lock(&self.state);
                    st.reject(&self.keys.lockstep_status(), &e);
                }
                Ok(Event::Bridge(true)) => bridge_seen = true,
                Ok(Event::Bridge(false)) => {
                    // The final status and the token's end travel separately, and a token can
                    // flicker while peers re-route: give both a moment before calling it gone.
                    if let Some(s) = self.after_bridge_loss()? {
                        break (Some(s.state), s.reason);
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
            let st = lock(&self.state);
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
                Ok(Event::Status(Ok(s))) if s.state.is_final() => return Ok(Some(s)),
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
