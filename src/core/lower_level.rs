//! The lower-level step: desired acceleration to traction force for our nonlinear plant.
//!
//! Plant (eq. Model, [`crate::plant`]):
//! a' = -a/tau - c v^2/(m tau) - g mu/tau - 2 c v a/m + sigma(t) + u/(m tau),
//! whose steady state under a force u is a = u/m - c v^2/m - g mu. Inverting it with
//! NOMINAL parameters, as a real low-level controller must, gives u = m a_des + c v^2 + m g mu.
//! With c = mu = 0, sigma = 0 and the nominal mass equal to the true one the plant becomes
//! exactly a' = (a_des - a)/tau, the first-order lag SUMO's CC engine model uses
//! (`FirstOrderLagModel`, tauEngine default 0.5 s). SUMO steps that lag as
//! a_{k+1} = alpha a_des + (1 - alpha) a_k with alpha = dt/(tau + dt) (backward Euler),
//! clamped to the vType's [-decel, accel]: see [`sumo_first_order_lag_mps2`].
//! Pure: no I/O, no clock, no allocation; no feedback on the measured acceleration.

use super::bounds::{finite_and, Refusal};
use super::plant::G;

/// SUMO's default engine time constant, s (vType attribute `tauEngine`, key `cctau`).
pub const SUMO_ENGINE_TAU_S: f64 = 0.5;

/// The nominal vehicle a low-level controller believes in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NominalVehicle {
    /// Nominal m, kg.
    pub mass_kg: f64,
    /// Nominal c, air-drag coefficient, kg/m.
    pub air_drag_kg_per_m: f64,
    /// Nominal mu, rolling-resistance coefficient.
    pub rolling_resistance: f64,
}

impl NominalVehicle {
    /// A vehicle without drag or rolling resistance: the plant is then SUMO's pure lag.
    pub fn pure_lag(mass_kg: f64) -> Self {
        Self {
            mass_kg,
            air_drag_kg_per_m: 0.0,
            rolling_resistance: 0.0,
        }
    }

    /// Refuses non-finite values, m <= 0, c < 0 and mu < 0; the error names the key.
    pub fn validate(&self) -> Result<(), Refusal> {
        let (m, c, mu) = (
            self.mass_kg,
            self.air_drag_kg_per_m,
            self.rolling_resistance,
        );
        finite_and("mass_kg", m, m > 0.0, "> 0")?;
        finite_and("air_drag_kg_per_m", c, c >= 0.0, ">= 0")?;
        finite_and("rolling_resistance", mu, mu >= 0.0, ">= 0")
    }

    /// u = m a_des + c v^2 + m g mu, N.
    pub fn force_n(&self, desired_accel_mps2: f64, speed_mps: f64) -> f64 {
        let m = self.mass_kg;
        m * desired_accel_mps2
            + self.air_drag_kg_per_m * speed_mps * speed_mps
            + m * G * self.rolling_resistance
    }

    /// The inverse: a = (u - c v^2)/m - g mu, m/s^2; expresses a force law as a desired acceleration.
    pub fn accel_equivalent_mps2(&self, force_n: f64, speed_mps: f64) -> f64 {
        (force_n - self.air_drag_kg_per_m * speed_mps * speed_mps) / self.mass_kg
            - G * self.rolling_resistance
    }
}

