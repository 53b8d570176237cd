//! The true plants every world integrates: the virtual leader and the followers, RK4 at the plant step.

use crate::core::leader::{advance_recorded, leader_input, LeaderDrive};
use crate::core::plant::{integrate, leader_derivative, FollowerParams, State};
use crate::scenario::{LeaderSpec, Scenario};
use crate::world::HiddenDynamics;

/// The virtual leader of eq. Model0.
#[derive(Clone, Debug)]
pub struct VirtualLeader {
    pub inertial_delay_s: f64,
    pub drive: LeaderDrive,
    pub state: State,
}

/// A recorded leader's speed this close below zero is round-off at a standstill, m/s.
const STANDSTILL_ROUND_OFF_MPS: f64 = 1e-9;

impl VirtualLeader {
    /// Advances over [t0, t0 + n h].
    pub fn advance(&mut self, t0: f64, h: f64, n: u32) {
        let tau0 = self.inertial_delay_s;
        match &self.drive {
            LeaderDrive::Manoeuvres(pulses) => {
                let f =
                    |t: f64, x: &State| leader_derivative(tau0, x, leader_input(pulses, tau0, t));
                self.state = integrate(f, t0, &self.state, h, n);
            }
            LeaderDrive::Recorded { profile, start_s } => {
                self.state = advance_recorded(profile, *start_s, tau0, &self.state, t0, h, n);
                let v = self.state[1];
                if v < 0.0 && v > -STANDSTILL_ROUND_OFF_MPS {
                    self.state[1] = 0.0;
                }
            }
        }
    }
}

/// One follower's hidden plant.
#[derive(Clone, Copy, Debug)]
pub struct FollowerPlant {
    pub params: FollowerParams,
    pub state: State,
}

impl FollowerPlant {
    /// Advances over [t0, t0 + n h] with the force held.
    pub fn advance(&mut self, force_n: f64, t0: f64, h: f64, n: u32) {
        self.state = self.params.integrate(&self.state, force_n, t0, h, n);
    }

    /// The hidden part of eq. q_i at time t.
    pub fn hidden(&self, t: f64) -> HiddenDynamics {
        HiddenDynamics {
            drift_mps3: self.params.drift(&self.state, t),
            input_gain: self.params.b(),
        }
    }
}

/// The plants of a scenario: a virtual leader when it has one, and every follower.
#[derive(Clone, Debug)]
pub struct Plants {
    pub leader: Option<VirtualLeader>,
    pub followers: Vec<FollowerPlant>,
    pub plant_step_s: f64,
    pub substeps: u32,
}

impl Plants {
    /// Initial plants of a scenario.
    pub fn new(s: &Scenario) -> Self {
        let leader = match &s.leader {
            LeaderSpec::Virtual {
                inertial_delay_s,
                pulses,
            } => Some(VirtualLeader {
                inertial_delay_s: *inertial_delay_s,
                drive: LeaderDrive::Manoeuvres(pulses.clone()),
                state: s.leader_initial,
            }),
            LeaderSpec::Recorded {
                inertial_delay_s,
                drive,
                ..
            } => Some(VirtualLeader {
                inertial_delay_s: *inertial_delay_s,
                drive: drive.clone(),
                state: s.leader_initial,
            }),
            LeaderSpec::Sumo { .. } => None,
        };
        Self {
            leader,
            followers: s
                .followers
                .iter()
                .map(|f| FollowerPlant {
                    params: f.params,
                    state: f.initial,
                })
                .collect(),
            plant_step_s: s.control_period_s / s.run.plant_substeps as f64,
            substeps: s.run.plant_substeps,
        }
    }

    /// Advances every plant over one control period from t0; a non-finite force is refused.
    pub fn advance(&mut self, forces_n: &[f64], t0: f64) -> anyhow::Result<()> {
        anyhow::ensure!(
            forces_n.len() == self.followers.len(),
            "got {} forces for {} followers",
            forces_n.len(),
            self.followers.len()
        );
        if let Some(i) = forces_n.iter().position(|u| !u.is_finite()) {
            anyhow::bail!(
                "follower {} was given a non-finite force {}",
                i + 1,
                forces_n[i]
            );
        }
        let (h, n) = (self.plant_step_s, self.substeps);
        if let Some(l) = &mut self.leader {
            l.advance(t0, h, n);
        }
        for (i, (f, &u)) in self.followers.iter_mut().zip(forces_n).enumerate() {
            f.advance(u, t0, h, n);
            anyhow::ensure!(
                f.state.iter().all(|x| x.is_finite()),
                "follower {}'s plant diverged: its state is no longer finite after t = {t0} s",
                i + 1
            );
        }
        Ok(())
    }
}
