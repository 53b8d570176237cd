//! One step of the SUMO world: each platoon's plants under its commands, the speeds SUMO sets
//! and the CC followers' beacons, the manoeuvres' actions, one SUMO step (inserting the
//! platoons that depart in it), and the commands SUMO's CC model applied.

use anyhow::Context;
use pyo3::prelude::*;

use super::platoon::SumoPlatoon;
use super::shapes::{CcFeed, StepResult};
use super::SumoWorld;
use crate::core::{Command, CommandStatus, V2v};
use crate::world::{Observation, Sensed};

impl SumoWorld {
    /// `World::apply`: the plants advanced, the actions carried out, SUMO stepped.
    pub(super) fn step_with(&mut self, commands: &mut [Vec<Command>]) -> anyhow::Result<()> {
        let step = self.step;
        let Some(feeds) = self.advance_plants(commands)? else {
            return Ok(()); // aborted: the next observation says why
        };
        self.act()?;
        // A vehicle not in the network, or handed to SUMO's driver, is not set.
        let (speeds, ids): (Vec<f64>, Vec<String>) = self
            .driven_speeds
            .iter()
            .zip(&self.driven)
            .filter_map(|(v, id)| v.map(|v| (v, id.clone())))
            .unzip();
        let out = self.step_and_depart(speeds, ids, feeds)?;
        self.cc_commands(&out, commands);
        self.pending = Some(out);
        if self.paint_every.is_some_and(|k| step.is_multiple_of(k)) {
            self.paint(commands)?;
        }
        self.step += 1;
        Ok(())
    }

    /// Every platoon's plants under its commands, the speeds SUMO is to set and the CC
    /// followers' feeds; None when a plant cannot go on (`aborted` says why).
    fn advance_plants(
        &mut self,
        commands: &mut [Vec<Command>],
    ) -> anyhow::Result<Option<Vec<CcFeed>>> {
        let (step, dt) = (self.step, self.control_period_s);
        let mut feeds = Vec::new();
        let mut speeds = &mut self.driven_speeds[..];
        for (p, (m, o)) in self.platoons.iter_mut().zip(&mut self.obs).enumerate() {
            let (own, rest) = std::mem::take(&mut speeds).split_at_mut(m.driven_index.len());
            speeds = rest;
            if let Some(reason) = m.advance(step, dt, &mut commands[p], o, own, &mut feeds)? {
                self.aborted = Some(reason);
                return Ok(None);
            }
        }
        Ok(Some(feeds))
    }

    /// What SUMO's CC model applied for each CC follower, as its command and its applied force.
    fn cc_commands(&mut self, out: &StepResult, commands: &mut [Vec<Command>]) {
        let step = self.step;
        for (p, (m, o)) in self.platoons.iter().zip(&mut self.obs).enumerate() {
            if !m.departed(step) {
                continue;
            }
            let own_cc = &out.cc_accel_mps2[m.first_cc..m.first_cc + m.cc.len()];
            for (c, u) in m.cc.iter().zip(own_cc) {
                let meas = &o.truth.measurements[c.follower - 1];
                let command = c.command(meas, *u, &m.nominal);
                o.applied[c.follower - 1].force_n = command.force_n;
                // What the transport said about gain requests for this follower stays.
                let placeholder = commands[p][c.follower - 1];
                commands[p][c.follower - 1] = Command {
                    gain_edit: placeholder.gain_edit,
                    gain_requests_overflowed: placeholder.gain_requests_overflowed,
                    ..command
                };
            }
        }
    }

    /// In sumo-gui: colours every follower by the spacing error its command reports (none for a
    /// vehicle that is not a member).
    fn paint(&mut self, commands: &[Vec<Command>]) -> anyhow::Result<()> {
        let step = self.step;
        for (m, c) in self.platoons.iter().zip(commands) {
            if !m.departed(step) {
                continue;
            }
            let errors: Vec<Option<f64>> = c
                .iter()
                .map(|c| (c.status != CommandStatus::NotMember).then_some(c.spacing_error_m))
                .collect();
            let args = (m.ids[1..].to_vec(), errors);
            Python::attach(|py| self.bridge.bind(py).call_method1("paint", args).map(|_| ()))
                .context("SUMO bridge paint")?;
        }
        Ok(())
    }

