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
//!
//! The parts: `claims` (who claims which follower), `lockstep` (the run's phase and each step's
//! commands), `outlets` (what the bridge publishes), `observers` (their copies), `incoming` (what
//! its subscribers hear) and `exchange` (the steps themselves).

mod claims;
mod exchange;
mod incoming;
mod lockstep;
mod observers;
mod outlets;

use std::path::Path;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::{Session, Wait};

use super::gain_desk::GainDesk;
use super::keys::{Keys, Topic};
use super::waits::Waits;
use super::wire::{self, RunStatus};
use super::{zerr, Opened, Role, ZenohArgs};
use crate::scenario::Scenario;
use crate::transport::{RunState, TransportStats};
use claims::Claims;
use incoming::Incoming;
use lockstep::LockStep;
use observers::Observers;
use outlets::Outlets;

/// Rejections printed to stderr before the bridge falls silent about them (all are counted).
const REJECTIONS_SHOWN: u64 = 5;

/// The bridge side of the Zenoh transport; one per run.
pub struct ZenohBridge {
    session: Session,
    keys: Keys,
    rx: mpsc::Receiver<Incoming>,
    outlets: Outlets,
    observers: Observers,
    claims: Claims,
    lockstep: LockStep,
    stats: TransportStats,
    /// Answers gain requests for followers without a controller of ours.
    gains: GainDesk,
    /// Where the lock-step loop spends its time, observers' share apart.
    waits: Waits,
    wait_before_drop_us: u64,
    buf: Vec<u8>,
    kept: Kept,
}

/// What the bridge holds only to keep it alive for as long as it lives.
struct Kept {
    _subscribers: Vec<Subscriber<()>>,
    _token: LivelinessToken,
    issued: Option<super::credentials::Issued>,
    _private_dir: Option<tempfile::TempDir>,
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
        let session = opened.session;
        let hosted: Vec<bool> = crate::assemble::controllers(scenario)
            .iter()
            .map(Option::is_some)
            .collect();
        // The bridge speaks for the leader and the followers driven in the world, radio on.
        let broadcasting: Vec<bool> = (0..=n)
            .map(|j| scenario.radio_on() && (j == 0 || !hosted[j - 1]))
            .collect();
        let outlets = Outlets::declare(&session, &keys, n, &broadcasting)?;
        let observers =
            Observers::declare(&session, &keys, n, &broadcasting, args.wait_for_observers)?;
        let (tx, rx) = mpsc::channel();
        let subscribers = incoming::subscribe(&session, &keys, n, tx)?;
        let token = session
            .liveliness()
            .declare_token(keys.bridge())
            .wait()
            .map_err(zerr("declaring the bridge's liveliness"))?;
        let gains = GainDesk::open(&session, &keys, &hosted)?;
        Ok(Self {
            session,
            keys,
            rx,
            outlets,
            observers,
            claims: Claims::new(scenario, hosted),
            lockstep: LockStep::new(args, n, scenario.steps)?,
            stats: TransportStats::default(),
            gains,
            waits: Waits::default(),
            wait_before_drop_us: opened.wait_before_drop_us,
            buf: Vec::with_capacity(256),
            kept: Kept {
                _subscribers: subscribers,
                _token: token,
                issued: opened.issued,
                _private_dir: None,
            },
        })
    }

    /// Keeps `dir` (the in-process socket's) for as long as the bridge lives.
    pub fn keep(&mut self, dir: tempfile::TempDir) {
        self.kept._private_dir = Some(dir);
    }

    /// The credential file this bridge wrote for its clients, when it listens on a network endpoint.
    pub fn credential_file(&self) -> Option<&Path> {
        self.kept.issued.as_ref().map(|i| i.file.as_path())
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
            let missing = self.claims.missing();
            if missing.is_empty() && self.observers.count() >= self.observers.wanted {
                self.lockstep.ready = true;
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
                    self.observers.count(),
                    self.observers.wanted,
                    self.keys.observers(),
                    timeout.as_secs_f64()
                ),
            }
        }
    }

    fn reject(&mut self, key: &str, reason: &str) {
        self.stats.rejected_messages += 1;
        if self.stats.rejected_messages <= REJECTIONS_SHOWN {
            eprintln!("zenoh bridge: rejected a message on {key}: {reason}");
        }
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
            Incoming::Command(c) => {
                if self.claims.is_hosted(c.vehicle) && !self.claims.claimed(c.vehicle, &c.secret) {
                    self.foreign(c.vehicle, c.command.seq);
                } else {
                    self.reject(
                        &self.keys.lockstep(c.vehicle, Topic::Command),
                        &format!("command for step {} outside any step", c.command.seq),
                    );
                }
            }
            Incoming::Rejected { key, reason } => self.reject(&key, &reason),
            Incoming::Claim {
                key,
                vehicle,
                claim,
                alive,
            } => self
                .claims
                .book(&key, vehicle, claim, alive, self.lockstep.started),
            Incoming::Observer { key, alive } => {
                self.observers.on_liveliness(key, alive, &mut self.waits)
            }
        }
    }

    /// The refusal as an error: bad input before step 0, a run failure after.
    fn refused(&mut self) -> anyhow::Result<()> {
        let Some(reason) = self.claims.refusal().map(str::to_string) else {
            return Ok(());
        };
        let _ = self.publish_status_because(RunState::Refused, Some(reason.clone()));
        if self.lockstep.started {
            anyhow::bail!("{reason}");
        }
        Err(self.claims.input_error(reason).into())
    }

    fn publish_status(&mut self, state: RunState) -> anyhow::Result<()> {
        self.publish_status_because(state, None)
    }

    fn publish_status_because(
        &mut self,
        state: RunState,
        reason: Option<String>,
    ) -> anyhow::Result<()> {
        // The senders' keys, for the "running" status with the radio on.
        let running = state == RunState::Running && self.outlets.radio_on();
        let status = RunStatus {
            state,
            steps_run: self.lockstep.steps_run,
            steps_planned: self.lockstep.steps_planned,
            followers: self.claims.hosted().len(),
            reason,
            senders: if running {
                self.claims.senders(&self.outlets.own_key())
            } else {
                Vec::new()
            },
        };
        wire::encode(&status, &mut self.buf);
        self.outlets.status(&self.buf)?;
        self.observers.copy_status(&self.buf, &mut self.waits)
    }

    fn disappeared(&mut self, first: usize, seq: u64) -> anyhow::Error {
        // Other tokens of the same node usually drop in the same instant: name them all.
        std::thread::sleep(Duration::from_millis(20));
        while let Ok(msg) = self.rx.try_recv() {
            self.handle_idle(msg);
        }
        let mut gone = self.claims.missing();
        if !gone.contains(&first) {
            gone.insert(0, first);
        }
        anyhow::anyhow!(
            "the controller of follower(s) {} disappeared (its claim under {} dropped) during step {seq}; the {} step(s) before it are in the trace",
            list(&gone),
            self.keys.vehicle(first, Topic::Controller),
            self.lockstep.steps_run
        )
    }

    /// Anything but a current command: a lost controller fails the step, the rest is bookkeeping.
    fn handle_non_command(&mut self, msg: Incoming, seq: u64) -> anyhow::Result<()> {
        let lost = match &msg {
            Incoming::Claim {
                vehicle,
                alive: false,
                ..
            } if self.claims.is_hosted(*vehicle) => Some(*vehicle),
            _ => None,
        };
        self.handle_idle(msg);
        self.refused()?;
        match lost {
            Some(v) if !self.claims.is_alive(v) => Err(self.disappeared(v, seq)),
            _ => Ok(()),
        }
    }
}
