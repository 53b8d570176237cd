//! The sampled loop of `discrete` as a linear system with inputs: its phase margin at the plant
//! input, and the RMS force that white sensor noise causes, optionally through a linear prefilter
//! per channel (an on-board estimator's stand-in). Pure.
//!
//! Deviations from the equilibrium: open loop x+ = A x + B_w w, y = C_y x (the force that
//! reaches the plant, w: the force it gets); closed loop (w = y) x+ = (A + B_w C_y) x + B_n n,
//! u = C_u x + D_u n (the force issued), n = sensor errors (gap, preceding speed, speed, accel). All matrices by central differences of
//! `SampledLoop::step_with`.

use nalgebra::{Complex, DMatrix, DVector, RowDVector};
use serde::Serialize;

use super::discrete::{jacobian, spectral_radius, LoopInput, LoopMatrix, LoopState, SampledLoop};
use crate::core::plant::FollowerParams;

/// The sensor channels, in `LoopInput::noise` order.
pub const CHANNELS: [&str; 4] = ["gap", "preceding_speed", "speed", "accel"];

/// The loop linearised at its equilibrium.
#[derive(Clone, Debug)]
pub struct Linear {
    /// Open loop (plant force held at its equilibrium value).
    pub a: LoopMatrix,
    pub b_w: DVector<f64>,
    /// The noise's effect on the next state with the loop closed (a force issued now may act now).
    pub b_n: DMatrix<f64>,
    pub c_y: RowDVector<f64>,
    pub c_u: RowDVector<f64>,
    pub d_u: RowDVector<f64>,
    /// The period, s.
    pub period_s: f64,
}

impl Linear {
    /// `lp` at `params`, linearised.
    pub fn of(lp: &SampledLoop, params: &FollowerParams) -> Self {
        let x0 = lp.equilibrium(params);
        let w0 = lp.step_with(params, &x0, &LoopInput::default()).2;
        let open = |x: &LoopState, input: LoopInput| {
            lp.step_with(
                params,
                x,
                &LoopInput {
                    plant_force: Some(input.plant_force.unwrap_or(w0)),
                    ..input
                },
            )
        };
        let a = jacobian(|x| open(x, LoopInput::default()).0, &x0);
        let n = x0.len();
        let diff = |f: &dyn Fn(f64) -> (LoopState, f64, f64), h: f64| {
            let (up, down) = (f(h), f(-h));
            ((up.0 - down.0) / (2.0 * h), (up.1 - down.1) / (2.0 * h))
        };
        let (b_w, _) = diff(
            &|h| {
                open(
                    &x0,
                    LoopInput {
                        plant_force: Some(w0 + h),
                        ..LoopInput::default()
                    },
                )
            },
            1e-6 * w0.abs().max(1.0),
        );
        let mut b_n = DMatrix::zeros(n, 4);
        let mut d_u = RowDVector::zeros(4);
        for j in 0..4 {
            let (col, du) = diff(
                &|h| {
                    let mut noise = [0.0; 4];
                    noise[j] = h;
                    let closed = LoopInput {
                        noise,
                        plant_force: None,
                    };
                    lp.step_with(params, &x0, &closed)
                },
                1e-6,
            );
            b_n.set_column(j, &col);
            d_u[j] = du;
        }
        // d(output)/dx, output 0: the force that reaches the plant, 1: the force issued.
        let row = |pick: usize| {
            RowDVector::from_iterator(
                n,
                (0..n).map(|k| {
                    let h = 1e-6 * x0[k].abs().max(1.0);
                    let (mut up, mut down) = (x0.clone(), x0.clone());
                    up[k] += h;
                    down[k] -= h;
                    let out = |x: &LoopState| {
                        let r = open(x, LoopInput::default());
                        if pick == 0 {
                            r.2
                        } else {
                            r.1
                        }
                    };
                    (out(&up) - out(&down)) / (2.0 * h)
                }),
            )
        };
        Self {
            a,
            b_w,
            b_n,
            c_y: row(0),
            c_u: row(1),
            d_u,
            period_s: lp.period_s,
        }
    }

    /// The closed loop's one-step matrix, A + B_w C_y.
    pub fn closed(&self) -> LoopMatrix {
        &self.a + &self.b_w * &self.c_y
    }

