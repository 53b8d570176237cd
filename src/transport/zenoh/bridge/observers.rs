//! The observers' side of the bridge: who watches, and the copies they get of the measurements,
//! applied commands, broadcasts and status. Every put runs as an observer section of `Waits`,
//! after the step's own batch has gone, so that observers never delay it.

use std::collections::BTreeSet;

use zenoh::Session;

use crate::core::Command;
use crate::transport::zenoh::copies::Copy;
use crate::transport::zenoh::keys::{Keys, Topic};
use crate::transport::zenoh::waits::Waits;
use crate::transport::zenoh::wire;
use crate::world::Sensed;

/// The observers' copies and the observers that are in.
pub(super) struct Observers {
    /// Per follower: its measurements and its applied commands.
    measurements: Vec<Copy>,
    commands: Vec<Copy>,
    /// Per vehicle j, the copy of the broadcasts the bridge sends on its behalf.
    broadcasts: Vec<Option<Copy>>,
    status: Copy,
    /// The observers' liveliness keys.
    present: BTreeSet<String>,
    /// How many observers the run waits for before step 0 (--wait-for-observers).
    pub wanted: usize,
}

impl Observers {
    /// Declares the copies of `followers` followers, and of vehicle j's broadcasts where
    /// `broadcasting[j]`; `wanted` observers are waited for.
    pub fn declare(
        session: &Session,
        keys: &Keys,
        followers: usize,
        broadcasting: &[bool],
        wanted: usize,
    ) -> anyhow::Result<Self> {
        let copies = |topic: Topic| {
            (1..=followers)
                .map(|i| Copy::declare(session, keys.vehicle(i, topic)))
                .collect::<anyhow::Result<Vec<_>>>()
        };
        let (measurements, commands) = (copies(Topic::Measurement)?, copies(Topic::Command)?);
        let broadcasts = broadcasting
            .iter()
            .enumerate()
            .map(|(j, &on)| {
                on.then(|| Copy::declare(session, keys.vehicle(j, Topic::V2v)))
                    .transpose()
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(Self {
            measurements,
            commands,
            broadcasts,
            status: Copy::declare(session, keys.status())?,
            present: BTreeSet::new(),
            wanted,
        })
    }

    /// The observers that are in.
    pub fn count(&self) -> usize {
        self.present.len()
    }

    /// Books an observer's liveliness; one that comes in brings every copy's matching up to date.
    pub fn on_liveliness(&mut self, key: String, alive: bool, waits: &mut Waits) {
        if !alive {
            self.present.remove(&key);
            return;
        }
        let copies = self.measurements.iter().chain(&self.commands);
        let broadcasts = self.broadcasts.iter().flatten();
        waits.observers(|| {
            for c in copies.chain(broadcasts).chain([&self.status]) {
                if let Err(e) = c.refresh() {
                    eprintln!("zenoh bridge: {e:#}");
                }
            }
        });
        self.present.insert(key);
    }

    /// The copies of step k's broadcasts and of the hosted followers' measurements.
    pub fn copy_sensed(
        &self,
        sensed: &Sensed,
        hosted: &[bool],
        buf: &mut Vec<u8>,
        waits: &mut Waits,
    ) -> anyhow::Result<()> {
        let (copies, broadcasts) = (&self.measurements, &self.broadcasts);
        if !copies
            .iter()
            .chain(broadcasts.iter().flatten())
            .any(Copy::wanted)
        {
            return Ok(());
        }
        waits.observers(|| {
            for b in &sensed.broadcasts {
                if let Some(Some(copy)) = broadcasts.get(b.vehicle as usize) {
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

    /// The copies of the commands applied to the hosted followers.
    pub fn copy_commands(
        &self,
        commands: &[Command],
        hosted: &[bool],
        buf: &mut Vec<u8>,
        waits: &mut Waits,
    ) -> anyhow::Result<()> {
        let copies = &self.commands;
        if !copies.iter().any(Copy::wanted) {
            return Ok(());
        }
        waits.observers(|| {
            for (i, c) in commands.iter().enumerate() {
                if hosted[i] && copies[i].wanted() {
                    wire::encode(c, buf);
                    copies[i].put(buf)?;
                }
            }
            Ok(())
        })
    }

    /// The copy of an encoded run status.
    pub fn copy_status(&self, encoded: &[u8], waits: &mut Waits) -> anyhow::Result<()> {
        waits.observers(|| self.status.put(encoded))
    }
}
