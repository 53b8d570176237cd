//! The in-process transport: controllers called directly, the reference for every other transport.

use super::{Transport, TransportStats};
use crate::core::mailbox::Mailbox;
use crate::core::{Command, V2vUse};
use crate::onboard::Onboard;
use crate::world::Sensed;

/// Controllers owned by the runner's process.
pub struct LocalTransport {
    /// Follower i's controller at index i - 1; None when the follower's law runs inside the world.
    controllers: Vec<Option<Onboard>>,
    mailbox: Mailbox,
    /// Whether any law reads V2V: otherwise no broadcast is delivered.
    radio_on: bool,
}

impl LocalTransport {
    /// One controller per follower, in follower order (None: the law runs inside the world).
    pub fn new(controllers: Vec<Option<Onboard>>) -> Self {
        let radio_on = controllers
            .iter()
            .flatten()
            .any(|c| c.v2v_use() != V2vUse::None);
        Self {
            mailbox: Mailbox::new(controllers.len()),
            controllers,
            radio_on,
        }
    }
}

impl Transport for LocalTransport {
    /// The controllers are called in `receive`.
    fn send(&mut self, _: &Sensed) -> anyhow::Result<()> {
        Ok(())
    }

    fn receive(&mut self, sensed: &Sensed, commands: &mut Vec<Command>) -> anyhow::Result<()> {
        anyhow::ensure!(
            sensed.measurements.len() == self.controllers.len(),
            "{} measurements for {} controllers",
            sensed.measurements.len(),
            self.controllers.len()
        );
        // A broadcast sent at step s is held from step s + 1 on.
        let k = sensed.step;
        self.mailbox.receive_before_step(k, &sensed.broadcasts);
        commands.clear();
        for (i, (c, m)) in self
            .controllers
            .iter_mut()
            .zip(&sensed.measurements)
            .enumerate()
        {
            let sent = |sender: usize, wanted: bool| {
                let previous = k.checked_sub(1)?;
                wanted
                    .then(|| self.mailbox.sent_at(sender, previous))
                    .flatten()
            };
            commands.push(match c {
                Some(c) => {
                    let v2v = c.v2v_use();
                    let link = sensed.links.get(i);
                    let ahead = link.map_or(i, |l| l.v2v_from as usize);
                    let leader = link.map_or(0, |l| l.v2v_leader as usize);
                    c.step(
                        m,
                        link,
                        sent(ahead, v2v.predecessor()),
                        sent(leader, v2v.leader()),
                    )
                }
                None => Command::in_world(m.seq),
            });
        }
        if !self.radio_on {
            return Ok(());
        }
        let controllers = &self.controllers;
        self.mailbox.receive_after_step(
            k,
            &sensed.broadcasts,
            &sensed.measurements,
            commands,
            |i| controllers[i - 1].is_some(),
        );
        Ok(())
    }

    fn stats(&self) -> TransportStats {
        TransportStats::default()
    }

    fn name(&self) -> &'static str {
        "local"
    }
}
