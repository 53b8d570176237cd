//! The sampled-data loop of one follower, linearised: the plant of eq. Model integrated over T by
//! the scenario's RK4 under the held force, and the controller stepped exactly as
//! `core::et_eso_dsc::EtEsoDsc::step` steps it (q_hat, u, trigger, forward-Euler ESO and filters).
//!
//! The trigger is taken as time-triggered (the ESO receives u at every sample, M = 0): between
//! events the ESO runs open-loop on a held gamma, which no fixed linear map describes.
//! State x = (e, v, a, s, beta_1, beta_2); the preceding vehicle drives at the constant cruise
//! speed v*, the disturbance is zero (it is an input, not a parameter of the linearisation).
//! Equilibrium: e = 0, v = v*, a = 0, u* = c v*^2 + m g mu, s = -b_hat u*, beta_1 = v*/h1,
//! beta_2 = 0. The Jacobian of the one-step map is taken by central differences; the loop is
//! locally stable iff its spectral radius is < 1. Pure.

use nalgebra::{DMatrix, SMatrix, SVector, Schur};
use serde::Serialize;

use super::{Condition, DesignInput, ParameterBox};
use crate::core::dsc::DscGains;
use crate::core::eso::EsoGains;
use crate::core::et_eso_dsc::EtEsoDsc;
use crate::core::lower_level::NominalVehicle;
use crate::core::message::{Measurement, Missing};
use crate::core::plant::{Disturbance, FollowerParams, State, G};

/// The loop state (e, v, a, s, beta_1, beta_2).
pub type LoopState = SVector<f64, 6>;
/// The one-step Jacobian.
pub type LoopMatrix = SMatrix<f64, 6, 6>;

/// Any bumper-to-bumper gap at e = 0: the loop only sees gap - desired gap.
const DESIRED_GAP_M: f64 = 4.0;

/// One follower's sampled loop: gains at period T, the plant's RK4 step and the cruise speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampledLoop {
    pub eso: EsoGains,
    pub dsc: DscGains,
    /// T, s.
    pub period_s: f64,
    /// Largest RK4 step of the plant; the period is split into whole steps no longer than it, s.
    pub plant_step_s: f64,
    /// v*, m/s.
    pub speed_mps: f64,
}

impl SampledLoop {
    /// The loop of `eso`/`dsc` at period `period_s`, time-triggered.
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
            period_s,
            plant_step_s,
            speed_mps,
        }
    }

    fn measurement(&self, x: &LoopState) -> Measurement {
        Measurement {
            seq: 1,
            time_s: 0.0,
            speed_mps: x[1],
            accel_mps2: x[2],
            preceding_speed_mps: self.speed_mps,
            gap_m: DESIRED_GAP_M + x[0],
            missing: Missing::NONE,
        }
    }

    /// The controller holding s, beta_1, beta_2 of `x`, past its first sample.
    fn controller(&self, x: &LoopState) -> EtEsoDsc {
        let mut c = EtEsoDsc::new(
            self.eso,
            self.dsc,
            DESIRED_GAP_M,
            NominalVehicle::pure_lag(1.0),
        );
        c.step(&self.measurement(x)); // initialises the filters; overwritten below
        c.eso.s = x[3];
        c.dsc.beta1 = x[4];
        c.dsc.beta2 = x[5];
        c
    }

    /// x_{k+1} = F(x_k): one control step, then the plant over T under the held force.
    pub fn step(&self, params: &FollowerParams, x: &LoopState) -> LoopState {
        let mut c = self.controller(x);
        let u = c.step(&self.measurement(x)).force_n;
        let n = (self.period_s / self.plant_step_s - 1e-9).ceil().max(1.0) as u32;
        let h = self.period_s / n as f64;
        let plant = params.integrate(&State::new(0.0, x[1], x[2]), u, 0.0, h, n);
        LoopState::from([
            x[0] + self.speed_mps * self.period_s - plant[0], // eq. be_i, predecessor at v*
            plant[1],
            plant[2],
            c.eso.s,
            c.dsc.beta1,
            c.dsc.beta2,
        ])
    }

    /// The equilibrium at cruise speed v* for the vehicle `params`.
    pub fn equilibrium(&self, params: &FollowerParams) -> LoopState {
        let v = self.speed_mps;
        let u = params.c * v * v + params.m * G * params.mu;
        LoopState::from([0.0, v, 0.0, -self.eso.b_hat * u, v / self.dsc.h1, 0.0])
    }

    /// dF/dx at the equilibrium, by central differences.
    pub fn jacobian(&self, params: &FollowerParams) -> LoopMatrix {
        jacobian(|x| self.step(params, x), &self.equilibrium(params))
    }
}

