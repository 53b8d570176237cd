//! A follower's Kalman filter over its gap, its predecessor and its own longitudinal motion.
//!
//! State x = [gap d, predecessor speed vp, predecessor acceleration ap, own speed v, own
//! acceleration a, accelerometer bias b] (m, m/s, m/s^2, m/s, m/s^2, m/s^2). One prediction a
//! control period dt:
//! d+ = d + (vp - v) dt + (ap - a) dt^2/2, vp+ = vp + ap dt, ap+ = ap,
//! v+ = v + a dt, a+ = a + alpha (a_u - a), b+ = b,
//! with alpha = 1 - exp(-dt/tau) and a_u the nominal steady acceleration of the acting force
//! (`NominalVehicle::accel_equivalent_mps2`): the first-order lag of eq. Model with nominal
//! m, c, mu, tau. Process noise: white jerk on ap and a, a random walk on b. Measurements, each
//! a scalar update when its channel delivers: gap d, preceding speed vp, wheel speed v, and the
//! accelerometer a + b. A reading `lag` control periods old is compared with the state of then,
//! the current estimate less the last `lag` predictions' increments, and corrects the current
//! state (a delayed-innovation approximation). Pure: no I/O, no clock.

use std::collections::VecDeque;

use nalgebra::{SMatrix, SVector};

use super::Channel;
use crate::delay_line::DelayLine;
use crate::lower_level::NominalVehicle;

type Vector6 = SVector<f64, 6>;
type Matrix6 = SMatrix<f64, 6, 6>;

const D: usize = 0;
const VP: usize = 1;
const AP: usize = 2;
const V: usize = 3;
const A: usize = 4;
const B: usize = 5;

/// The filter's model and noise, in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KalmanConfig {
    /// The control period, s.
    pub dt_s: f64,
    /// The nominal inertial delay of eq. Model, s.
    pub tau_s: f64,
    pub nominal: NominalVehicle,
    /// A command acts this many control periods after it was issued.
    pub input_delay_steps: usize,
    /// Measurement variances of gap, preceding speed, speed and acceleration, in their units^2.
    pub measurement_var: [f64; 4],
    /// Power spectral densities of the predecessor's and the own car's jerk, m^2/s^5.
    pub preceding_jerk_psd: f64,
    pub own_jerk_psd: f64,
    /// Power spectral density of the bias random walk, m^2/s^5.
    pub bias_walk_psd: f64,
    /// Prior variances of the predecessor's acceleration and of the bias, (m/s^2)^2.
    pub preceding_accel_prior_var: f64,
    pub bias_prior_var: f64,
    /// The longest reading latency, control periods.
    pub max_lag_steps: usize,
}

/// The filter of one follower.
#[derive(Clone, Debug)]
pub struct Kalman {
    cfg: KalmanConfig,
    alpha: f64,
    x: Vector6,
    p: Matrix6,
    q: Vector6,
    forces: DelayLine,
    /// The last `max_lag_steps` predictions' increments of x, newest last.
    increments: VecDeque<Vector6>,
}

impl Kalman {
    /// A filter started from a first reading of every channel (`[d, vp, v, a]`).
    pub fn new(cfg: KalmanConfig, first: [f64; 4]) -> Self {
        let [rd, rvp, rv, ra] = cfg.measurement_var;
        let [d, vp, v, a] = first;
        let dt = cfg.dt_s;
        Self {
            alpha: 1.0 - (-dt / cfg.tau_s).exp(),
            x: Vector6::from([d, vp, 0.0, v, a, 0.0]),
            p: Matrix6::from_diagonal(&Vector6::from([
                rd,
                rvp,
                cfg.preceding_accel_prior_var,
                rv,
                ra + cfg.bias_prior_var,
                cfg.bias_prior_var,
            ])),
            q: Vector6::from([
                0.0,
                0.0,
                cfg.preceding_jerk_psd * dt,
                0.0,
                cfg.own_jerk_psd * dt,
                cfg.bias_walk_psd * dt,
            ]),
            forces: DelayLine::new(cfg.input_delay_steps),
            increments: VecDeque::with_capacity(cfg.max_lag_steps),
            cfg,
        }
    }

    /// One control period ahead under the force `issued_n` issued now.
    pub fn predict(&mut self, issued_n: f64) {
        let acting = self.forces.acting(issued_n);
        self.forces.push(issued_n);
        let (dt, alpha, n) = (self.cfg.dt_s, self.alpha, self.cfg.nominal);
        let x = self.x;
        let a_u = n.accel_equivalent_mps2(acting, x[V]);
        let mut next = x;
        next[D] += (x[VP] - x[V]) * dt + 0.5 * (x[AP] - x[A]) * dt * dt;
        next[VP] += x[AP] * dt;
        next[V] += x[A] * dt;
        next[A] += alpha * (a_u - x[A]);
        let f_av = -alpha * 2.0 * n.air_drag_kg_per_m * x[V] / n.mass_kg;
        self.p = propagate(&self.p, dt, alpha, f_av);
        for i in 0..6 {
            self.p[(i, i)] += self.q[i];
        }
        if self.cfg.max_lag_steps > 0 {
            if self.increments.len() == self.cfg.max_lag_steps {
                self.increments.pop_front();
            }
            self.increments.push_back(next - x);
        }
        self.x = next;
    }

