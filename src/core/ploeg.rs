//! Ploeg et al. (2011) CACC, as SUMO's Plexe CC model computes it.
//!
//! Ploeg, Scheepers, van Nunen, van de Wouw, Nijmeijer, "Design and experimental evaluation
//! of cooperative adaptive cruise control", ITSC 2011:
//! u_i' = (1/h) (-u_i + kp e_i + kd e_i' + u_{i-1}), e_i = gap - (r + h v_i),
//! e_i' = v_{i-1} - v_i - h a_i. Mirrors `MSCFModel_CC::_ploeg` and its caller `_v`
//! (eclipse-sumo 1.28, src/microsim/cfmodels/MSCFModel_CC.cpp):
//!
//! ```text
//! controllerAcceleration = vars->controllerAcceleration + _ploeg(veh, egoSpeed, predSpeed, predAcceleration, gap2pred);
//! return (1 / vars->ploegH * (-vars->controllerAcceleration
//!         + vars->ploegKp * (gap2pred - (2 + vars->ploegH * egoSpeed))
//!         + vars->ploegKd * (predSpeed - egoSpeed - vars->ploegH * veh->getAcceleration())
//!         + predAcceleration)) * TS;
//! ```
//!
//! One forward-Euler step of the integrator with the step length TS; r = 2 m hard-coded.
//! In SUMO u_i starts at 0 (`controllerAcceleration(0)`), stays 0 until the first `ccpsa`
//! packet (`frontInitialized`), and is overwritten after each step by the command actually
//! applied (`(vPos - v)/TS` clamped to `ccumin`/`ccumax`), so write that back into
//! [`Ploeg::desired_accel_mps2`] to reproduce SUMO. a_i is `veh->getAcceleration()`, the
//! vehicle's actual acceleration over the last step, not its command. u_{i-1} is the
//! predecessor's controller acceleration when `ccca` = 1 (default), else its actual one;
//! v_{i-1} is the radar speed, not the received one.
//! Pure: no I/O, no clock, no allocation.

use super::bounds::{finite_and, Refusal};

/// SUMO's default time gap h, s (vType attribute `ploegH`, key `ccph`).
pub const SUMO_TIME_GAP_S: f64 = 0.5;
/// SUMO's default kp, 1/s^2 (vType attribute `ploegKp`, key `ccpkp`).
pub const SUMO_KP: f64 = 0.2;
/// SUMO's default kd, 1/s (vType attribute `ploegKd`, key `ccpkd`).
pub const SUMO_KD: f64 = 0.7;
/// The standstill distance r SUMO hard-codes as the literal `2` in `_ploeg`, m.
pub const SUMO_STANDSTILL_GAP_M: f64 = 2.0;

/// Gains of Ploeg's CACC.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PloegParams {
    /// h, the time gap, s.
    pub time_gap_s: f64,
    /// kp, gain on the spacing error, 1/s^2.
    pub kp: f64,
    /// kd, gain on its derivative, 1/s.
    pub kd: f64,
    /// r, the gap kept at standstill, m.
    pub standstill_gap_m: f64,
}

impl Default for PloegParams {
    /// SUMO's defaults: h = 0.5 s, kp = 0.2, kd = 0.7, r = 2 m.
    fn default() -> Self {
        Self {
            time_gap_s: SUMO_TIME_GAP_S,
            kp: SUMO_KP,
            kd: SUMO_KD,
            standstill_gap_m: SUMO_STANDSTILL_GAP_M,
        }
    }
}

impl PloegParams {
    /// Refuses non-finite values, h <= 0, kp <= 0, kd < 0 and r < 0; the error names the key.
    pub fn validate(&self) -> Result<(), Refusal> {
        let Self {
            time_gap_s: h,
            kp,
            kd,
            standstill_gap_m: r,
        } = *self;
        finite_and("time_gap_s", h, h > 0.0, "> 0")?;
        finite_and("kp", kp, kp > 0.0, "> 0")?;
        finite_and("kd", kd, kd >= 0.0, ">= 0")?;
        finite_and("standstill_gap_m", r, r >= 0.0, ">= 0")
    }
}

/// Ploeg's CACC for one follower; its state is the integrated u_i.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Ploeg {
    pub params: PloegParams,
    /// u_i, the controller's desired acceleration, m/s^2; 0 initially as in SUMO.
    pub desired_accel_mps2: f64,
}