/// The Jacobian of `f` at `x0` by central differences, step 1e-6 max(1, |x_j|).
pub fn jacobian(f: impl Fn(&LoopState) -> LoopState, x0: &LoopState) -> LoopMatrix {
    let mut j = LoopMatrix::zeros();
    for k in 0..6 {
        let h = 1e-6 * x0[k].abs().max(1.0);
        let (mut up, mut down) = (*x0, *x0);
        up[k] += h;
        down[k] -= h;
        j.set_column(k, &((f(&up) - f(&down)) / (2.0 * h)));
    }
    j
}

/// max |lambda| of `m`; None when the Schur iteration does not converge (e.g. a NaN entry).
pub fn spectral_radius<const N: usize>(m: &SMatrix<f64, N, N>) -> Option<f64> {
    let dynamic = DMatrix::from_column_slice(N, N, m.as_slice());
    let schur = Schur::try_new(dynamic, f64::EPSILON, 10_000)?;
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
        })
        .collect()
}

/// The spectral radius at one corner of the box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CornerRadius {
    pub follower: usize,
    pub mass_kg: f64,
    pub air_drag_kg_per_m: f64,
    pub rolling_resistance: f64,
    pub inertial_delay_s: f64,
    /// max |lambda| of the one-step Jacobian; infinite when it could not be computed.
    pub spectral_radius: f64,
}

/// The worst spectral radius over the corners at period `t`.
pub fn worst_radius(lp: &SampledLoop, corners: &[FollowerParams], t: f64) -> f64 {
    let at = SampledLoop::new(lp.eso, lp.dsc, t, lp.plant_step_s, lp.speed_mps);
    corners
        .iter()
        .map(|p| spectral_radius(&at.jacobian(p)).unwrap_or(f64::INFINITY))
        .fold(0.0, f64::max)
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

/// Every corner of every follower whose gains differ from an earlier one's, and the period bound.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DiscreteReport {
    /// T, s.
    pub period_s: f64,
    /// v*, m/s.
    pub speed_mps: f64,
    pub corners: Vec<CornerRadius>,
    /// The largest T, by bisection, at which the worst corner stays below 1 (per distinct gains).
    pub largest_stable_period_s: Option<f64>,
}

/// The discrete loop of each follower with distinct gains, at every corner of the box.
pub fn analyse(input: &DesignInput) -> DiscreteReport {
    let box_corners = corners(&input.params);
    let mut seen: Vec<(EsoGains, DscGains)> = Vec::new();
    let mut out = Vec::new();
    let mut largest: Option<f64> = None;
    for f in &input.followers {
        if seen.contains(&(f.eso, f.dsc)) {
            continue;
        }
        seen.push((f.eso, f.dsc));
        let lp = SampledLoop::new(
            f.eso,
            f.dsc,
            input.control_period_s,
            input.plant_step_s,
            input.cruise_speed_mps,
        );
        out.extend(box_corners.iter().map(|p| CornerRadius {
            follower: f.index,
            mass_kg: p.m,
            air_drag_kg_per_m: p.c,
            rolling_resistance: p.mu,
            inertial_delay_s: p.tau,
            spectral_radius: spectral_radius(&lp.jacobian(p)).unwrap_or(f64::INFINITY),
        }));
        let t = largest_stable_period(&lp, &box_corners, input.control_period_s);
        largest = match (largest, t) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
    }
    DiscreteReport {
        period_s: input.control_period_s,
        speed_mps: input.cruise_speed_mps,
        corners: out,
        largest_stable_period_s: largest,
    }
}

