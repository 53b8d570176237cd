//! The sampled-data loop of one follower, linearised: the plant of eq. Model integrated over T by
//! the scenario's RK4 under the held force, and the controller stepped exactly as
//! `core::et_eso_dsc::EtEsoDsc::step` steps it (q_hat, u, trigger, observer and filters under the
//! law's discretisation, its command line of d_law periods).
//!
//! The trigger is taken as time-triggered (the ESO receives u at every sample, M = 0): between
//! events the ESO runs open-loop on a held gamma, which no fixed linear map describes. The law's
//! force limits are left out: near the equilibrium no limit is hit, and the anti-windup
//! compensator stays at 0 (whether the limits are hit from the initial states, only a simulation
//! tells). The plant feels a force d_plant periods after it was issued.
//! State x = (e, v, a, s, beta_1, beta_2, u_{k-D}, ..., u_{k-1}) with D = max(d_law, d_plant):
//! the issued forces still in flight, oldest first. The preceding vehicle drives at the constant
//! cruise speed v*, the disturbance is zero (it is an input, not a parameter of the
//! linearisation). Equilibrium: e = 0, v = v*, a = 0, u* = c v*^2 + m g mu, s = -b_hat u*,
//! beta_1 = v*/h1, beta_2 = 0, every force in flight u*. The Jacobian of the one-step map is taken
//! by central differences; the loop is locally stable iff its spectral radius is < 1. Pure.

use nalgebra::{DMatrix, DVector, Schur};
use serde::Serialize;

use super::{DesignInput, FollowerCase, ParameterBox};
use crate::core::delay_line::DelayLine;
use crate::core::dsc::DscGains;
use crate::core::eso::EsoGains;
use crate::core::et_eso_dsc::{ActuatorModel, EtEsoDsc};
use crate::core::lower_level::NominalVehicle;
use crate::core::message::{Measurement, Missing};
use crate::core::plant::{Disturbance, FollowerParams, RoadLoad, State, G};

/// The loop state (e, v, a, s, beta_1, beta_2, forces in flight).
pub type LoopState = DVector<f64>;

/// What enters one step besides the state: sensor errors, and the loop broken at the plant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LoopInput {
    /// Added to the sensed (gap, preceding speed, speed, accel): m, m/s, m/s, m/s^2.
    pub noise: [f64; 4],
    /// The force the plant feels instead of the loop's own, N (the loop broken there).
    pub plant_force: Option<f64>,
}
/// The one-step Jacobian.
pub type LoopMatrix = DMatrix<f64>;

/// Any bumper-to-bumper gap at e = 0: the loop only sees gap - desired gap.
const DESIRED_GAP_M: f64 = 4.0;

/// The states before the forces in flight.
const CORE_STATES: usize = 6;

/// One follower's sampled loop: gains at period T, the delays, the plant's RK4 step and the cruise speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampledLoop {
    pub eso: EsoGains,
    pub dsc: DscGains,
    /// d_law: the delay the law's observer is fed with, periods.
    pub law_delay_periods: usize,
    /// d_plant: the delay between an issued force and the plant, periods.
    pub plant_delay_periods: usize,
    /// Whether the law predicts its state d_law periods ahead.
    pub predictor: bool,
    /// T, s.
    pub period_s: f64,
    /// Largest RK4 step of the plant; the period is split into whole steps no longer than it, s.
    pub plant_step_s: f64,
    /// v*, m/s.
    pub speed_mps: f64,
}

impl SampledLoop {
    /// The loop of `eso`/`dsc` at period `period_s`, time-triggered, without delay.
    pub fn new(
        eso: EsoGains,
        dsc: DscGains,
        period_s: f64,
        plant_step_s: f64,
        speed_mps: f64,
    ) -> Self {
        Self {
            eso: EsoGains {
                m_threshold: 0.0,
                t: period_s,
                ..eso
            },
            dsc: DscGains { t: period_s, ..dsc },
            law_delay_periods: 0,
            plant_delay_periods: 0,
            predictor: false,
            period_s,
            plant_step_s,
            speed_mps,
        }
    }

    /// Follower `f`'s loop in `input`: its gains and actuator, the plant's step and delay, at
    /// the cruise speed.
    pub fn of(input: &DesignInput, f: &FollowerCase) -> Self {
        Self::new(
            f.eso,
            f.dsc,
            input.control_period_s,
            input.plant_step_s,
            input.cruise_speed_mps,
        )
        .with_delays(f.actuator.delay_periods, input.plant_delay_periods)
        .with_predictor(f.actuator.predictor)
    }