    /// The return ratio at the plant input, L(z) = -C_y (zI - A)^-1 B_w (negative-feedback
    /// convention: the loop closes as w = -L w), at z = exp(j omega T).
    pub fn return_ratio(&self, omega_rad_per_s: f64) -> Complex<f64> {
        let z = Complex::from_polar(1.0, omega_rad_per_s * self.period_s);
        let n = self.a.nrows();
        let m = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| {
            let d = if i == j { z } else { Complex::new(0.0, 0.0) };
            d - Complex::new(self.a[(i, j)], 0.0)
        });
        let b = DVector::<Complex<f64>>::from_fn(n, |i, _| Complex::new(self.b_w[i], 0.0));
        let Some(x) = m.lu().solve(&b) else {
            return Complex::new(f64::INFINITY, 0.0);
        };
        -(0..n)
            .map(|i| Complex::new(self.c_y[i], 0.0) * x[i])
            .sum::<Complex<f64>>()
    }
}

/// The smallest phase margin over the gain crossovers |L| = 1 up to Nyquist.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PhaseMargin {
    /// 180 deg - |arg L| at the worst crossover, deg; None: |L| never crosses 1.
    pub degrees: Option<f64>,
    /// Where, rad/s.
    pub crossover_rad_per_s: Option<f64>,
}

/// Log-spaced grid points between 0.01 rad/s and Nyquist.
const GRID: usize = 240;

