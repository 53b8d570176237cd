//! Bandwidth parametrisation of the ET-ESO law, after Gao 2003 (ADRC: observer poles at
//! -omega_o, controller poles at -omega_c), mapped to the paper's k1, k2, k3, kappa1, kappa2, l.
//!
//! Linearised with b = b_hat and q_hat = q, eqs. be_i, alpha_1i, z_1i, alpha_2i, z_2i and u_i give
//! (filter errors eta set to 0)
//!   e'  = -k1 e - h1 z1,
//!   z1' = h1 e - k2 z1 + (h2/h1) z2,
//!   z2' = -(h2/h1) z1 - k3 z2,
//! a diagonal -diag(k1, k2, k3) plus a skew-symmetric coupling. With k1 = k2 = k3 = omega_c the
//! matrix is -omega_c I + S, S skew: |(e, z1, z2)| decays as exp(-omega_c t) exactly, the poles
//! are -omega_c and -omega_c +- j sqrt(h1^2 + (h2/h1)^2), and the paper's Lyapunov function V
//! (Section 4) decays at 2 omega_c. The ESO's estimation error obeys q~' = -l q~ (eq. ESO with
//! a' = q + b_hat gamma), one pole at -l: l = omega_o. The filters kappa beta' + beta = alpha
//! (eqs. beta_1i, beta_2i) have their poles at -1/kappa: kappa1 = kappa2 = 1/omega_f.

/// omega_o, omega_c, omega_f, rad/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bandwidths {
    /// omega_o: the observer's pole, rad/s.
    pub omega_o: f64,
    /// omega_c: the decay rate of the surfaces e, z_1, z_2, rad/s.
    pub omega_c: f64,
    /// omega_f: the surface filters' pole, rad/s.
    pub omega_f: f64,
}

/// The gains a set of bandwidths gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BandwidthGains {
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    /// s.
    pub kappa1: f64,
    /// s.
    pub kappa2: f64,
    /// 1/s.
    pub l: f64,
}

/// omega_f = this times omega_c when it is not given: filters faster than the surfaces, the
/// time-scale separation dynamic-surface control assumes.
pub const DEFAULT_FILTER_RATIO: f64 = 5.0;

impl Bandwidths {
    /// The paper's gains: k1 = k2 = k3 = omega_c, kappa1 = kappa2 = 1/omega_f, l = omega_o.
    pub fn gains(&self) -> BandwidthGains {
        BandwidthGains {
            k1: self.omega_c,
            k2: self.omega_c,
            k3: self.omega_c,
            kappa1: 1.0 / self.omega_f,
            kappa2: 1.0 / self.omega_f,
            l: self.omega_o,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretisation::Discretisation;
    use crate::dsc::{Dsc, DscGains, PAPER_GAINS};
    use crate::eso::{EsoGains, EtEso};

    const BW: Bandwidths = Bandwidths {
        omega_o: 400.0,
        omega_c: 3.0,
        omega_f: 2000.0,
    };

    #[test]
    fn the_observer_error_decays_at_omega_o() {
        // Plant a' = q + b_hat gamma, q constant, both by forward Euler: q~ = q_hat - q obeys
        // q~_{k+1} = (1 - omega_o T) q~_k, the sampled pole of -omega_o.
        let t = 1e-4;
        let mut eso = EtEso::new(EsoGains {
            l: BW.gains().l,
            b_hat: 0.003,
            m_threshold: 0.0,
            t,
            discretisation: Discretisation::ForwardEuler,
        });
        let (q, u) = (-2.0, 300.0);
        let mut a = 0.0;
        let mut errors = Vec::new();
        for _ in 0..50 {
            eso.sample_input(u);
            errors.push(eso.q_hat(a) - q);
            eso.advance(a);
            a += t * (q + 0.003 * u);
        }
        for k in [1, 20, 40] {
            let ratio = errors[k] / errors[k - 1];
            assert!(
                (ratio - (1.0 - BW.omega_o * t)).abs() < 1e-9,
                "ratio {ratio}"
            );
        }
    }

    #[test]
    fn the_surfaces_decay_at_omega_c() {
        // Ideal plant a' = b_hat u + q, q_hat = q, leader at constant speed: |(e, z1, z2)| falls
        // as exp(-omega_c t), the coupling only rotates it (fast filters, small T).
        let g = BW.gains();
        let t = 1e-5;
        let mut dsc = Dsc::new(DscGains {
            k1: g.k1,
            k2: g.k2,
            k3: g.k3,
            kappa1: g.kappa1,
            kappa2: g.kappa2,
            t,
            discretisation: Discretisation::ForwardEuler,
            ..PAPER_GAINS
        });
        let (h1, h2, b_hat, q, v_prev) = (2.0, 8.0, 0.003, -0.5, 10.0);
        let (mut e, mut v, mut a) = (1.0, 10.5, 0.2);
        let norm = |dsc: &Dsc, e: f64, v: f64, a: f64| {
            let z1 = v / h1 - dsc.beta1;
            let z2 = a / h2 - dsc.beta2;
            (e * e + z1 * z1 + z2 * z2).sqrt()
        };
        let mut at = Vec::new();
        let steps = 100_000; // 1 s
        for k in 0..=steps {
            if k == 20_000 || k == steps {
                at.push(norm(&dsc, e, v, a));
            }
            let u = dsc.control(e, v, a, v_prev, q, [0.0; 2]);
            e += t * (v_prev - v);
            v += t * a;
            a += t * (q + b_hat * u);
        }
        let rate = -(at[1] / at[0]).ln() / 0.8;
        assert!((rate - BW.omega_c).abs() < 0.02 * BW.omega_c, "rate {rate}");
    }

    #[test]
    fn gains_by_hand() {
        let g = BW.gains();
        assert_eq!((g.k1, g.k2, g.k3, g.l), (3.0, 3.0, 3.0, 400.0));
        assert_eq!((g.kappa1, g.kappa2), (5e-4, 5e-4));
    }
}