    /// The same loop with the law's and the plant's delays, periods.
    pub fn with_delays(self, law: usize, plant: usize) -> Self {
        Self {
            law_delay_periods: law,
            plant_delay_periods: plant,
            ..self
        }
    }

    /// The same loop with or without the law's predictor.
    pub fn with_predictor(self, predictor: bool) -> Self {
        Self { predictor, ..self }
    }

    /// The same loop at another period, the delays held in periods.
    pub fn at_period(self, period_s: f64) -> Self {
        Self::new(
            self.eso,
            self.dsc,
            period_s,
            self.plant_step_s,
            self.speed_mps,
        )
        .with_delays(self.law_delay_periods, self.plant_delay_periods)
        .with_predictor(self.predictor)
    }

    /// D = max(d_law, d_plant), the forces in flight.
    fn in_flight(&self) -> usize {
        self.law_delay_periods.max(self.plant_delay_periods)
    }

    /// The state's dimension.
    pub fn dimension(&self) -> usize {
        CORE_STATES + self.in_flight()
    }

    fn measurement(&self, x: &LoopState) -> Measurement {
        self.sensed(x, &[0.0; 4])
    }

    /// The measurement of `x` plus `n` = (gap, preceding speed, speed, accel) added by the sensors.
    fn sensed(&self, x: &LoopState, n: &[f64; 4]) -> Measurement {
        Measurement {
            seq: 1,
            time_s: 0.0,
            speed_mps: x[1] + n[2],
            accel_mps2: x[2] + n[3],
            preceding_speed_mps: self.speed_mps + n[1],
            gap_m: DESIRED_GAP_M + x[0] + n[0],
            missing: Missing::NONE,
        }
    }

    /// The controller holding s, beta_1, beta_2 and its last d_law forces of `x`, past its first sample.
    fn controller(&self, x: &LoopState) -> EtEsoDsc {
        let mut c = EtEsoDsc::new(
            self.eso,
            self.dsc,
            DESIRED_GAP_M,
            NominalVehicle::pure_lag(1.0),
            ActuatorModel {
                limits: None,
                delay_periods: self.law_delay_periods,
                predictor: self.predictor,
            },
        );
        c.step(&self.measurement(x)); // initialises the filters; overwritten below
        c.eso.s = x[3];
        c.dsc.beta1 = x[4];
        c.dsc.beta2 = x[5];
        let flight = x.as_slice()[CORE_STATES..].to_vec();
        c.line = DelayLine::from_pending(&flight[flight.len() - self.law_delay_periods..]);
        c
    }

    /// x_{k+1} = F(x_k): one control step, then the plant over T under the force issued d_plant ago.
    pub fn step(&self, params: &FollowerParams, x: &LoopState) -> LoopState {
        self.step_with(params, x, &LoopInput::default()).0
    }

    /// One step under `input`; also the force issued and the force that would reach the plant.
    pub fn step_with(
        &self,
        params: &FollowerParams,
        x: &LoopState,
        input: &LoopInput,
    ) -> (LoopState, f64, f64) {
        let mut c = self.controller(x);
        let u = c.step(&self.sensed(x, &input.noise)).force_n;
        let d = self.in_flight();
        let closed = match self.plant_delay_periods {
            0 => u,
            dp => x[CORE_STATES + d - dp],
        };
        let force = input.plant_force.unwrap_or(closed);
        let n = (self.period_s / self.plant_step_s - 1e-9).ceil().max(1.0) as u32;
        let h = self.period_s / n as f64;
        let plant = params.integrate(&State::new(0.0, x[1], x[2]), force, 0.0, h, n);
        let mut next = LoopState::zeros(self.dimension());
        next[0] = x[0] + self.speed_mps * self.period_s - plant[0]; // eq. be_i, predecessor at v*
        next[1] = plant[1];
        next[2] = plant[2];
        next[3] = c.eso.s;
        next[4] = c.dsc.beta1;
        next[5] = c.dsc.beta2;
        if d > 0 {
            for k in 0..d - 1 {
                next[CORE_STATES + k] = x[CORE_STATES + k + 1];
            }
            next[CORE_STATES + d - 1] = u;
        }
        (next, u, closed)
    }

    /// The equilibrium at cruise speed v* for the vehicle `params`.
    pub fn equilibrium(&self, params: &FollowerParams) -> LoopState {
        let v = self.speed_mps;
        let u = params.c * v * v + params.m * G * params.mu;
        let mut x = LoopState::from_element(self.dimension(), u);
        x.as_mut_slice()[..CORE_STATES].copy_from_slice(&[
            0.0,
            v,
            0.0,
            -self.eso.b_hat * u,
            v / self.dsc.h1,
            0.0,
        ]);
        x
    }