/// Phase margin of `lin`: crossovers found on a log grid, refined by bisection on |L| - 1.
pub fn phase_margin(lin: &Linear) -> PhaseMargin {
    let nyquist = std::f64::consts::PI / lin.period_s;
    let lo = 0.01f64;
    let grid: Vec<f64> = (0..GRID)
        .map(|k| lo * (nyquist * 0.999 / lo).powf(k as f64 / (GRID - 1) as f64))
        .collect();
    let excess = |w: f64| lin.return_ratio(w).norm() - 1.0;
    let mut best: Option<(f64, f64)> = None;
    let mut prev = (grid[0], excess(grid[0]));
    for &w in &grid[1..] {
        let f = excess(w);
        if f.is_finite() && prev.1.is_finite() && (f > 0.0) != (prev.1 > 0.0) {
            let (mut a, mut b, fa) = (prev.0, w, prev.1);
            for _ in 0..40 {
                let mid = (a * b).sqrt();
                if (excess(mid) > 0.0) == (fa > 0.0) {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            let wc = (a * b).sqrt();
            let pm = 180.0 - lin.return_ratio(wc).arg().abs().to_degrees();
            if best.is_none_or(|(p, _)| pm < p) {
                best = Some((pm, wc));
            }
        }
        prev = (w, f);
    }
    PhaseMargin {
        degrees: best.map(|b| b.0),
        crossover_rad_per_s: best.map(|b| b.1),
    }
}

/// A SISO discrete prefilter between a sensor and the law: xf+ = A xf + B y, out = C xf + D y,
/// unit gain at DC so that the equilibrium is kept.
#[derive(Clone, Debug, PartialEq)]
pub struct Prefilter {
    pub a: DMatrix<f64>,
    pub b: DVector<f64>,
    pub c: RowDVector<f64>,
    pub d: f64,
}

impl Prefilter {
    /// y_f += (1 - phi)(y - y_f), phi = exp(-T/time_constant), the law reading the updated y_f.
    pub fn low_pass(time_constant_s: f64, period_s: f64) -> Self {
        let phi = (-period_s / time_constant_s).exp();
        Self {
            a: DMatrix::from_element(1, 1, phi),
            b: DVector::from_element(1, 1.0 - phi),
            c: RowDVector::from_element(1, phi),
            d: 1.0 - phi,
        }
    }
}

/// RMS force each channel's white noise causes, and the total (channels independent), N.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NoiseAmplification {
    /// (channel, RMS force), in `CHANNELS` order, channels without noise left out.
    pub per_channel_n: Vec<(&'static str, f64)>,
    pub total_n: f64,
}

/// Which state a channel measures (None: the preceding speed, constant in the linearisation).
fn measured_state(channel: usize) -> Option<usize> {
    [Some(0), None, Some(1), Some(2)][channel]
}

/// The RMS of u under white noise of std `std[j]` per sample on channel j, each channel seen
/// through `filters[j]` when given. Infinite when the loop is unstable.
pub fn noise_amplification(
    lin: &Linear,
    std: &[f64; 4],
    filters: &[Option<Prefilter>; 4],
) -> NoiseAmplification {
    let (a, b, c, d) = augmented(lin, filters);
    let q = observability_gramian(&a, &c);
    let per_channel_n: Vec<(&'static str, f64)> = (0..4)
        .filter(|&j| std[j] != 0.0)
        .map(|j| {
            let var = q.as_ref().map_or(f64::INFINITY, |q| {
                let bj = b.column(j);
                (bj.transpose() * q * bj)[(0, 0)] + d[j] * d[j]
            });
            (CHANNELS[j], std[j] * var.sqrt())
        })
        .collect();
    let total_n = per_channel_n.iter().map(|(_, r)| r * r).sum::<f64>().sqrt();
    NoiseAmplification {
        per_channel_n,
        total_n,
    }
}

/// The closed loop with each channel's filter: (A, B, c, d) from the noise n to u.
/// The law sees y_j + dev_j, dev_j = C_j xf_j + (D_j - 1) y_j + D_j n_j, y_j the measured
/// state's deviation; without a filter dev_j = n_j.
fn augmented(
    lin: &Linear,
    filters: &[Option<Prefilter>; 4],
) -> (DMatrix<f64>, DMatrix<f64>, RowDVector<f64>, RowDVector<f64>) {
    let acl = lin.closed();
    let n = acl.nrows();
    let total = n + filters
        .iter()
        .map(|f| f.as_ref().map_or(0, |f| f.a.nrows()))
        .sum::<usize>();
    let mut a = DMatrix::zeros(total, total);
    let mut b = DMatrix::zeros(total, 4);
    let mut c = RowDVector::zeros(total);
    let mut d = RowDVector::zeros(4);
    a.view_mut((0, 0), (n, n)).copy_from(&acl);
    c.columns_mut(0, n).copy_from(&lin.c_u);
    let mut at = n;
    for (j, f) in filters.iter().enumerate() {
        let bn = lin.b_n.column(j).into_owned();
        let du = lin.d_u[j];
        let Some(f) = f else {
            b.view_mut((0, j), (n, 1)).copy_from(&bn);
            d[j] = du;
            continue;
        };
        let nf = f.a.nrows();
        let mut cm = RowDVector::zeros(n);
        if let Some(k) = measured_state(j) {
            cm[k] = 1.0;
        }
        let top = a.view((0, 0), (n, n)) + &bn * &cm * (f.d - 1.0);
        a.view_mut((0, 0), (n, n)).copy_from(&top);
        a.view_mut((0, at), (n, nf)).copy_from(&(&bn * &f.c));
        a.view_mut((at, 0), (nf, n)).copy_from(&(&f.b * &cm));
        a.view_mut((at, at), (nf, nf)).copy_from(&f.a);
        b.view_mut((0, j), (n, 1)).copy_from(&(&bn * f.d));
        b.view_mut((at, j), (nf, 1)).copy_from(&f.b);
        let head = c.columns(0, n) + &cm * (du * (f.d - 1.0));
        c.columns_mut(0, n).copy_from(&head);
        c.columns_mut(at, nf).copy_from(&(&f.c * du));
        d[j] = du * f.d;
        at += nf;
    }
    (a, b, c, d)
}

/// Q = sum_k A'^k c' c A^k by doubling (Smith's method); None when A is not stable.
pub fn observability_gramian(a: &DMatrix<f64>, c: &RowDVector<f64>) -> Option<DMatrix<f64>> {
    if spectral_radius(a)? >= 1.0 {
        return None;
    }
    let mut q = c.transpose() * c;
    let mut ak = a.clone();
    for _ in 0..60 {
        let step = ak.transpose() * &q * &ak;
        q += &step;
        ak = &ak * &ak;
        if ak.amax() < 1e-14 {
            break;
        }
    }
    Some(q)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scalar_linear(a: f64, b_w: f64, c_y: f64, period_s: f64) -> Linear {
        Linear {
            a: DMatrix::from_element(1, 1, a),
            b_w: DVector::from_element(1, b_w),
            b_n: DMatrix::from_element(1, 4, 0.0),
            c_y: RowDVector::from_element(1, c_y),
            c_u: RowDVector::from_element(1, c_y),
            d_u: RowDVector::zeros(4),
            period_s,
        }
    }

    #[test]
    fn phase_margin_of_a_pure_delay_loop() {
        // A = 0.5, B_w = 1, C_y = -1.2: L(z) = 1.2/(z - 0.5); |L| = 1 where |z - 0.5| = 1.2,
        // cos(theta) = (1 + 0.25 - 1.44)/1 = -0.19. With C_y = -2, |z - 0.5| = 2 is off the circle.
        let lin = scalar_linear(0.5, 1.0, -1.2, 0.01);
        let pm = phase_margin(&lin);
        let theta = (-0.19f64).acos();
        let z = Complex::from_polar(1.0, theta);
        let l = Complex::new(1.2, 0.0) / (z - 0.5);
        assert!((l.norm() - 1.0).abs() < 1e-12);
        let want = 180.0 - l.arg().abs().to_degrees();
        let wc = pm.crossover_rad_per_s.expect("a crossover");
        assert!((wc - theta / 0.01).abs() < 1e-6 * wc, "crossover {wc}");
        assert!(
            (pm.degrees.unwrap() - want).abs() < 1e-6,
            "{pm:?} vs {want}"
        );
        assert!(phase_margin(&scalar_linear(0.5, 1.0, -2.0, 0.01))
            .degrees
            .is_none());
    }

    #[test]
    fn noise_through_a_first_order_loop_matches_the_geometric_series() {
        // x+ = 0.8 x + n, u = 3 x + n: var u = 9/(1 - 0.64) + 1 per unit variance.
        let mut lin = scalar_linear(0.8, 0.0, 0.0, 0.01);
        lin.b_n[(0, 0)] = 1.0;
        lin.c_u[0] = 3.0;
        lin.d_u[0] = 1.0;
        let r = noise_amplification(&lin, &[0.5, 0.0, 0.0, 0.0], &[None, None, None, None]);
        let want = 0.5 * (9.0 / 0.36 + 1.0f64).sqrt();
        assert!((r.total_n - want).abs() < 1e-9, "{r:?}");
        assert_eq!(r.per_channel_n.len(), 1);
    }

    fn paper_loop() -> (SampledLoop, FollowerParams) {
        use crate::core::discretisation::Discretisation;
        use crate::core::dsc::PAPER_GAINS;
        use crate::core::eso::EsoGains;
        let eso = EsoGains {
            l: 1200.0,
            b_hat: 0.003,
            m_threshold: 0.0,
            t: 1e-3,
            discretisation: Discretisation::ForwardEuler,
        };
        let car = FollowerParams {
            m: 1500.0,
            c: 0.2,
            mu: 0.02,
            tau: 0.2,
            sigma: crate::core::plant::Disturbance::NONE,
            road: crate::core::plant::RoadLoad::NONE,
        };
        (SampledLoop::new(eso, PAPER_GAINS, 1e-3, 1e-4, 10.0), car)
    }

    #[test]
    fn the_broken_loop_closes_to_the_design_jacobian() {
        for (law, plant) in [(0, 0), (3, 3)] {
            let (lp, car) = paper_loop();
            let lp = lp.with_delays(law, plant);
            let lin = Linear::of(&lp, &car);
            let diff = (lin.closed() - lp.jacobian(&car)).amax();
            assert!(diff < 1e-5 * lp.jacobian(&car).amax(), "differ by {diff}");
        }
    }

    #[test]
    fn noise_amplification_matches_a_monte_carlo_of_the_loop() {
        // The real step with white gap noise of 1 mm: the force's RMS deviation.
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let (lp, car) = paper_loop();
        let std = 1e-3;
        let want = noise_amplification(
            &Linear::of(&lp, &car),
            &[std, 0.0, 0.0, 0.0],
            &Default::default(),
        );
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let normal = Normal::new(0.0, std).unwrap();
        let x0 = lp.equilibrium(&car);
        let u0 = lp.step_with(&car, &x0, &LoopInput::default()).1;
        let mut x = x0.clone();
        let (mut sq, mut n) = (0.0, 0u32);
        for k in 0..40_000 {
            let input = LoopInput {
                noise: [normal.sample(&mut rng), 0.0, 0.0, 0.0],
                plant_force: None,
            };
            let (next, u, _) = lp.step_with(&car, &x, &input);
            if k >= 5_000 {
                sq += (u - u0) * (u - u0);
                n += 1;
            }
            x = next;
        }
        let rms = (sq / n as f64).sqrt();
        assert!(
            (rms / want.total_n - 1.0).abs() < 0.05,
            "Monte Carlo {rms} vs {}",
            want.total_n
        );
    }

    #[test]
    fn a_low_pass_alone_matches_its_analytic_variance() {
        // No loop (A = 0, u = the law's reading of the gap): u = the low-pass of white noise,
        // var = (1 - phi)^2 / (1 - phi^2) = (1 - phi)/(1 + phi).
        let mut lin = scalar_linear(0.0, 0.0, 0.0, 0.01);
        lin.b_n[(0, 0)] = 0.0;
        lin.d_u[0] = 1.0;
        let f = Prefilter::low_pass(0.1, 0.01);
        let phi = (-0.1f64).exp();
        let r = noise_amplification(&lin, &[1.0, 0.0, 0.0, 0.0], &[Some(f), None, None, None]);
        let want = ((1.0 - phi) / (1.0 + phi)).sqrt();
        assert!((r.total_n - want).abs() < 1e-9, "{} vs {want}", r.total_n);
    }
}