impl DiscreteReport {
    /// One condition per corner, then the worst corner.
    pub fn conditions(&self) -> Vec<Condition> {
        let corner = |c: &CornerRadius| Condition {
            name: format!(
                "Discrete loop: m = {} kg, c = {}, mu = {}, tau = {} s",
                c.mass_kg, c.air_drag_kg_per_m, c.rolling_resistance, c.inertial_delay_s
            ),
            value: c.spectral_radius,
            requires: "spectral radius < 1".into(),
            margin: 1.0 - c.spectral_radius,
            holds: c.spectral_radius < 1.0,
            follower: Some(c.follower),
            per_follower_margin: vec![],
            note: "one-step Jacobian at the equilibrium, time-triggered ESO".into(),
        };
        let mut out: Vec<Condition> = self.corners.iter().map(corner).collect();
        if let Some(w) = self
            .corners
            .iter()
            .max_by(|a, b| a.spectral_radius.total_cmp(&b.spectral_radius))
        {
            let largest = self
                .largest_stable_period_s
                .map_or("no stable T found above T".to_string(), |t| {
                    format!("stable up to T = {:.4} ms (bisection)", t * 1e3)
                });
            out.push(Condition {
                name: "Discrete loop: worst corner".into(),
                note: format!(
                    "T = {} s, v* = {} m/s; {largest}",
                    self.period_s, self.speed_mps
                ),
                ..corner(w)
            });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_loop(t: f64) -> SampledLoop {
        let eso = EsoGains {
            l: 1200.0,
            b_hat: 0.003,
            m_threshold: 50.0,
            t,
        };
        let dsc = DscGains {
            k1: 0.8,
            k2: 1.5,
            k3: 300.0,
            kappa1: 0.05,
            kappa2: 0.01,
            h1: 2.0,
            h2: 8.0,
            b_hat: 0.003,
            t,
        };
        SampledLoop::new(eso, dsc, t, 1e-4, 10.0)
    }

    fn car() -> FollowerParams {
        FollowerParams {
            m: 1500.0,
            c: 0.2,
            mu: 0.02,
            tau: 0.2,
            sigma: Disturbance::NONE,
        }
    }

    #[test]
    fn equilibrium_is_a_fixed_point_of_the_step() {
        let lp = paper_loop(1e-3);
        let x = lp.equilibrium(&car());
        let next = lp.step(&car(), &x);
        assert!((next - x).amax() < 1e-9, "moved by {}", (next - x).amax());
    }

    #[test]
    fn spectral_radius_of_known_matrices() {
        // A rotation by 0.3 rad scaled by 0.5 has |lambda| = 0.5; a Jordan block keeps its diagonal.
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let m = SMatrix::<f64, 2, 2>::new(0.5 * c, -0.5 * s, 0.5 * s, 0.5 * c);
        assert!((spectral_radius(&m).unwrap() - 0.5).abs() < 1e-12);
        let j = SMatrix::<f64, 2, 2>::new(1.2, 1.0, 0.0, 1.2);
        assert!((spectral_radius(&j).unwrap() - 1.2).abs() < 1e-12);
    }

    #[test]
    fn jacobian_of_a_linear_map_is_its_matrix() {
        let a = LoopMatrix::from_fn(|i, j| (i as f64 + 1.0) * 0.1 - j as f64 * 0.05);
        let x0 = LoopState::from([1.0, 10.0, -2.0, 3.0, 5.0, 0.0]);
        assert!((jacobian(|x| a * x, &x0) - a).amax() < 1e-8);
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