    /// dF/dx at the equilibrium, by central differences.
    pub fn jacobian(&self, params: &FollowerParams) -> LoopMatrix {
        jacobian(|x| self.step(params, x), &self.equilibrium(params))
    }

    /// The spectral radius at `params`; infinite when it cannot be computed.
    pub fn radius(&self, params: &FollowerParams) -> f64 {
        spectral_radius(&self.jacobian(params)).unwrap_or(f64::INFINITY)
    }
}

/// The Jacobian of `f` at `x0` by central differences, step 1e-6 max(1, |x_j|).
pub fn jacobian(f: impl Fn(&LoopState) -> LoopState, x0: &LoopState) -> LoopMatrix {
    let n = x0.len();
    let mut j = LoopMatrix::zeros(n, n);
    for k in 0..n {
        let h = 1e-6 * x0[k].abs().max(1.0);
        let (mut up, mut down) = (x0.clone(), x0.clone());
        up[k] += h;
        down[k] -= h;
        j.set_column(k, &((f(&up) - f(&down)) / (2.0 * h)));
    }
    j
}

/// max |lambda| of `m`; None when the Schur iteration does not converge (e.g. a NaN entry).
pub fn spectral_radius(m: &LoopMatrix) -> Option<f64> {
    let schur = Schur::try_new(m.clone(), f64::EPSILON, 10_000)?;
    Some(
        schur
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max),
    )
}

/// The 2^4 corners of (m, c, mu, tau) in the box, without disturbance.
pub fn corners(p: &ParameterBox) -> Vec<FollowerParams> {
    (0..16)
        .map(|k: usize| FollowerParams {
            m: p.mass_kg[k & 1],
            c: p.air_drag_kg_per_m[(k >> 1) & 1],
            mu: p.rolling_resistance[(k >> 2) & 1],
            tau: p.inertial_delay_s[(k >> 3) & 1],
            sigma: Disturbance::NONE,
            road: RoadLoad::NONE,
        })
        .collect()
}

/// The largest stable plant input delay, searched upwards from the law's own d_law.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DelayMargin {
    pub periods: usize,
    pub seconds: f64,
    /// The search stopped at its cap (`MAX_DELAY_S`) still stable: the margin is at least this.
    pub at_cap: bool,
}

/// The longest plant delay the margin search tries, s (and at most `MAX_DELAY_PERIODS`).
pub const MAX_DELAY_S: f64 = 1.0;
const MAX_DELAY_PERIODS: usize = 400;

/// The worst spectral radius over the corners at period `t`, the delays held in periods.
pub fn worst_radius(lp: &SampledLoop, corners: &[FollowerParams], t: f64) -> f64 {
    let at = lp.at_period(t);
    corners.iter().map(|p| at.radius(p)).fold(0.0, f64::max)
}

/// The largest stable T on the way up from `t0`: T grows by 2^(1/4) until the worst corner's
/// radius reaches 1, then bisection to 1e-3 relative; None when `t0` is already unstable or no
/// instability appears below 1 s.
pub fn largest_stable_period(lp: &SampledLoop, corners: &[FollowerParams], t0: f64) -> Option<f64> {
    let stable = |t| worst_radius(lp, corners, t) < 1.0;
    if !stable(t0) {
        return None;
    }
    let (mut lo, mut hi) = (t0, t0);
    while stable(hi) {
        lo = hi;
        hi *= 2f64.powf(0.25);
        if hi > 1.0 {
            return None;
        }
    }
    while (hi - lo) > 1e-3 * lo {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo)
}

