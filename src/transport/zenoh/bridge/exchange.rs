//! The bridge's lock-step exchange: step k's sensed data out, its commands back, and the run's end.

use std::sync::mpsc::TryRecvError;
use std::time::{Duration, Instant};

use super::incoming::{Arrived, Incoming};
use super::ZenohBridge;
use crate::core::Command;
use crate::transport::zenoh::keys::Topic;
use crate::transport::zenoh::wire;
use crate::transport::{LockStepWaits, RunState, Transport, TransportStats};
use crate::world::Sensed;

/// How long, once the controllers have left, the bridge waits for observers to leave too.
const OBSERVER_GRACE: Duration = Duration::from_millis(500);

/// How long the bridge polls for commands before it sleeps on the channel: waking a parked thread
/// costs tens of microseconds on these VMs, more than a whole controller step.
const SPIN: Duration = Duration::from_micros(300);

impl ZenohBridge {
    /// Before the first step: the controllers (and observers asked for) in, the "running" status out.
    fn start(&mut self) -> anyhow::Result<()> {
        if !self.lockstep.ready {
            self.wait_for_controllers(self.lockstep.startup_timeout)?;
        }
        if !self.lockstep.started {
            self.publish_status(RunState::Running)?;
            self.lockstep.started = true;
        }
        Ok(())
    }

    /// The next message before `until`, polling without sleeping until `spin_until`.
    fn next_incoming(&self, until: Instant, spin_until: Instant) -> Option<Incoming> {
        loop {
            match self.rx.try_recv() {
                Ok(msg) => return Some(msg),
                Err(TryRecvError::Disconnected) => return None,
                Err(TryRecvError::Empty) => {}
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

    /// Books a command heard during step `sensed.step`; true when it is one that step waits for.
    fn on_command(&mut self, sensed: &Sensed, arrived: Arrived) -> bool {
        let Arrived {
            vehicle,
            command,
            secret,
        } = arrived;
        let (key, seq) = (self.keys.lockstep(vehicle, Topic::Command), sensed.step);
        if !self.claims.is_hosted(vehicle) {
            self.reject(
                &key,
                &format!("follower {vehicle} has no controller of ours"),
            );
        } else if !self.claims.claimed(vehicle, &secret) {
            self.foreign(vehicle, command.seq);
        } else if command.seq != sensed.measurements[vehicle - 1].seq {
            let why = format!("command for step {} during step {seq}", command.seq);
            self.reject(&key, &why);
        } else if self.lockstep.has(vehicle) {
            self.reject(&key, &format!("second command for step {seq}"));
        } else {
            self.lockstep.take(vehicle, command);
            return true;
        }
        false
    }

    /// Waits until every hosted follower's command for this step is in or the deadline passes.
    fn await_commands(&mut self, sensed: &Sensed) -> anyhow::Result<()> {
        self.lockstep.begin_step();
        let mut pending = self.claims.hosted().iter().filter(|&&h| h).count();
        let waiting = Instant::now();
        let until = waiting + self.lockstep.deadline;
        let spin_until = waiting + SPIN;
        while pending > 0 {
            let Some(msg) = self.next_incoming(until, spin_until) else {
                break;
            };
            match msg {
                Incoming::Command(arrived) => {
                    if self.on_command(sensed, arrived) {
                        pending -= 1;
                    }
                }
                other => self.handle_non_command(other, sensed.step)?,
            }
        }
        self.waits.controllers(waiting.elapsed());
        Ok(())
    }
}

impl Transport for ZenohBridge {
    fn send(&mut self, sensed: &Sensed) -> anyhow::Result<()> {
        let n = self.claims.hosted().len();
        anyhow::ensure!(
            sensed.measurements.len() == n,
            "{} measurements for {n} controllers",
            sensed.measurements.len()
        );
        self.start()?;
        while let Ok(msg) = self.rx.try_recv() {
            self.handle_non_command(msg, sensed.step)?;
        }
        for b in &sensed.broadcasts {
            self.outlets.broadcast(b, &mut self.buf)?;
        }
        let hosted = self.claims.hosted();
        let last_hosted = hosted.iter().rposition(|&h| h);
        for (i, m) in sensed.measurements.iter().enumerate() {
            if hosted[i] {
                wire::encode_step(m, sensed.links.get(i), &mut self.buf);
                self.outlets
                    .measurement(i, &self.buf, Some(i) == last_hosted)?;
            }
        }
        // The copies after the step's batch has gone: observers never delay it.
        let (hosted, buf) = (self.claims.hosted(), &mut self.buf);
        self.observers
            .copy_sensed(sensed, hosted, buf, &mut self.waits)
    }

    fn receive(&mut self, sensed: &Sensed, commands: &mut Vec<Command>) -> anyhow::Result<()> {
        self.await_commands(sensed)?;
        let (hosted, seq) = (self.claims.hosted(), sensed.step);
        self.lockstep
            .commands(hosted, seq, &mut self.stats, commands)?;
        self.gains.at_step(seq, commands);
        let (hosted, buf) = (self.claims.hosted(), &mut self.buf);
        self.observers
            .copy_commands(commands, hosted, buf, &mut self.waits)?;
        self.lockstep.steps_run += 1;
        Ok(())
    }

    fn stats(&self) -> TransportStats {
        let unknown = self.gains.unknown_followers();
        TransportStats {
            rejected_messages: self.stats.rejected_messages + unknown,
            ..self.stats
        }
    }

    fn waits(&self) -> Option<LockStepWaits> {
        let steps_run = self.lockstep.steps_run;
        Some(self.waits.report(steps_run, self.wait_before_drop_us))
    }

    fn name(&self) -> &'static str {
        crate::transport::zenoh::NAME
    }

    fn carries_live(&self) -> bool {
        true
    }

    /// At low priority, dropped rather than queued when a watcher's link is full: the loop never waits.
    fn publish_live(&mut self, frame: &crate::record::live::LiveFrame) -> anyhow::Result<()> {
        wire::encode(frame, &mut self.buf);
        let (outlets, buf) = (&self.outlets, &self.buf);
        self.waits.observers(|| outlets.live(buf))
    }

    /// Publishes the final run status, then waits (at most 2 s) for the nodes to leave and at most
    /// OBSERVER_GRACE more for the observers, so that the status has reached them before this
    /// session closes.
    fn finish(&mut self, state: RunState) {
        if let Err(e) = self.publish_status(state) {
            eprintln!("zenoh bridge: {e:#}");
            return;
        }
        let mut until = Instant::now() + Duration::from_secs(2);
        let mut nodes_gone = false;
        while self.claims.any_alive() || self.observers.count() > 0 {
            if !nodes_gone && !self.claims.any_alive() {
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