impl Ploeg {
    /// A controller with u_i = 0.
    pub fn new(params: PloegParams) -> Self {
        Self {
            params,
            desired_accel_mps2: 0.0,
        }
    }

    /// u_i += dt * u_i' in `_v`'s order; returns (and stores) the new u_i.
    pub fn step(
        &mut self,
        speed_mps: f64,
        accel_mps2: f64,
        preceding_speed_mps: f64,
        preceding_desired_accel_mps2: f64,
        gap_m: f64,
        dt_s: f64,
    ) -> f64 {
        let PloegParams {
            time_gap_s: h,
            kp,
            kd,
            standstill_gap_m: r,
        } = self.params;
        let u = self.desired_accel_mps2;
        let du = (1.0 / h
            * (-u
                + kp * (gap_m - (r + h * speed_mps))
                + kd * (preceding_speed_mps - speed_mps - h * accel_mps2)
                + preceding_desired_accel_mps2))
            * dt_s;
        self.desired_accel_mps2 = u + du;
        self.desired_accel_mps2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sumo_defaults() {
        let p = PloegParams::default();
        assert_eq!(
            (p.time_gap_s, p.kp, p.kd, p.standstill_gap_m),
            (0.5, 0.2, 0.7, 2.0)
        );
        assert!(p.validate().is_ok());
        assert_eq!(Ploeg::new(p).desired_accel_mps2, 0.0);
    }

    #[test]
    fn equilibrium_is_a_fixed_point() {
        // gap = 2 + 0.5*20 = 12, equal speeds, a = 0, u_{i-1} = 0: u' = 0.
        let mut c = Ploeg::default();
        for _ in 0..10 {
            assert_eq!(c.step(20.0, 0.0, 20.0, 0.0, 12.0, 0.01), 0.0);
        }
    }

    #[test]
    fn hand_worked_steps() {
        let mut c = Ploeg::default();
        // Step 1, u = 0; v = 20, a = 0.1, vp = 21, up = 0.5, gap = 14, dt = 0.1:
        // e = 14 - (2 + 10) = 2, e' = 21 - 20 - 0.5*0.1 = 0.95.
        // u' = (1/0.5) (0 + 0.2*2 + 0.7*0.95 + 0.5) = 2 * 1.565 = 3.13; u = 0.313.
        let u1 = c.step(20.0, 0.1, 21.0, 0.5, 14.0, 0.1);
        assert!((u1 - 0.313).abs() < 1e-12, "{u1}");
        // Step 2, same inputs, u = 0.313: u' = 2 (1.565 - 0.313) = 2.504; u = 0.313 + 0.2504.
        let u2 = c.step(20.0, 0.1, 21.0, 0.5, 14.0, 0.1);
        assert!((u2 - 0.5634).abs() < 1e-12, "{u2}");
        assert_eq!(c.desired_accel_mps2, u2);
    }

    #[test]
    fn mirrors_the_cpp_expression_bit_for_bit() {
        let (u0, v, a, vp, up, gap, ts) = (0.37, 23.1, -0.21, 22.4, -0.55, 13.3, 0.01);
        let (h, kp, kd) = (0.5, 0.2, 0.7);
        let cpp =
            u0 + (1.0 / h * (-u0 + kp * (gap - (2.0 + h * v)) + kd * (vp - v - h * a) + up)) * ts;
        let mut c = Ploeg {
            desired_accel_mps2: u0,
            ..Ploeg::default()
        };
        assert_eq!(c.step(v, a, vp, up, gap, ts), cpp);
    }

    #[test]
    fn validate_names_the_key() {
        let bad = |p: PloegParams| p.validate().unwrap_err().0;
        let d = PloegParams::default();
        assert_eq!(
            bad(PloegParams {
                time_gap_s: 0.0,
                ..d
            }),
            "time_gap_s"
        );
        assert_eq!(
            bad(PloegParams {
                time_gap_s: f64::NAN,
                ..d
            }),
            "time_gap_s"
        );
        assert_eq!(bad(PloegParams { kp: 0.0, ..d }), "kp");
        assert_eq!(bad(PloegParams { kd: -0.1, ..d }), "kd");
        assert_eq!(
            bad(PloegParams {
                kd: f64::INFINITY,
                ..d
            }),
            "kd"
        );
        assert_eq!(
            bad(PloegParams {
                standstill_gap_m: -2.0,
                ..d
            }),
            "standstill_gap_m"
        );
    }
}
