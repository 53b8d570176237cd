//! The pure-model world: the road is a straight line in Rust.

use super::actuator::CommandPath;
use super::ideal_brake::IdealBrakes;
use super::plants::{Plants, VirtualLeader};
use super::sensors::Sensors;
use super::{leader_broadcast, Observation, VehicleRef, VehicleTruth, World, WorldEvent};
use crate::core::{Command, Measurement, Missing};
use crate::error::InputError;
use crate::scenario::Scenario;

/// Platoons on straight lines of their own, gaps from the plants' positions.
pub struct PureWorld {
    platoons: Vec<PurePlatoon>,
    /// Platoon p's last sample at index p.
    obs: Vec<Observation>,
    /// The world's step, which platoon p's is once it has departed.
    step: u64,
}

/// One platoon on its line.
struct PurePlatoon {
    leader: VirtualLeader,
    /// The followers' plants (the leader is `leader`).
    plants: Plants,
    commands: CommandPath,
    sensors: Sensors,
    vehicle_length_m: f64,
    control_period_s: f64,
    leader_broadcasts: bool,
    /// The world step it enters at.
    depart_step: u64,
    /// Its own step, counted from its departure.
    step: u64,
    /// Whether each follower overlapped its predecessor at the last sample (a collision is reported once).
    overlapping: Vec<bool>,
    /// Each follower's ideal brake, the floor its collisions are judged against.
    floors: IdealBrakes,
}

impl PureWorld {
    /// Each platoon's initial state. A SUMO-driven leader has no pure-model counterpart.
    pub fn new(platoons: &[Scenario]) -> Result<Self, InputError> {
        Ok(Self {
            platoons: platoons
                .iter()
                .map(PurePlatoon::new)
                .collect::<Result<_, _>>()?,
            obs: vec![Observation::default(); platoons.len()],
            step: 0,
        })
    }
}

impl PurePlatoon {
    fn new(s: &Scenario) -> Result<Self, InputError> {
        if let Some(key) = s.sumo_only_law() {
            return Err(InputError::new(
                &s.path,
                key,
                "sumo_cc is SUMO's own CC car-following model and runs only in SUMO: use `platoon run`, or another law for the pure model",
            ));
        }
        if let Some(m) = s.sections.manoeuvres.first() {
            return Err(InputError::new(
                &s.path,
                "manoeuvres[1].kind",
                format!(
                    "a {} needs SUMO's road, lanes and traffic: run this scenario with `platoon run`",
                    m.kind()
                ),
            ));
        }
        let mut plants = Plants::new(s);
        let Some(leader) = plants.leader.take() else {
            return Err(InputError::new(
                &s.path,
                "leader.kind",
                "the pure-model backend needs a virtual leader; run this scenario with `platoon run`",
            ));
        };
        Ok(Self {
            leader,
            plants,
            commands: CommandPath::new(s),
            sensors: Sensors::new(&s.realism.sensors, s.follower_count(), s.run.seed),
            vehicle_length_m: s.vehicles.length_m,
            control_period_s: s.control_period_s,
            leader_broadcasts: s.leader_broadcasts,
            depart_step: s.depart_step,
            step: 0,
            overlapping: vec![false; s.follower_count()],
            floors: IdealBrakes::new(s),
        })
    }

    fn time(&self) -> f64 {
        self.step as f64 * self.control_period_s
    }

    fn observe(&mut self, o: &mut Observation) {
        let t = self.time();
        let leader = self.leader.state;
        o.reset(self.step, t);
        let states = std::iter::once(leader).chain(self.plants.followers.iter().map(|f| f.state));
        o.truth.vehicles.extend(states.map(|x| VehicleTruth {
            present: true,
            position_m: x[0],
            speed_mps: x[1],
            accel_mps2: x[2],
        }));
        if self.leader_broadcasts {
            let b = leader_broadcast(self.step, leader[1], leader[2]);
            o.sensed.broadcasts.push(b);
        }
        for (i, f) in self.plants.followers.iter().enumerate() {
            let (pre, own) = (o.truth.vehicles[i], o.truth.vehicles[i + 1]);
            let gap_m = pre.position_m - own.position_m - self.vehicle_length_m;
            let floor_collided = self
                .floors
                .observe(i, pre.position_m - self.vehicle_length_m);
            o.truth.measurements.push(Measurement {
                seq: self.step,
                time_s: t,
                speed_mps: own.speed_mps,
                accel_mps2: own.accel_mps2,
                preceding_speed_mps: pre.speed_mps,
                gap_m,
                missing: Missing::NONE,
            });
            o.truth.hidden.push(f.hidden(t));
            if gap_m < 0.0 && !self.overlapping[i] {
                o.events.push(WorldEvent::Collision {
                    collider: VehicleRef::Platoon(i as u32 + 1),
                    victim: VehicleRef::Platoon(i as u32),
                    avoidable_by_ideal_brake: Some(!floor_collided),
                });
            }
            self.overlapping[i] = gap_m < 0.0;
        }
        self.sensors
            .read(&o.truth.measurements, &mut o.sensed.measurements);
    }

    fn apply(&mut self, commands: &mut [Command], o: &mut Observation) -> anyhow::Result<()> {
        let t = self.time();
        let forces = self.commands.forces(commands, &mut o.applied);
        let (h, n) = (self.plants.plant_step_s, self.plants.substeps);
        self.leader.advance(t, h, n);
        self.plants.advance(forces, t)?;
        self.floors.advance(t, h, n);
        self.step += 1;
        Ok(())
    }
}

impl World for PureWorld {
    fn observe(&mut self) -> anyhow::Result<()> {
        for (p, o) in self.platoons.iter_mut().zip(&mut self.obs) {
            if self.step < p.depart_step {
                o.reset(0, 0.0);
                o.waiting = true;
            } else {
                p.observe(o);
            }
        }
        Ok(())
    }

    fn observations(&self) -> &[Observation] {
        &self.obs
    }

    fn apply(&mut self, commands: &mut [Vec<Command>]) -> anyhow::Result<()> {
        for ((p, o), c) in self.platoons.iter_mut().zip(&mut self.obs).zip(commands) {
            if !o.waiting {
                p.apply(c, o)?;
            }
        }
        self.step += 1;
        Ok(())
    }

    fn backend(&self) -> &'static str {
        "pure"
    }
}