    /// Corrects the state with channel `c`'s reading `z`, taken `lag_steps` control periods ago.
    pub fn update(&mut self, c: Channel, z: f64, lag_steps: usize) {
        let h: &[(usize, f64)] = match c {
            Channel::Gap => &[(D, 1.0)],
            Channel::PrecedingSpeed => &[(VP, 1.0)],
            Channel::Speed => &[(V, 1.0)],
            Channel::Accel => &[(A, 1.0), (B, 1.0)],
        };
        let lag = lag_steps.min(self.increments.len());
        let mut then = self.x;
        for inc in self.increments.iter().rev().take(lag) {
            then -= inc;
        }
        let predicted: f64 = h.iter().map(|&(i, w)| w * then[i]).sum();
        // P H^T and H P H^T + R for a row H of at most two ones.
        let ph: Vector6 = h
            .iter()
            .map(|&(i, w)| self.p.column(i) * w)
            .fold(Vector6::zeros(), |acc, col| acc + col);
        let s =
            h.iter().map(|&(i, w)| w * ph[i]).sum::<f64>() + self.cfg.measurement_var[c as usize];
        let k = ph / s;
        self.x += k * (z - predicted);
        self.p -= k * ph.transpose();
        self.p = 0.5 * (self.p + self.p.transpose());
    }

    /// The estimate handed to the law: gap, preceding speed, own speed, own acceleration.
    pub fn estimate(&self) -> [f64; 4] {
        [self.x[D], self.x[VP], self.x[V], self.x[A]]
    }

    /// The bias estimate, m/s^2.
    pub fn bias_mps2(&self) -> f64 {
        self.x[B]
    }

    /// The estimate's variance of state `c` (gap, preceding speed, speed, acceleration).
    pub fn variance(&self, c: Channel) -> f64 {
        let i = [D, VP, V, A][c as usize];
        self.p[(i, i)]
    }
}