/// The largest plant delay, in periods, from d_law upwards, at which `params` stays stable: the
/// delay doubles until the loop is unstable, then bisection. None when d_law itself is unstable.
pub fn delay_margin(lp: &SampledLoop, params: &FollowerParams) -> Option<DelayMargin> {
    let cap = ((MAX_DELAY_S / lp.period_s).floor() as usize).min(MAX_DELAY_PERIODS);
    let d0 = lp.law_delay_periods;
    let stable = |d: usize| lp.with_delays(d0, d).radius(params) < 1.0;
    let margin = |periods: usize, at_cap| DelayMargin {
        periods,
        seconds: periods as f64 * lp.period_s,
        at_cap,
    };
    if !stable(d0) {
        return None;
    }
    let (mut lo, mut hi) = (d0, (2 * d0).max(d0 + 1));
    while stable(hi.min(cap)) {
        if hi >= cap {
            return Some(margin(cap.max(d0), true));
        }
        lo = hi;
        hi *= 2;
    }
    let mut hi = hi.min(cap);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(margin(lo, false))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::discretisation::Discretisation;
    use crate::core::dsc::PAPER_GAINS;

    fn paper_loop(t: f64) -> SampledLoop {
        let eso = EsoGains {
            l: 1200.0,
            b_hat: 0.003,
            m_threshold: 50.0,
            t,
            discretisation: Discretisation::ForwardEuler,
        };
        let dsc = DscGains { t, ..PAPER_GAINS };
        SampledLoop::new(eso, dsc, t, 1e-4, 10.0)
    }

    fn car() -> FollowerParams {
        FollowerParams {
            m: 1500.0,
            c: 0.2,
            mu: 0.02,
            tau: 0.2,
            sigma: Disturbance::NONE,
            road: RoadLoad::NONE,
        }
    }

    #[test]
    fn equilibrium_is_a_fixed_point_of_the_step() {
        for lp in [paper_loop(1e-3), paper_loop(1e-3).with_delays(2, 3)] {
            let x = lp.equilibrium(&car());
            let next = lp.step(&car(), &x);
            assert!((&next - &x).amax() < 1e-9, "moved by {}", (next - x).amax());
        }
    }

    #[test]
    fn a_force_reaches_the_plant_after_the_plant_delay() {
        // Bump the newest force in flight: with d_plant = 2 it acts one step later, not now.
        let lp = paper_loop(1e-3).with_delays(0, 2);
        let mut x = lp.equilibrium(&car());
        let calm = lp.step(&car(), &x);
        x[7] += 1000.0;
        let next = lp.step(&car(), &x);
        assert_eq!(next[2], calm[2], "the bumped force acted at once");
        assert_eq!(next[6], x[7], "the line did not shift");
    }

    #[test]
    fn the_paper_gains_have_no_delay_margin_at_1_ms() {
        // The realism work: one period of input delay already diverges (issue 21).
        let lp = paper_loop(1e-3);
        let m = delay_margin(&lp, &car()).expect("stable without delay");
        assert_eq!(m.periods, 0, "{m:?}");
    }

    #[test]
    fn spectral_radius_of_known_matrices() {
        // A rotation by 0.3 rad scaled by 0.5 has |lambda| = 0.5; a Jordan block keeps its diagonal.
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let m = LoopMatrix::from_row_slice(2, 2, &[0.5 * c, -0.5 * s, 0.5 * s, 0.5 * c]);
        assert!((spectral_radius(&m).unwrap() - 0.5).abs() < 1e-12);
        let j = LoopMatrix::from_row_slice(2, 2, &[1.2, 1.0, 0.0, 1.2]);
        assert!((spectral_radius(&j).unwrap() - 1.2).abs() < 1e-12);
    }

    #[test]
    fn jacobian_of_a_linear_map_is_its_matrix() {
        let a = LoopMatrix::from_fn(6, 6, |i, j| (i as f64 + 1.0) * 0.1 - j as f64 * 0.05);
        let x0 = LoopState::from_vec(vec![1.0, 10.0, -2.0, 3.0, 5.0, 0.0]);
        assert!((jacobian(|x| &a * x, &x0) - &a).amax() < 1e-8);
    }

    #[test]
    fn paper_gains_stable_at_1_ms_and_unstable_at_10_ms() {
        // NOTES.md: the held-output loop is stable at 1 ms and diverges at 10 ms.
        let box_corners = corners(&ParameterBox {
            mass_kg: [1500.0, 2000.0],
            air_drag_kg_per_m: [0.2, 0.4],
            rolling_resistance: [0.02, 0.05],
            inertial_delay_s: [0.2, 0.4],
            disturbance: crate::scenario::file::DisturbanceBounds {
                decay_amplitude_mps3: [0.0, 0.0],
                decay_rate_per_s: [0.0, 0.0],
                sine_amplitude_mps3: [0.0, 0.0],
                sine_freq_rad_per_s: [0.0, 0.0],
            },
        });
        let lp = paper_loop(1e-3);
        assert!(worst_radius(&lp, &box_corners, 1e-3) < 1.0);
        assert!(worst_radius(&lp, &box_corners, 1e-2) > 1.0);
        let t = largest_stable_period(&lp, &box_corners, 1e-3).expect("a bound");
        assert!(t > 1e-3 && t < 1e-2, "largest stable T = {t}");
        assert!(worst_radius(&lp, &box_corners, t) < 1.0);
        assert!(worst_radius(&lp, &box_corners, t * 1.01) > 1.0);
    }
}
