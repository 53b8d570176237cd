//! The bridge's rows and events after a step, as each platoon's observation: the truth, what
//! the sensors read, the broadcasts sent on behalf of vehicles without a controller of ours,
//! and the events, each given to the platoon it concerns.

use super::platoon::SumoPlatoon;
use super::shapes::{StepEvents, StepResult, VehicleRow};
use super::SumoWorld;
use crate::core::{Measurement, Missing, V2v};
use crate::scenario::file::AccelSensor;
use crate::world::{leader_broadcast, Observation, VehicleRef, VehicleTruth, WorldEvent};

impl SumoWorld {
    /// Every platoon's observation is the last: the run stops for `reason`.
    pub(super) fn abort(&mut self, reason: String) {
        let t = self.time();
        for o in &mut self.obs {
            o.reset(self.step, t);
            o.finished = true;
        }
        self.obs[0].events.push(WorldEvent::Aborted { reason });
    }

    /// Turns the bridge's rows and events into each platoon's observation of the current step.
    pub(super) fn fill(&mut self, out: StepResult) -> anyhow::Result<()> {
        let (step, dt) = (self.step, self.control_period_s);
        let StepResult {
            rows,
            events,
            cc_accel_mps2,
        } = out;
        self.check_shape(&rows, &cc_accel_mps2)?;
        for (m, o) in self.platoons.iter().zip(&mut self.obs) {
            if m.departed(step) {
                let (k, t) = m.clock(step, dt);
                o.reset(k, t);
            } else {
                o.reset(0, 0.0);
                o.waiting = true;
                o.finished = false;
            }
        }
        self.events(events);
        for p in 0..self.platoons.len() {
            if self.platoons[p].departed(step) {
                let (_, t) = self.platoons[p].clock(step, dt);
                self.conduct(p, t, &rows)?;
            }
        }
        for (m, o) in self.platoons.iter_mut().zip(&mut self.obs) {
            if !m.departed(step) {
                continue;
            }
            let own_cc = cc_accel_mps2
                .get(m.first_cc..m.first_cc + m.cc.len())
                .unwrap_or_default();
            let (k, t) = m.clock(step, dt);
            m.fill(k, t, &rows, own_cc, o);
        }
        Ok(())
    }

    /// The bridge returned a row per watched vehicle and an acceleration per CC follower.
    fn check_shape(&self, rows: &[VehicleRow], cc_accel_mps2: &[f64]) -> anyhow::Result<()> {
        let step = self.step;
        let departed = |m: &&SumoPlatoon| m.departed(step);
        let watched: usize = self
            .platoons
            .iter()
            .filter(departed)
            .map(|m| m.ids.len())
            .sum();
        anyhow::ensure!(rows.len() == watched, "bridge returned {} rows", rows.len());
        // A platoon that departed in this step had its CC followers configured after it.
        let reported = |m: &&SumoPlatoon| m.depart_step == 0 || m.depart_step < step;
        let ccs: usize = self
            .platoons
            .iter()
            .filter(reported)
            .map(|m| m.cc.len())
            .sum();
        anyhow::ensure!(
            cc_accel_mps2.len() == ccs,
            "bridge returned {} CC accelerations for {ccs} CC followers",
            cc_accel_mps2.len(),
        );
        Ok(())
    }

    /// The step's collisions, teleports, arrivals and removals, each to the platoon it concerns.
    fn events(&mut self, events: StepEvents) {
        for c in events.collisions {
            let (p, refs) = self.attribute(&[c.collider, c.victim]);
            let [collider, victim]: [VehicleRef; 2] = refs.try_into().expect("two vehicles");
            self.obs[p].events.push(WorldEvent::Collision {
                collider,
                victim,
                avoidable_by_ideal_brake: None,
            });
        }
        type Event = fn(VehicleRef) -> WorldEvent;
        let singles: [(Vec<String>, Event); 3] = [
            (events.teleports, |vehicle| WorldEvent::Teleport { vehicle }),
            (events.arrived, |vehicle| WorldEvent::Arrived { vehicle }),
            (events.removed, |vehicle| WorldEvent::Removed { vehicle }),
        ];
        for (ids, event) in singles {
            for id in ids {
                let (p, mut refs) = self.attribute(std::slice::from_ref(&id));
                self.obs[p].events.push(event(refs.remove(0)));
            }
        }
    }

    /// The platoon an event concerns (the first platoon when none of its vehicles is a platoon's,
    /// e.g. a background vehicle's teleport), and the vehicles as that platoon names them.
    fn attribute(&self, ids: &[String]) -> (usize, Vec<VehicleRef>) {
        let p = ids
            .iter()
            .find_map(|id| self.owner.get(id).map(|o| o.0))
            .unwrap_or(0);
        let refs = ids
            .iter()
            .map(|id| match self.owner.get(id) {
                Some(&(q, i)) if q == p => VehicleRef::Platoon(i),
                _ => VehicleRef::Other(id.clone()),
            })
            .collect();
        (p, refs)
    }
}

impl SumoPlatoon {
    /// Whether vehicle i (0: the leader) is a member its controller drives.
    fn member(&self, i: usize) -> bool {
        i == 0 || self.conductor.as_ref().is_none_or(|c| c.member(i))
    }