/// F P F^T for the prediction's transition F: the identity but for the gap's rows in dt (the
/// relative speed and acceleration), the speeds' in dt (their accelerations), and the own
/// acceleration's lag (1 - alpha) and drag coupling `f_av`. F's rows are applied to P, then
/// (P symmetric) to the transpose of the result: about 60 products in place of 432.
fn propagate(p: &Matrix6, dt: f64, alpha: f64, f_av: f64) -> Matrix6 {
    let rows = |m: &Matrix6| {
        let mut out = *m;
        for j in 0..6 {
            out[(D, j)] += dt * (m[(VP, j)] - m[(V, j)]) + 0.5 * dt * dt * (m[(AP, j)] - m[(A, j)]);
            out[(VP, j)] += dt * m[(AP, j)];
            out[(V, j)] += dt * m[(A, j)];
            out[(A, j)] = (1.0 - alpha) * m[(A, j)] + f_av * m[(V, j)];
        }
        out
    };
    rows(&rows(p).transpose())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::reading_variance;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    const DT: f64 = 0.001;
    const NOISE: [f64; 4] = [0.1, 0.28, 0.05, 0.026];
    const BIAS: f64 = 0.05;

    fn config() -> KalmanConfig {
        KalmanConfig {
            dt_s: DT,
            tau_s: 0.3,
            nominal: NominalVehicle::pure_lag(1750.0),
            input_delay_steps: 0,
            measurement_var: NOISE.map(|s| reading_variance(s, 0.0)),
            preceding_jerk_psd: 2.5 * 2.5 * 0.05,
            own_jerk_psd: 2.5 * 2.5 * 0.01,
            bias_walk_psd: 1e-8,
            preceding_accel_prior_var: 1.0,
            bias_prior_var: 0.05 * 0.05,
            max_lag_steps: 0,
        }
    }

    /// A drive of 20 s: the predecessor at a constant 0.5 m/s^2, the own car under a constant
    /// force of 0.4 m/s^2 from rest acceleration; the radar at 20 Hz, wheel speed and the
    /// accelerometer (biased by BIAS) at 100 Hz. The errors of the filter's and the raw readings
    /// over the last 10 s, and the final bias estimate.
    fn drive() -> ([f64; 4], [f64; 4], f64) {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let cfg = config();
        let force_n = 1750.0 * 0.4;
        let (mut d, mut vp, ap, mut v, mut a) = (20.0, 20.0, 0.5, 20.0, 0.0);
        let alpha = 1.0 - (-DT / cfg.tau_s).exp();
        let mut k = Kalman::new(cfg, [d + 3.0, vp - 1.0, v + 0.5, a]);
        let (mut filt, mut raw, mut n) = ([0.0; 4], [0.0; 4], 0.0);
        for step in 1..=20_000u64 {
            d += (vp - v) * DT + 0.5 * (ap - a) * DT * DT;
            vp += ap * DT;
            v += a * DT;
            a += alpha * (0.4 - a);
            k.predict(force_n);
            let truth = [d, vp, v, a];
            let mut read = [0.0; 4];
            for c in Channel::ALL {
                let z: f64 = StandardNormal.sample(&mut rng);
                let bias = if c == Channel::Accel { BIAS } else { 0.0 };
                read[c as usize] = truth[c as usize] + bias + NOISE[c as usize] * z;
                let period = if (c as usize) < 2 { 50 } else { 10 };
                if step % period == 0 {
                    k.update(c, read[c as usize], 0);
                }
            }
            if step > 10_000 {
                let e = k.estimate();
                n += 1.0;
                for i in 0..4 {
                    filt[i] += (e[i] - truth[i]).powi(2);
                    raw[i] += (read[i] - truth[i]).powi(2);
                }
            }
        }
        (
            filt.map(|s| (s / n).sqrt()),
            raw.map(|s| (s / n).sqrt()),
            k.bias_mps2(),
        )
    }

    #[test]
    fn converges_to_the_truth_below_the_raw_noise() {
        let (filt, raw, _) = drive();
        for c in Channel::ALL {
            let i = c as usize;
            assert!(
                filt[i] < 0.5 * raw[i],
                "{c:?}: filtered RMS error {} vs raw {}",
                filt[i],
                raw[i]
            );
        }
        // Gap within 5 cm, the predecessor's speed within 0.15 m/s (a 20 Hz radar), own speed
        // within 1 cm/s, acceleration within 0.02 m/s^2.
        assert!(
            filt[0] < 0.05 && filt[1] < 0.15 && filt[2] < 0.01 && filt[3] < 0.02,
            "{filt:?}"
        );
    }

    #[test]
    fn the_accelerometer_bias_converges() {
        let (_, _, b) = drive();
        assert!((b - BIAS).abs() < 0.01, "bias estimate {b}, truth {BIAS}");
    }

    #[test]
    fn a_late_reading_is_compared_with_the_state_of_its_time() {
        // Own car at a constant speed after a step of the predecessor's speed: a gap reading
        // 100 periods old must not pull the estimate towards the old gap.
        let cfg = KalmanConfig {
            max_lag_steps: 100,
            measurement_var: [1e-6; 4],
            ..config()
        };
        let mut k = Kalman::new(cfg, [10.0, 21.0, 20.0, 0.0]);
        for _ in 0..200 {
            k.predict(0.0);
        }
        // The gap grows 1 m/s: 10.2 m now, 10.1 m 100 periods ago.
        let now = k.estimate()[0];
        assert!((now - 10.2).abs() < 1e-9);
        let mut fresh = k.clone();
        k.update(Channel::Gap, 10.1, 100);
        assert!((k.estimate()[0] - 10.2).abs() < 1e-6, "{}", k.estimate()[0]);
        // The same reading taken as fresh pulls the gap towards 10.1 m.
        fresh.update(Channel::Gap, 10.1, 0);
        assert!(fresh.estimate()[0] < 10.17, "{}", fresh.estimate()[0]);
    }

    #[test]
    fn the_force_acts_after_the_input_delay() {
        let cfg = KalmanConfig {
            input_delay_steps: 50,
            ..config()
        };
        let mut k = Kalman::new(cfg, [10.0, 20.0, 20.0, 0.0]);
        for _ in 0..50 {
            k.predict(1750.0);
        }
        assert_eq!(k.estimate()[3], 0.0);
        k.predict(1750.0);
        assert!(k.estimate()[3] > 0.0);
    }
    #[test]
    fn the_sparse_propagation_is_f_p_f_transposed() {
        let (dt, alpha, f_av) = (1e-3, 2.5e-3, -1e-6);
        let mut f = Matrix6::identity();
        f[(D, VP)] = dt;
        f[(D, V)] = -dt;
        f[(D, AP)] = 0.5 * dt * dt;
        f[(D, A)] = -0.5 * dt * dt;
        f[(VP, AP)] = dt;
        f[(V, A)] = dt;
        f[(A, A)] = 1.0 - alpha;
        f[(A, V)] = f_av;
        let m = Matrix6::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 + 0.1 * (i + j) as f64);
        let p = m * m.transpose();
        let dense = f * p * f.transpose();
        let sparse = propagate(&p, dt, alpha, f_av);
        assert!(
            (dense - sparse).abs().max() < 1e-12 * dense.abs().max(),
            "{dense} {sparse}"
        );
    }
}