    /// One SUMO step, inserting the platoons that depart in it (they are in from the next
    /// step on): their CC laws are selected and their rows found once they are in.
    fn step_and_depart(
        &mut self,
        speeds: Vec<f64>,
        ids: Vec<String>,
        feeds: Vec<CcFeed>,
    ) -> anyhow::Result<StepResult> {
        let next = self.step + 1;
        let departing: Vec<usize> = (0..self.platoons.len())
            .filter(|&p| self.platoons[p].depart_step == next)
            .collect();
        if departing.is_empty() {
            return self.call("step", (speeds, ids, feeds));
        }
        let specs: Vec<Py<PyAny>> = Python::attach(|py| {
            departing
                .iter()
                .filter_map(|&p| self.platoons[p].departure.as_ref().map(|d| d.clone_ref(py)))
                .collect()
        });
        let names: Vec<&str> = departing
            .iter()
            .map(|&p| self.platoons[p].name.as_deref().unwrap_or("?"))
            .collect();
        let at = next as f64 * self.control_period_s;
        let context = format!("platoon {} departing at {at} s", names.join(", "));
        let out = self
            .call("step", (speeds, ids, feeds, specs))
            .context(context.clone())?;
        let watched: Vec<String> = Python::attach(|py| -> anyhow::Result<_> {
            let bridge = self.bridge.bind(py);
            for &p in &departing {
                self.platoons[p].configure_cc(py, bridge)?;
            }
            Ok(bridge.getattr("watch")?.extract()?)
        })
        .context(context)?;
        for &p in &departing {
            let m = &mut self.platoons[p];
            m.departure = None;
            m.check_in(&watched, &mut self.cc_count)?;
        }
        Ok(out)
    }
}

impl SumoPlatoon {
    /// Its plants under its commands `c` at world step `step`: the speed SUMO sets for each of
    /// its driven vehicles into `speeds` (None: not in the network, or SUMO's driver has it),
    /// its CC followers' beacons into `feeds`. Some(reason) when a plant cannot go on.
    fn advance(
        &mut self,
        step: u64,
        control_period_s: f64,
        c: &mut [Command],
        o: &mut Observation,
        speeds: &mut [Option<f64>],
        feeds: &mut Vec<CcFeed>,
    ) -> anyhow::Result<Option<String>> {
        if !self.departed(step) {
            speeds.fill(None);
            return Ok(None);
        }
        let (k, t) = self.clock(step, control_period_s);
        let forces = self.commands.forces(c, &mut o.applied);
        self.plants.advance(forces, t)?;
        for (slot, &i) in speeds.iter_mut().zip(&self.driven_index) {
            // Index 0 is the leader, which is driven only when it is virtual (it has a plant).
            let v = match i {
                0 => {
                    self.plants
                        .leader
                        .as_ref()
                        .expect("a driven leader is virtual")
                        .state[1]
                }
                i => self.plants.followers[i - 1].state[1],
            };
            let released = i > 0 && self.conductor.as_ref().is_some_and(|c| !c.member(i));
            if released {
                *slot = None;
                continue;
            }
            if v < 0.0 {
                return Ok(Some(format!(
                    "{}'s plant speed went negative ({v:.4} m/s); SUMO cannot drive it backwards",
                    self.ids[i]
                )));
            }
            *slot = Some(v);
        }
        self.cc_feeds(k, control_period_s, c, &o.sensed, feeds);
        Ok(None)
    }

    /// The beacons each CC follower is fed before the step: what it holds from the senders it reads.
    fn cc_feeds(
        &mut self,
        step: u64,
        control_period_s: f64,
        commands: &[Command],
        sensed: &Sensed,
        out: &mut Vec<CcFeed>,
    ) {
        if !self.radio_on {
            return;
        }
        self.mailbox.receive_before_step(step, &sensed.broadcasts);
        let beacon = |v: V2v| {
            (
                v.speed_mps,
                v.accel_mps2,
                v.desired_accel_mps2,
                v.seq as f64 * control_period_s,
            )
        };
        for c in &self.cc {
            let inbox = self.mailbox.inbox(c.follower, c.v2v);
            let id = self.ids[c.follower].clone();
            out.push((id, inbox.predecessor.map(beacon), inbox.leader.map(beacon)));
        }
        let in_world = &self.in_world;
        self.mailbox.receive_after_step(
            step,
            &sensed.broadcasts,
            &sensed.measurements,
            commands,
            |i| !in_world[i - 1],
        );
    }
}
