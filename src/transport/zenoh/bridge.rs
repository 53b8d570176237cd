//! The bridge: the world's side of the Zenoh transport, in lock-step.
//!
//! Each step it publishes the leader's broadcast on its behalf (when the platoon's radio is on) and
//! every follower's measurement, the last one express so that the whole step leaves in one batch,
//! then waits once for all the commands. The followers' own broadcasts travel between the
//! controller nodes. A command that misses the deadline is replaced by the previous command with
//! status held_late.
//!
//! A command counts only with its follower's claim's secret attached: the one that hashes to the
//! digest in the claim token. Anything else under the controller login is rejected and counted, and a
//! second claim on a follower fails the run naming both sessions. Observers get copies of
//! the measurements, applied commands, broadcasts and status (`copies`), never the exchange itself.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use zenoh::key_expr::KeyExpr;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use super::copies::Copy;
use super::keys::{self, Claim, Keys, Topic};
use super::signing::Signer;
use super::waits::Waits;
use super::wire::{self, RunStatus};
use super::{Opened, Role, ZenohArgs};
use crate::core::{Command, CommandStatus};
use crate::scenario::Scenario;
use crate::transport::{Transport, TransportStats};
use crate::world::Sensed;

/// What the bridge's subscribers hand to the stepping thread.
enum Incoming {
    Command {
        vehicle: usize,
        command: Command,
        /// The secret attached to the command, if it has a secret's shape.
        secret: Option<Secret>,
    },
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

/// Rejections printed to stderr before the bridge falls silent about them (all are counted).
const REJECTIONS_SHOWN: u64 = 5;

/// A claim's secret as a command carries it: 32 hex characters.
type Secret = [u8; 32];

/// The secret attached to a sample, if it has the secret's shape.
fn secret_of(sample: &zenoh::sample::Sample) -> Option<Secret> {
    sample.attachment()?.to_bytes().as_ref().try_into().ok()
}

/// The bridge side of the Zenoh transport; one per run.
pub struct ZenohBridge {
    session: Session,
    keys: Keys,
    measurement_keys: Vec<KeyExpr<'static>>,
    /// Vehicle j's radio (index j) for the vehicles without a controller of ours: the leader and
    /// followers driven inside the world, published on their behalf when the platoon's radio is on.
    broadcast_keys: Vec<Option<(KeyExpr<'static>, Copy)>>,
    /// The observers' copies, per follower: measurements and applied commands.
    measurement_copies: Vec<Copy>,
    command_copies: Vec<Copy>,
    status_copy: Copy,
    /// Whether follower i (index i - 1) has a controller of ours; the others are driven inside the world.
    hosted: Vec<bool>,
    status_key: KeyExpr<'static>,
    live_key: KeyExpr<'static>,
    rx: mpsc::Receiver<Incoming>,
    _subscribers: Vec<Subscriber<()>>,
    _token: LivelinessToken,
    _issued: Option<super::credentials::Issued>,
    _private_dir: Option<tempfile::TempDir>,
    /// The scenario's fingerprint: a claim under another is refused.
    fingerprint: String,
    scenario_path: std::path::PathBuf,
    /// Per follower, the sessions that claim it and their claims.
    claimants: Vec<BTreeMap<String, Claim>>,
    /// Per follower, the secret whose digest matched its claim's.
    verified: Vec<Option<Secret>>,
    /// Why the run cannot start, once a claim was refused.
    refusal: Option<String>,
    alive: Vec<bool>,
    observers: BTreeSet<String>,
    wanted_observers: usize,
    deadline: Duration,
    startup_timeout: Duration,
    max_consecutive_late: u32,
    consecutive_late: Vec<u32>,
    /// The command last handed to the runner, per follower: what a late command holds.
    last: Vec<Command>,
    got: Vec<Option<Command>>,
    ready: bool,
    started: bool,
    steps_run: u64,
    steps_planned: u64,
    stats: TransportStats,
    buf: Vec<u8>,
    /// Answers gain requests for followers without a controller of ours.
    gains: super::gain_desk::GainDesk,
    /// Where the lock-step loop spends its time, observers' share apart.
    waits: Waits,
    wait_before_drop_us: u64,
    /// Signs the broadcasts sent on behalf of the leader and the followers driven in the world.
    signer: Signer,
}

fn zerr(what: &str) -> impl FnOnce(zenoh::Error) -> anyhow::Error + '_ {
    move |e| anyhow::anyhow!("{what}: {e}")
}

fn list(v: &[usize]) -> String {
    v.iter()
        .map(|i| i.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

impl ZenohBridge {
    /// Opens the session, declares the publishers' keys and the subscribers; does not wait.
    pub fn open(args: &ZenohArgs, scenario: &Scenario) -> anyhow::Result<Self> {
        let opened = args.open(Role::Bridge, &args.keys(scenario)?)?;
        Self::on(opened, args, scenario)
    }

    /// The bridge of `scenario`'s platoon on a session already open (several platoons' bridges
    /// may share one): declares the publishers' keys and the subscribers; does not wait.
    pub fn on(opened: Opened, args: &ZenohArgs, scenario: &Scenario) -> anyhow::Result<Self> {
        let keys = args.keys(scenario)?;
        let n = scenario.follower_count();
        let wait_before_drop_us = opened.wait_before_drop_us;
        let session = opened.session;
        let declare = |k: String| {
            session
                .declare_keyexpr(k)
                .wait()
                .map_err(zerr("declaring a key"))
        };
        let measurement_keys = (1..=n)
            .map(|i| declare(keys.lockstep(i, Topic::Measurement)))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let copies = |topic: Topic| {
            (1..=n)
                .map(|i| Copy::declare(&session, keys.vehicle(i, topic)))
                .collect::<anyhow::Result<Vec<_>>>()
        };
        let (measurement_copies, command_copies) =
            (copies(Topic::Measurement)?, copies(Topic::Command)?);
        let hosted: Vec<bool> = crate::assemble::controllers(scenario)
            .iter()
            .map(Option::is_some)
            .collect();
        let mut broadcast_keys = Vec::with_capacity(n + 1);
        for j in 0..=n {
            let world_side = j == 0 || !hosted[j - 1];
            broadcast_keys.push(if scenario.radio_on() && world_side {
                Some((
                    declare(keys.lockstep(j, Topic::V2v))?,
                    Copy::declare(&session, keys.vehicle(j, Topic::V2v))?,
                ))
            } else {
                None
            });
        }
        let status_key = declare(keys.lockstep_status())?;
        let status_copy = Copy::declare(&session, keys.status())?;
        let live_key = declare(keys.live())?;
        let (tx, rx) = mpsc::channel();

        // One subscriber per follower rather than one wildcard: a sample on a key the receiver has
        // declared is routed from a cached route; a wildcard leaves Zenoh matching each command
        // against every resource, O(N) per command and O(N^2) per step.
        let mut subscribers = Vec::with_capacity(n + 2);
        for vehicle in 1..=n {
            let t = tx.clone();
            subscribers.push(
                session
                    .declare_subscriber(keys.lockstep(vehicle, Topic::Command))
                    .callback(move |s| {
                        let msg = match wire::decode_command(&s.payload().to_bytes()) {
                            Ok(command) => Incoming::Command {
                                vehicle,
                                command,
                                secret: secret_of(&s),
                            },
                            Err(reason) => Incoming::Rejected {
                                key: s.key_expr().as_str().to_string(),
                                reason,
                            },
                        };
                        let _ = t.send(msg);
                    })
                    .wait()
                    .map_err(zerr("subscribing to commands"))?,
            );
        }
        let (k, t) = (keys.clone(), tx.clone());
        let controllers = session
            .liveliness()
            .declare_subscriber(keys.every_claim())
            .history(true)
            .callback(move |s| {
                let key = s.key_expr().as_str().to_string();
                if let Some((vehicle, claim)) = k.parse_claim(&key) {
                    let alive = s.kind() == SampleKind::Put;
                    let _ = t.send(Incoming::Claim {
                        key,
                        vehicle,
                        claim,
                        alive,
                    });
                }
            })
            .wait()
            .map_err(zerr("subscribing to controllers' liveliness"))?;
        let t = tx;
        let observers = session
            .liveliness()
            .declare_subscriber(keys.observers())
            .history(true)
            .callback(move |s| {
                let _ = t.send(Incoming::Observer {
                    key: s.key_expr().as_str().to_string(),
                    alive: s.kind() == SampleKind::Put,
                });
            })
            .wait()
            .map_err(zerr("subscribing to observers' liveliness"))?;
        subscribers.extend([controllers, observers]);
        let token = session
            .liveliness()
            .declare_token(keys.bridge())
            .wait()
            .map_err(zerr("declaring the bridge's liveliness"))?;
        let zero = Command {
            status: CommandStatus::HeldLate,
            ..Command::INITIAL
        };
        let gains = super::gain_desk::GainDesk::open(&session, &keys, &hosted)?;
        Ok(Self {
            session,
            keys,
            measurement_keys,
            broadcast_keys,
            measurement_copies,
            command_copies,
            status_copy,
            status_key,
            live_key,
            rx,
            _subscribers: subscribers,
            _token: token,
            _issued: opened.issued,
            _private_dir: None,
            fingerprint: scenario.fingerprint(),
            scenario_path: scenario.path.clone(),
            claimants: vec![BTreeMap::new(); n],
            verified: vec![None; n],
            refusal: None,
            alive: hosted.iter().map(|h| !h).collect(),
            hosted,
            observers: BTreeSet::new(),
            wanted_observers: args.wait_for_observers,
            deadline: args.deadline(),
            startup_timeout: args.startup_timeout()?,
            max_consecutive_late: args.max_consecutive_late,
            consecutive_late: vec![0; n],
            last: vec![zero; n],
            got: vec![None; n],
            ready: false,
            started: false,
            steps_run: 0,
            steps_planned: scenario.steps,
            stats: TransportStats::default(),
            buf: Vec::with_capacity(256),
            gains,
            waits: Waits::default(),
            wait_before_drop_us,
            signer: Signer::new(),
        })
    }

    /// Keeps `dir` (the in-process socket's) for as long as the bridge lives.
    pub fn keep(&mut self, dir: tempfile::TempDir) {
        self._private_dir = Some(dir);
    }

    /// The credential file this bridge wrote for its clients, when it listens on a network endpoint.
    pub fn credential_file(&self) -> Option<&Path> {
        self._issued.as_ref().map(|i| i.file.as_path())
    }

    /// The endpoints the session listens on, as the OS bound them (port 0 resolved).
    pub fn locators(&self) -> Vec<String> {
        self.session
            .info()
            .locators()
            .wait()
            .iter()
            .map(|l| l.to_string())
            .collect()
    }

    /// The platoon's key prefix, `platoon/<name>`.
    pub fn key_prefix(&self) -> &str {
        self.keys.prefix()
    }

    /// Waits for every follower's controller (and the observers asked for) to declare liveliness.
    pub fn wait_for_controllers(&mut self, timeout: Duration) -> anyhow::Result<()> {
        let until = Instant::now() + timeout;
        loop {
            // Every claim already in before deciding: a second one may be among them.
            while let Ok(msg) = self.rx.try_recv() {
                self.handle_idle(msg);
            }
            self.refused()?;
            let missing = self.missing_controllers();
            if missing.is_empty() && self.observers.len() >= self.wanted_observers {
                self.ready = true;
                return Ok(());
            }
            let left = until.saturating_duration_since(Instant::now());
            match self.rx.recv_timeout(left) {
                Ok(msg) => self.handle_idle(msg),
                Err(_) if !missing.is_empty() => anyhow::bail!(
                    "no controller for follower(s) {} of platoon '{}' within {:.1} s: start `platoon control <scenario>` (or check the --listen/--connect endpoints)",
                    list(&missing),
                    self.keys.prefix().trim_start_matches("platoon/"),
                    timeout.as_secs_f64()
                ),
                Err(_) => anyhow::bail!(
                    "{} of {} observer(s) on {} within {:.1} s (--wait-for-observers)",
                    self.observers.len(),
                    self.wanted_observers,
                    self.keys.observers(),
                    timeout.as_secs_f64()
                ),
            }
        }
    }

    fn missing_controllers(&self) -> Vec<usize> {
        (1..=self.alive.len())
            .filter(|&i| !self.alive[i - 1])
            .collect()
    }

    fn reject(&mut self, key: &str, reason: &str) {
        self.stats.rejected_messages += 1;
        if self.stats.rejected_messages <= REJECTIONS_SHOWN {
            eprintln!("zenoh bridge: rejected a message on {key}: {reason}");
        }
    }

    /// Brings every copy's matching up to date: an observer just declared itself.
    fn refresh_copies(&mut self) {
        let copies = self.measurement_copies.iter().chain(&self.command_copies);
        let broadcasts = self.broadcast_keys.iter().flatten().map(|(_, c)| c);
        self.waits.observers(|| {
            for c in copies.chain(broadcasts).chain([&self.status_copy]) {
                if let Err(e) = c.refresh() {
                    eprintln!("zenoh bridge: {e:#}");
                }
            }
        });
    }

    /// Rejects and counts a command for `vehicle` that is not on its claim's key.
    fn foreign(&mut self, vehicle: usize, seq: u64) {
        self.stats.foreign_commands += 1;
        self.reject(
            &self.keys.lockstep(vehicle, Topic::Command),
            &format!("a command for step {seq} without its claim's secret: not from the session that claims follower {vehicle} (another process with the controller login?)"),
        );
    }

    /// Handles a message outside a step's wait (start-up, finish): commands then are stale.
    fn handle_idle(&mut self, msg: Incoming) {
        match msg {
            Incoming::Command {
                vehicle,
                command,
                secret,
            } => {
                if self.hosted.get(vehicle - 1) == Some(&true) && !self.claimed(vehicle, &secret) {
                    self.foreign(vehicle, command.seq);
                } else {
                    self.reject(
                        &self.keys.lockstep(vehicle, Topic::Command),
                        &format!("command for step {} outside any step", command.seq),
                    );
                }
            }
            Incoming::Rejected { key, reason } => self.reject(&key, &reason),
            Incoming::Claim {
                key,
                vehicle,
                claim,
                alive,
            } => self.on_claim(&key, vehicle, claim, alive),
            Incoming::Observer { key, alive } => {
                if alive {
                    self.refresh_copies();
                    self.observers.insert(key);
                } else {
                    self.observers.remove(&key);
                }
            }
        }
    }

    /// Books a claim on follower `vehicle`; one that cannot be honoured sets the refusal.
    fn on_claim(&mut self, key: &str, vehicle: usize, claim: Option<Claim>, alive: bool) {
        let n = self.alive.len();
        let Some(claim) = claim else {
            return self.refuse(format!("a controller claims follower {vehicle} with the malformed token {key} (expected .../controller/<fingerprint>/<zenoh id>/<digest>/<verifying key>)"));
        };
        let zid = claim.zid.clone();
        if !(1..=n).contains(&vehicle) || !self.hosted[vehicle - 1] {
            if alive {
                self.refuse(format!("controller {zid} claims follower {vehicle}, which has no controller of ours (followers 1..={n}; sumo_cc followers run inside SUMO)"));
            }
            return;
        }
        let held = &mut self.claimants[vehicle - 1];
        if !alive {
            held.remove(&zid);
            self.alive[vehicle - 1] = !held.is_empty();
            self.verified[vehicle - 1] = None;
            return;
        }
        if held.contains_key(&zid) {
            return;
        }
        if claim.fingerprint != self.fingerprint {
            let fingerprint = claim.fingerprint.clone();
            held.insert(zid.clone(), claim);
            return self.refuse(format!(
                "controller {zid} claims follower {vehicle} with scenario fingerprint {fingerprint}, but this bridge runs {} (another scenario file, --law or program version)",
                self.fingerprint
            ));
        }
        let others: Vec<String> = held.keys().cloned().collect();
        held.insert(zid.clone(), claim);
        self.verified[vehicle - 1] = None;
        self.alive[vehicle - 1] = true;
        if let Some(first) = others.first() {
            let when = if self.started {
                "during the run"
            } else {
                "before step 0"
            };
            self.refuse(format!(
                "follower {vehicle} is claimed by two controllers {when}: {first} and {zid}"
            ));
        }
    }

    fn refuse(&mut self, reason: String) {
        if self.refusal.is_none() {
            self.refusal = Some(reason);
        }
    }

    /// The refusal as an error: bad input before step 0, a run failure after.
    fn refused(&mut self) -> anyhow::Result<()> {
        let Some(reason) = self.refusal.clone() else {
            return Ok(());
        };
        let _ = self.publish_status_because("refused", Some(reason.clone()));
        if self.started {
            anyhow::bail!("{reason}");
        }
        Err(crate::InputError::new(&self.scenario_path, "controllers", reason).into())
    }

    fn put(&self, key: &KeyExpr<'static>, payload: Vec<u8>, express: bool) -> anyhow::Result<()> {
        self.put_with(key, payload, express, None)
    }

    fn put_with(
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

    /// Each vehicle's broadcasts' verifying key, for the "running" status: the claim's for a
    /// hosted follower (one claim each by then), this bridge's for the rest; none with the radio off.
    fn senders(&self) -> Vec<String> {
        // The leader's radio is the bridge's whenever the platoon's is on.
        if self.broadcast_keys[0].is_none() {
            return Vec::new();
        }
        let own = self.signer.public_hex();
        let claimed = |i: usize| {
            self.claimants[i - 1]
                .values()
                .next()
                .map(|c| c.broadcast_key.clone())
                .unwrap_or_default()
        };
        (0..=self.hosted.len())
            .map(|j| {
                if j > 0 && self.hosted[j - 1] {
                    claimed(j)
                } else {
                    own.clone()
                }
            })
            .collect()
    }

    fn publish_status(&mut self, state: &str) -> anyhow::Result<()> {
        self.publish_status_because(state, None)
    }

    fn publish_status_because(
        &mut self,
        state: &str,
        reason: Option<String>,
    ) -> anyhow::Result<()> {
        let status = RunStatus {
            state: state.to_string(),
            steps_run: self.steps_run,
            steps_planned: self.steps_planned,
            followers: self.alive.len(),
            reason,
            senders: if state == "running" {
                self.senders()
            } else {
                Vec::new()
            },
        };
        wire::encode(&status, &mut self.buf);
        self.put(&self.status_key, self.buf.clone(), true)?;
        let (copy, buf) = (&self.status_copy, &self.buf);
        self.waits.observers(|| copy.put(buf))
    }

    /// Whether `secret` is follower `vehicle`'s claimed one: its digest is the claim's.
    fn claimed(&mut self, vehicle: usize, secret: &Option<Secret>) -> bool {
        let Some(secret) = secret else {
            return false;
        };
        if self.verified[vehicle - 1].as_ref() == Some(secret) {
            return true;
        }
        let Ok(text) = std::str::from_utf8(secret) else {
            return false;
        };
        let digest = keys::digest(text);
        let held = &self.claimants[vehicle - 1];
        let ok = held.len() == 1 && held.values().all(|c| c.digest == digest);
        if ok {
            self.verified[vehicle - 1] = Some(*secret);
        }
        ok
    }

    fn disappeared(&mut self, first: usize, seq: u64) -> anyhow::Error {
        // Other tokens of the same node usually drop in the same instant: name them all.
        std::thread::sleep(Duration::from_millis(20));
        while let Ok(msg) = self.rx.try_recv() {
            self.handle_idle(msg);
        }
        let mut gone = self.missing_controllers();
        if !gone.contains(&first) {
            gone.insert(0, first);
        }
        anyhow::anyhow!(
            "the controller of follower(s) {} disappeared (its claim under {} dropped) during step {seq}; the {} step(s) before it are in the trace",
            list(&gone),
            self.keys.vehicle(first, Topic::Controller),
            self.steps_run
        )
    }
}

/// How long, once the controllers have left, the bridge waits for observers to leave too.
const OBSERVER_GRACE: Duration = Duration::from_millis(500);

/// How long the bridge polls for commands before it sleeps on the channel: waking a parked thread
/// costs tens of microseconds on these VMs, more than a whole controller step.
const SPIN: Duration = Duration::from_micros(300);

impl ZenohBridge {
    /// Anything but a current command: a lost controller fails the step, the rest is bookkeeping.
    fn handle_non_command(&mut self, msg: Incoming, seq: u64) -> anyhow::Result<()> {
        let lost = match &msg {
            Incoming::Claim {
                vehicle,
                alive: false,
                ..
            } if (1..=self.alive.len()).contains(vehicle) && self.hosted[vehicle - 1] => {
                Some(*vehicle)
            }
            _ => None,
        };
        self.handle_idle(msg);
        self.refused()?;
        match lost {
            Some(v) if !self.alive[v - 1] => Err(self.disappeared(v, seq)),
            _ => Ok(()),
        }
    }

    /// The next message before `until`, polling without sleeping until `spin_until`.
    fn next_incoming(&self, until: Instant, spin_until: Instant) -> Option<Incoming> {
        loop {
            match self.rx.try_recv() {
                Ok(msg) => return Some(msg),
                Err(std::sync::mpsc::TryRecvError::Disconnected) => return None,
                Err(std::sync::mpsc::TryRecvError::Empty) => {}
            }
            let now = Instant::now();
            if now >= spin_until {
                return self
                    .rx
                    .recv_timeout(until.saturating_duration_since(now))
                    .ok();
            }
            std::hint::spin_loop();
        }
    }
}

impl Transport for ZenohBridge {
    fn send(&mut self, sensed: &Sensed) -> anyhow::Result<()> {
        let n = self.alive.len();
        anyhow::ensure!(
            sensed.measurements.len() == n,
            "{} measurements for {n} controllers",
            sensed.measurements.len()
        );
        if !self.ready {
            self.wait_for_controllers(self.startup_timeout)?;
        }
        if !self.started {
            self.publish_status("running")?;
            self.started = true;
        }
        let seq = sensed.step;
        while let Ok(msg) = self.rx.try_recv() {
            self.handle_non_command(msg, seq)?;
        }
        for b in &sensed.broadcasts {
            if let Some(Some((key, _))) = self.broadcast_keys.get(b.vehicle as usize) {
                wire::encode(b, &mut self.buf);
                let signature = self.signer.sign(&self.buf);
                self.put_with(key, self.buf.clone(), false, Some(signature))?;
            }
        }
        let last_hosted = self.hosted.iter().rposition(|&h| h);
        for (i, (key, m)) in self
            .measurement_keys
            .iter()
            .zip(&sensed.measurements)
            .enumerate()
            .filter(|(i, _)| self.hosted[*i])
        {
            wire::encode_step(m, sensed.links.get(i), &mut self.buf);
            self.put(key, self.buf.clone(), Some(i) == last_hosted)?;
        }
        // The copies after the step's batch has gone: observers never delay it.
        let (copies, broadcasts) = (&self.measurement_copies, &self.broadcast_keys);
        let broadcast_copies = broadcasts.iter().flatten().map(|(_, c)| c);
        if !copies.iter().chain(broadcast_copies).any(Copy::wanted) {
            return Ok(());
        }
        let (hosted, buf) = (&self.hosted, &mut self.buf);
        self.waits.observers(|| {
            for b in &sensed.broadcasts {
                if let Some(Some((_, copy))) = broadcasts.get(b.vehicle as usize) {
                    if copy.wanted() {
                        wire::encode(b, buf);
                        copy.put(buf)?;
                    }
                }
            }
            for (i, m) in sensed.measurements.iter().enumerate() {
                if hosted[i] && copies[i].wanted() {
                    wire::encode_step(m, sensed.links.get(i), buf);
                    copies[i].put(buf)?;
                }
            }
            Ok(())
        })
    }

    fn receive(&mut self, sensed: &Sensed, commands: &mut Vec<Command>) -> anyhow::Result<()> {
        let n = self.alive.len();
        let seq = sensed.step;
        self.got.iter_mut().for_each(|g| *g = None);
        let mut pending = self.hosted.iter().filter(|&&h| h).count();
        let waiting = Instant::now();
        let until = waiting + self.deadline;
        let spin_until = waiting + SPIN;
        while pending > 0 {
            let Some(msg) = self.next_incoming(until, spin_until) else {
                break;
            };
            match msg {
                Incoming::Command {
                    vehicle,
                    command,
                    secret,
                } => {
                    let key = self.keys.lockstep(vehicle, Topic::Command);
                    if !(1..=n).contains(&vehicle) || !self.hosted[vehicle - 1] {
                        self.reject(
                            &key,
                            &format!("follower {vehicle} has no controller of ours"),
                        );
                    } else if !self.claimed(vehicle, &secret) {
                        self.foreign(vehicle, command.seq);
                    } else if command.seq != sensed.measurements[vehicle - 1].seq {
                        self.reject(
                            &key,
                            &format!("command for step {} during step {seq}", command.seq),
                        );
                    } else if self.got[vehicle - 1].is_some() {
                        self.reject(&key, &format!("second command for step {seq}"));
                    } else {
                        self.got[vehicle - 1] = Some(command);
                        pending -= 1;
                    }
                }
                other => self.handle_non_command(other, seq)?,
            }
        }
        self.waits.controllers(waiting.elapsed());
        commands.clear();
        for i in 0..n {
            if !self.hosted[i] {
                commands.push(Command::in_world(seq));
                continue;
            }
            let c = match self.got[i] {
                Some(c) => {
                    self.consecutive_late[i] = 0;
                    c
                }
                None => {
                    self.stats.late_commands += 1;
                    self.consecutive_late[i] += 1;
                    if self.max_consecutive_late > 0
                        && self.consecutive_late[i] >= self.max_consecutive_late
                    {
                        anyhow::bail!(
                            "the controller of follower {} missed the {} ms deadline {} steps in a row (last: step {seq}); is it alive? (--deadline-ms, --max-consecutive-late)",
                            i + 1,
                            self.deadline.as_millis(),
                            self.consecutive_late[i]
                        );
                    }
                    let last = self.last[i];
                    Command::held(&last, seq, last.spacing_error_m, CommandStatus::HeldLate)
                }
            };
            self.last[i] = c;
            commands.push(c);
        }
        self.gains.at_step(seq, commands);
        let (copies, hosted, buf) = (&self.command_copies, &self.hosted, &mut self.buf);
        if copies.iter().any(Copy::wanted) {
            self.waits.observers(|| {
                for (i, c) in commands.iter().enumerate() {
                    if hosted[i] && copies[i].wanted() {
                        wire::encode(c, buf);
                        copies[i].put(buf)?;
                    }
                }
                anyhow::Ok(())
            })?;
        }
        self.steps_run += 1;
        Ok(())
    }

    fn stats(&self) -> TransportStats {
        let unknown = self.gains.unknown_followers();
        TransportStats {
            rejected_messages: self.stats.rejected_messages + unknown,
            ..self.stats
        }
    }

    fn waits(&self) -> Option<crate::transport::LockStepWaits> {
        Some(self.waits.report(self.steps_run, self.wait_before_drop_us))
    }

    fn name(&self) -> &'static str {
        "zenoh"
    }

    fn carries_live(&self) -> bool {
        true
    }

    /// At low priority, dropped rather than queued when a watcher's link is full: the loop never waits.
    fn publish_live(&mut self, frame: &crate::record::live::LiveFrame) -> anyhow::Result<()> {
        wire::encode(frame, &mut self.buf);
        let (session, key, buf) = (&self.session, &self.live_key, &self.buf);
        self.waits.observers(|| {
            session
                .put(key, buf.clone())
                .congestion_control(CongestionControl::Drop)
                .priority(Priority::DataLow)
                .wait()
                .map_err(|e| anyhow::anyhow!("publishing on {key}: {e}"))
        })
    }

    /// Publishes the final run status, then waits (at most 2 s) for the nodes to leave and at most
    /// OBSERVER_GRACE more for the observers, so that the status has reached them before this
    /// session closes.
    fn finish(&mut self, status: &str) {
        if let Err(e) = self.publish_status(status) {
            eprintln!("zenoh bridge: {e:#}");
            return;
        }
        let mut until = Instant::now() + Duration::from_secs(2);
        let mut nodes_gone = false;
        while self.alive.iter().any(|&a| a) || !self.observers.is_empty() {
            if !nodes_gone && !self.alive.iter().any(|&a| a) {
                // Observers get a moment more, not the whole wait: a stalled one never leaves.
                nodes_gone = true;
                until = until.min(Instant::now() + OBSERVER_GRACE);
            }
            let left = until.saturating_duration_since(Instant::now());
            match self.rx.recv_timeout(left) {
                Ok(msg) => self.handle_idle(msg),
                Err(_) => break,
            }
        }
    }
}