    /// This platoon's observation from its rows among `all` (the bridge's) and its CC followers'
    /// accelerations.
    fn fill(
        &mut self,
        step: u64,
        t: f64,
        all: &[VehicleRow],
        cc_accel_mps2: &[f64],
        o: &mut Observation,
    ) {
        let rows = || self.rows.iter().map(|&r| &all[r]);
        o.truth.vehicles.extend(
            rows()
                .zip(&self.initial_position_m)
                .map(|(r, p0)| VehicleTruth {
                    present: r.present,
                    position_m: p0 + r.odometer_m,
                    speed_mps: r.speed_mps,
                    accel_mps2: r.accel_mps2,
                }),
        );
        o.finished = rows()
            .enumerate()
            .any(|(i, r)| !r.present && self.member(i));
        let accel = self.accelerations(all);
        self.broadcasts(step, all, &accel, cc_accel_mps2, o);
        self.measure(step, t, all, &accel, o);
        self.sensors
            .read(&o.truth.measurements, &mut o.sensed.measurements);
        if let Some(c) = &mut self.conductor {
            o.sensed.links.extend_from_slice(c.links());
            o.events.extend(c.take_events());
        }
    }

    /// Each vehicle's acceleration as its accelerometer reads it. An on-board accelerometer
    /// reads the plant; SUMO's value is the mean over the last step. A follower that SUMO's CC
    /// model drives has no plant of ours: SUMO's value it is.
    fn accelerations(&self, all: &[VehicleRow]) -> Vec<f64> {
        let plant_accel = std::iter::once(self.plants.leader.as_ref().map(|l| l.state[2])).chain(
            self.plants
                .followers
                .iter()
                .zip(&self.in_world)
                .zip(1..)
                .map(|((f, cc), i)| (!cc && self.member(i)).then_some(f.state[2])),
        );
        self.rows
            .iter()
            .map(|&r| &all[r])
            .zip(plant_accel)
            .map(|(r, plant)| match (self.sumo.accel_sensor, plant) {
                (AccelSensor::Plant, Some(a)) => a,
                _ => r.accel_mps2,
            })
            .collect()
    }

    /// The broadcasts sent on behalf of the leader and of the CC followers this step.
    fn broadcasts(
        &mut self,
        step: u64,
        all: &[VehicleRow],
        accel: &[f64],
        cc_accel_mps2: &[f64],
        o: &mut Observation,
    ) {
        let row = |i: usize| &all[self.rows[i]];
        if self.leader_broadcasts {
            let b = leader_broadcast(step, row(0).speed_mps, accel[0]);
            o.sensed.broadcasts.push(b);
        }
        // A CC follower's controller acceleration of step k - 1 is known only now: its broadcast
        // carries the step-(k - 1) data, stamped k - 1, so receivers hold it from step k on.
        // At its first step (k = 0) a platoon's CC accelerations are not reported yet: none is read.
        for (j, (c, prev)) in self.cc.iter().zip(&mut self.cc_previous).enumerate() {
            if self.radio_on && step > 0 {
                o.sensed.broadcasts.push(V2v {
                    vehicle: c.follower as u32,
                    seq: step - 1,
                    speed_mps: prev.0,
                    accel_mps2: prev.1,
                    desired_accel_mps2: cc_accel_mps2[j],
                });
            }
            *prev = (all[self.rows[c.follower]].speed_mps, accel[c.follower]);
        }
    }

    /// What exact sensors read for each follower, and its hidden dynamics; a member whose radar
    /// lost its predecessor ends the run.
    fn measure(&self, step: u64, t: f64, all: &[VehicleRow], accel: &[f64], o: &mut Observation) {
        let row = |i: usize| &all[self.rows[i]];
        for (i, f) in self.plants.followers.iter().enumerate() {
            let own = row(i + 1);
            let preceding_speed_mps = match self.radar_target_speed(i + 1, all) {
                Some(v) => v,
                None => {
                    let watched = row(i).present || self.conductor.is_some();
                    if own.present && self.member(i + 1) && watched {
                        o.events.push(WorldEvent::LostPredecessor {
                            follower: i as u32 + 1,
                            seen: own.leader_id().map(str::to_string),
                        });
                        o.finished = true;
                    }
                    row(i).speed_mps
                }
            };
            o.truth.measurements.push(Measurement {
                seq: step,
                time_s: t,
                speed_mps: own.speed_mps,
                accel_mps2: accel[i + 1],
                preceding_speed_mps,
                gap_m: own.gap_m(),
                missing: Missing::NONE,
            });
            o.truth.hidden.push(f.hidden(t));
        }
    }

    /// The speed of what follower i's radar is locked on: its predecessor in a fixed platoon;
    /// with manoeuvres, whatever SUMO says is ahead (a member, or a car of the traffic). None
    /// when the radar sees something else, or nothing.
    fn radar_target_speed(&self, i: usize, all: &[VehicleRow]) -> Option<f64> {
        let target = all[self.rows[i]].leader_id();
        if target == Some(self.ids[i - 1].as_str()) {
            return Some(all[self.rows[i - 1]].speed_mps);
        }
        self.conductor.as_ref()?;
        let target = target?;
        if let Some(j) = self.ids.iter().position(|id| id == target) {
            return Some(all[self.rows[j]].speed_mps);
        }
        self.foreign_speed_mps[i - 1]
    }
}
