//! The followers' actuators between the command and the plant: an input delay, a rate limit and
//! traction, braking and tyre-friction limits, in that order. No I/O here.

use std::collections::VecDeque;

use super::guard::CommandGuard;
use crate::core::plant::G;
use crate::core::Command;
use crate::scenario::spec::realism::{ActuatorSpec, ForceBound};
use crate::scenario::Scenario;

impl ForceBound {
    fn newtons(self, mass_kg: f64) -> f64 {
        match self {
            ForceBound::Unlimited => f64::INFINITY,
            ForceBound::Newtons(f) => f,
            ForceBound::AccelMps2(a) => a * mass_kg,
        }
    }
}

/// What an actuator applied at a step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Applied {
    pub force_n: f64,
    /// A limit (traction, braking, friction or rate) changed the force it was asked for.
    pub saturated: bool,
}

/// One follower's actuator.
#[derive(Clone, Debug)]
struct Actuator {
    max_traction_n: f64,
    max_braking_n: f64,
    max_change_n: f64,
    /// Forces issued but not yet acting, oldest first; starts as `delay_steps` zeros.
    line: VecDeque<f64>,
    last_n: f64,
}

impl Actuator {
    fn apply(&mut self, commanded_n: f64) -> Applied {
        self.line.push_back(commanded_n);
        let asked = self
            .line
            .pop_front()
            .expect("the line holds this step's force");
        let rated = asked.clamp(
            self.last_n - self.max_change_n,
            self.last_n + self.max_change_n,
        );
        let force_n = rated.clamp(-self.max_braking_n, self.max_traction_n);
        self.last_n = force_n;
        Applied {
            force_n,
            saturated: force_n != asked,
        }
    }
}

/// Every follower's actuator, or none (the command is the force).
#[derive(Clone, Debug)]
pub struct Actuators(Option<Vec<Actuator>>);

impl Actuators {
    /// Actuators of `spec` for followers of true masses `masses_kg`, at control period `dt_s`.
    pub fn new(spec: Option<&ActuatorSpec>, masses_kg: &[f64], dt_s: f64) -> Self {
        Self(spec.map(|s| {
            masses_kg
                .iter()
                .map(|&m| {
                    let friction_n = s.tyre_friction.map_or(f64::INFINITY, |mu| mu * m * G);
                    Actuator {
                        max_traction_n: s.max_traction.newtons(m).min(friction_n),
                        max_braking_n: s.max_braking.newtons(m).min(friction_n),
                        max_change_n: s.rate_limit_n_per_s.map_or(f64::INFINITY, |r| r * dt_s),
                        line: std::iter::repeat_n(0.0, s.delay_steps).collect(),
                        last_n: 0.0,
                    }
                })
                .collect()
        }))
    }

    /// Follower i's actuator (index i - 1) as if it had been asked `force_n` all along: a car
    /// whose law takes it over from SUMO's driver.
    pub fn hold(&mut self, index: usize, force_n: f64) {
        if let Some(a) = self.0.as_mut().and_then(|a| a.get_mut(index)) {
            let f = force_n.clamp(-a.max_braking_n, a.max_traction_n);
            a.line.iter_mut().for_each(|x| *x = f);
            a.last_n = f;
        }
    }

    /// The forces the plants receive for this step's (screened) commands.
    pub fn apply(&mut self, commands: &[Command], out: &mut Vec<Applied>) {
        out.clear();
        match &mut self.0 {
            None => out.extend(commands.iter().map(|c| Applied {
                force_n: c.force_n,
                saturated: false,
            })),
            Some(a) => out.extend(a.iter_mut().zip(commands).map(|(a, c)| a.apply(c.force_n))),
        }
    }
}

/// Each follower's full braking force: its actuator's braking limit (tyre friction included)
/// within the plausibility guard's bound, N.
pub fn full_braking_n(s: &Scenario) -> Vec<f64> {
    s.followers
        .iter()
        .map(|f| {
            let m = f.params.m;
            let guard = m * s.vehicles.max_accel_mps2;
            s.realism.actuator.as_ref().map_or(guard, |a| {
                let friction_n = a.tyre_friction.map_or(f64::INFINITY, |mu| mu * m * G);
                a.max_braking.newtons(m).min(friction_n).min(guard)
            })
        })
        .collect()
}

