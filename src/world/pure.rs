//! The pure-model world: the road is a straight line in Rust.

use super::plants::Plants;
use super::{Observation, VehicleTruth, World, WorldEvent};
use crate::core::{Measurement, V2v};
use crate::scenario::Scenario;

/// Vehicles on a straight line, gaps from the plants' positions.
pub struct PureWorld {
    plants: Plants,
    vehicle_length_m: f64,
    control_period_s: f64,
    step: u64,
    obs: Observation,
    /// Whether each follower overlapped its predecessor at the last sample (a collision is reported once).
    overlapping: Vec<bool>,
}

impl PureWorld {
    /// The scenario's initial state. A SUMO-driven leader has no pure-model counterpart.
    pub fn new(s: &Scenario) -> anyhow::Result<Self> {
        let plants = Plants::new(s);
        anyhow::ensure!(
            plants.leader.is_some(),
            "{}: leader.kind: the pure-model backend needs a virtual leader; run this scenario with `platoon run`",
            s.path.display()
        );
        Ok(Self {
            plants,
            vehicle_length_m: s.vehicle_length_m,
            control_period_s: s.control_period_s,
            step: 0,
            obs: Observation::default(),
            overlapping: vec![false; s.follower_count()],
        })
    }

    fn time(&self) -> f64 {
        self.step as f64 * self.control_period_s
    }
}

impl World for PureWorld {
    fn observe(&mut self) -> anyhow::Result<&Observation> {
        let t = self.time();
        let leader = self.plants.leader.as_ref().expect("checked in new").state;
        let o = &mut self.obs;
        o.reset(self.step, t);
        let states = std::iter::once(leader).chain(self.plants.followers.iter().map(|f| f.state));
        o.vehicles.extend(states.map(|x| VehicleTruth {
            present: true,
            position_m: x[0],
            speed_mps: x[1],
            accel_mps2: x[2],
        }));
        for (i, f) in self.plants.followers.iter().enumerate() {
            let (pre, own) = (o.vehicles[i], o.vehicles[i + 1]);
            o.measurements.push(Measurement {
                seq: self.step,
                time_s: t,
                speed_mps: own.speed_mps,
                accel_mps2: own.accel_mps2,
                preceding_speed_mps: pre.speed_mps,
                gap_m: pre.position_m - own.position_m - self.vehicle_length_m,
            });
            o.v2v.push(V2v {
                seq: self.step,
                accel_mps2: pre.accel_mps2,
            });
            o.hidden.push(f.hidden(t));
            let gap = o.measurements[i].gap_m;
            if gap < 0.0 && !self.overlapping[i] {
                o.events.push(WorldEvent::Collision {
                    collider: format!("follower {}", i + 1),
                    victim: format!("vehicle {i}"),
                });
            }
            self.overlapping[i] = gap < 0.0;
        }
        Ok(&self.obs)
    }

    fn apply(&mut self, forces_n: &[f64]) -> anyhow::Result<()> {
        self.plants.advance(forces_n, self.time())?;
        self.step += 1;
        Ok(())
    }

    fn backend(&self) -> &'static str {
        "pure"
    }
}