/// One step of SUMO's `FirstOrderLagModel::getRealAcceleration`, without its [-decel, accel] clamp.
pub fn sumo_first_order_lag_mps2(
    accel_mps2: f64,
    desired_accel_mps2: f64,
    tau_s: f64,
    dt_s: f64,
) -> f64 {
    let alpha = dt_s / (tau_s + dt_s);
    alpha * desired_accel_mps2 + (1.0 - alpha) * accel_mps2
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Disturbance, FollowerParams, RoadLoad, State};

    const CAR: NominalVehicle = NominalVehicle {
        mass_kg: 1500.0,
        air_drag_kg_per_m: 0.5,
        rolling_resistance: 0.01,
    };

    #[test]
    fn hand_worked_force_and_inverse() {
        // m = 1500, c = 0.5, mu = 0.01, a_des = 1, v = 20:
        // 1500*1 + 0.5*400 + 1500*9.81*0.01 = 1500 + 200 + 147.15 = 1847.15 N.
        let u = CAR.force_n(1.0, 20.0);
        assert!((u - 1847.15).abs() < 1e-9, "{u}");
        // Inverse: (1847.15 - 200)/1500 - 0.0981 = 1.0981 - 0.0981 = 1.
        assert!((CAR.accel_equivalent_mps2(u, 20.0) - 1.0).abs() < 1e-12);
        // Zero force at standstill: -g mu = -0.0981.
        assert!((CAR.accel_equivalent_mps2(0.0, 0.0) + 0.0981).abs() < 1e-12);
    }

    #[test]
    fn round_trip() {
        for &(a, v) in &[(-3.0, 0.0), (0.0, 30.0), (2.5, 12.3)] {
            let back = CAR.accel_equivalent_mps2(CAR.force_n(a, v), v);
            assert!((back - a).abs() < 1e-12, "{a} {v} {back}");
        }
    }

    fn plant(n: NominalVehicle, tau: f64) -> FollowerParams {
        FollowerParams {
            m: n.mass_kg,
            c: n.air_drag_kg_per_m,
            mu: n.rolling_resistance,
            tau,
            sigma: Disturbance::NONE,
            road: RoadLoad::NONE,
        }
    }

    #[test]
    fn pure_lag_plant_is_sumos_first_order_lag() {
        // c = mu = sigma = 0, nominal m = true m: a' = -a/tau + m a_des/(m tau) = (a_des - a)/tau.
        let n = NominalVehicle::pure_lag(1200.0);
        let p = plant(n, 0.5);
        let (v, a, a_des) = (17.0, -0.4, 1.1);
        let x = State::new(0.0, v, a);
        let da = p.derivative(&x, n.force_n(a_des, v), 0.0)[2];
        assert!((da - (a_des - a) / 0.5).abs() < 1e-12, "{da}");
    }

    #[test]
    fn drag_leaves_only_its_derivative_term() {
        // With true = nominal, a' at a = a_des reduces to -2 c v a/m.
        let p = plant(CAR, 0.5);
        let (v, a) = (20.0, 1.0);
        let da = p.derivative(&State::new(0.0, v, a), CAR.force_n(a, v), 0.0)[2];
        // -2*0.5*20*1/1500 = -0.01333...
        assert!((da + 20.0 / 1500.0).abs() < 1e-12, "{da}");
        // At a = a_des = 0 the plant holds its speed.
        let da0 = p.derivative(&State::new(0.0, v, 0.0), CAR.force_n(0.0, v), 0.0)[2];
        assert!(da0.abs() < 1e-12, "{da0}");
    }

    #[test]
    fn sumo_lag_step() {
        // tau = 0.5, dt = 0.01: alpha = 0.01/0.51; from a = 0 towards 1: a = 1/51.
        let a = sumo_first_order_lag_mps2(0.0, 1.0, SUMO_ENGINE_TAU_S, 0.01);
        assert!((a - 1.0 / 51.0).abs() < 1e-15, "{a}");
        // A held command is a fixed point.
        assert!((sumo_first_order_lag_mps2(0.7, 0.7, 0.5, 0.1) - 0.7).abs() < 1e-15);
    }

    #[test]
    fn validate_names_the_key() {
        let bad = |n: NominalVehicle| n.validate().unwrap_err().0;
        assert!(CAR.validate().is_ok());
        assert_eq!(
            bad(NominalVehicle {
                mass_kg: 0.0,
                ..CAR
            }),
            "mass_kg"
        );
        assert_eq!(
            bad(NominalVehicle {
                mass_kg: f64::NAN,
                ..CAR
            }),
            "mass_kg"
        );
        assert_eq!(
            bad(NominalVehicle {
                air_drag_kg_per_m: -0.1,
                ..CAR
            }),
            "air_drag_kg_per_m"
        );
        assert_eq!(
            bad(NominalVehicle {
                rolling_resistance: f64::INFINITY,
                ..CAR
            }),
            "rolling_resistance"
        );
    }
}