/// The path from command to plant in every world: the plausibility guard, then the actuators.
#[derive(Clone, Debug)]
pub struct CommandPath {
    guard: CommandGuard,
    actuators: Actuators,
    forces_n: Vec<f64>,
}

impl CommandPath {
    /// The scenario's guard and actuators.
    pub fn new(s: &Scenario) -> Self {
        let masses: Vec<f64> = s.followers.iter().map(|f| f.params.m).collect();
        Self {
            guard: CommandGuard::new(s),
            actuators: Actuators::new(s.realism.actuator.as_ref(), &masses, s.control_period_s),
            forces_n: Vec::with_capacity(masses.len()),
        }
    }

    /// Follower i's actuator (index i - 1) as if it had been asked `force_n` all along.
    pub fn hold(&mut self, index: usize, force_n: f64) {
        self.actuators.hold(index, force_n);
    }

    /// Screens `commands` (an implausible one is replaced by the held one) and returns the force
    /// each plant receives, writing what each actuator applied to `applied`.
    pub fn forces(&mut self, commands: &mut [Command], applied: &mut Vec<Applied>) -> &[f64] {
        self.guard.screen(commands);
        self.actuators.apply(commands, applied);
        self.forces_n.clear();
        self.forces_n.extend(applied.iter().map(|a| a.force_n));
        &self.forces_n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn forces(spec: &ActuatorSpec, asked: &[f64]) -> Vec<Applied> {
        let mut a = Actuators::new(Some(spec), &[1000.0], 0.1);
        let mut out = Vec::new();
        asked
            .iter()
            .map(|&f| {
                a.apply(&[Command::computed(0, f, 0.0, 0.0)], &mut out);
                out[0]
            })
            .collect()
    }

    const FREE: ActuatorSpec = ActuatorSpec {
        max_traction: ForceBound::Unlimited,
        max_braking: ForceBound::Unlimited,
        tyre_friction: None,
        rate_limit_n_per_s: None,
        delay_steps: 0,
    };

    #[test]
    fn a_held_actuator_delivers_the_held_force_until_the_line_has_passed() {
        let spec = ActuatorSpec {
            max_traction: ForceBound::Newtons(4000.0),
            delay_steps: 2,
            ..FREE
        };
        let mut a = Actuators::new(Some(&spec), &[1000.0], 0.1);
        a.hold(0, 800.0);
        let mut out = Vec::new();
        let got: Vec<f64> = [100.0, 200.0, 300.0]
            .iter()
            .map(|&f| {
                a.apply(&[Command::computed(0, f, 0.0, 0.0)], &mut out);
                out[0].force_n
            })
            .collect();
        assert_eq!(got, [800.0, 800.0, 100.0]);
        a.hold(0, 9000.0);
        a.apply(&[Command::computed(0, 0.0, 0.0, 0.0)], &mut out);
        assert_eq!(out[0].force_n, 4000.0, "held within the traction limit");
    }

    #[test]
    fn limits_by_force_by_acceleration_and_by_friction() {
        let spec = ActuatorSpec {
            max_traction: ForceBound::AccelMps2(2.0),
            max_braking: ForceBound::Newtons(5000.0),
            ..FREE
        };
        let out = forces(&spec, &[1500.0, 2500.0, -6000.0]);
        assert_eq!(
            out.iter().map(|a| a.force_n).collect::<Vec<_>>(),
            [1500.0, 2000.0, -5000.0]
        );
        assert_eq!(
            out.iter().map(|a| a.saturated).collect::<Vec<_>>(),
            [false, true, true]
        );
        let icy = ActuatorSpec {
            tyre_friction: Some(0.1),
            ..spec
        };
        assert_eq!(forces(&icy, &[-6000.0])[0].force_n, -0.1 * 1000.0 * G);
    }

    #[test]
    fn delay_then_rate_limit() {
        let spec = ActuatorSpec {
            rate_limit_n_per_s: Some(1000.0),
            delay_steps: 2,
            ..FREE
        };
        let out = forces(&spec, &[500.0, 500.0, 500.0, 500.0]);
        // Two periods of zero, then at most 100 N per 0.1 s towards 500 N.
        assert_eq!(
            out.iter().map(|a| a.force_n).collect::<Vec<_>>(),
            [0.0, 0.0, 100.0, 200.0]
        );
        assert_eq!(
            out.iter().map(|a| a.saturated).collect::<Vec<_>>(),
            [false, false, true, true]
        );
    }
}
