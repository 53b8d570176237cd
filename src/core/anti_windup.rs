//! Anti-windup of the dynamic-surface controller under a force limit: command-filtered
//! backstepping compensation (J. A. Farrell, M. Polycarpou, M. Sharma, W. Dong, "Command
//! filtered backstepping", IEEE Trans. Automatic Control 54(6):1391-1395, 2009, eqs. (11)-(14)),
//! applied to the surfaces e_i, z_1i, z_2i of eqs. be_i, z_1i, z_2i.
//!
//! With du = u_c - u, the limited minus the unlimited force, the compensating signals obey
//!   xi_0' = -k1 xi_0 - h1 xi_1,
//!   xi_1' = -k2 xi_1 + (h2/h1) xi_2,
//!   xi_2' = -k3 xi_2 + b_hat du / h2,
//! and the cross-coupling terms of eqs. alpha_2i and u_i use the compensated surfaces
//! e_bar = e - xi_0 and z_bar_1 = z_1 - xi_1. Then, with the observer fed u_c, e_bar, z_bar_1 and
//! z_bar_2 = z_2 - xi_2 obey the unsaturated closed loop, V = (e_bar^2 + z_bar_1^2 + z_bar_2^2)/2
//! decreases, and the part of the error that the limit caused is left to xi, which decays once
//! the limit releases. With du = 0 from the start, xi stays 0 and the law is the paper's.
//! Forward Euler at T, stable for k3 T < 2 (checked at the edge).

use super::dsc::DscGains;

/// The law's own bounds on its force: the nominal car's traction and braking, N.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ForceLimits {
    pub max_traction_n: f64,
    pub max_braking_n: f64,
}

impl ForceLimits {
    /// u_c = min(max(u, -braking), traction).
    pub fn clamp(&self, force_n: f64) -> f64 {
        force_n.clamp(-self.max_braking_n, self.max_traction_n)
    }
}

/// The compensating signals xi_0, xi_1, xi_2, with xi(0) = 0.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Compensator {
    pub xi0: f64,
    pub xi1: f64,
    pub xi2: f64,
}

impl Compensator {
    /// One forward-Euler step of T under du = u_c - u, N.
    pub fn advance(&mut self, g: &DscGains, du: f64) {
        let Self { xi0, xi1, xi2 } = *self;
        self.xi0 += g.t * (-g.k1 * xi0 - g.h1 * xi1);
        self.xi1 += g.t * (-g.k2 * xi1 + g.h2 / g.h1 * xi2);
        self.xi2 += g.t * (-g.k3 * xi2 + g.b_hat * du / g.h2);
    }

    /// Whether every signal is finite.
    pub fn is_finite(&self) -> bool {
        self.xi0.is_finite() && self.xi1.is_finite() && self.xi2.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dsc::PAPER_GAINS;

    const GAINS: DscGains = PAPER_GAINS;

    #[test]
    fn stays_zero_without_saturation_and_decays_after_it() {
        let mut xi = Compensator::default();
        xi.advance(&GAINS, 0.0);
        assert_eq!(xi, Compensator::default());
        // 1000 N of shortfall for 10 ms: xi_2 = sum of T b_hat du/h2 decayed by k3.
        for _ in 0..10 {
            xi.advance(&GAINS, -1000.0);
        }
        assert!(xi.xi2 < 0.0 && xi.xi2 > -10.0 * 1e-3 * 0.003 * 1000.0 / 8.0);
        let peak = xi.xi0.abs() + xi.xi1.abs() + xi.xi2.abs();
        for _ in 0..20_000 {
            xi.advance(&GAINS, 0.0);
        }
        assert!(xi.xi0.abs() + xi.xi1.abs() + xi.xi2.abs() < 1e-3 * peak);
    }

    #[test]
    fn clamp_by_hand() {
        let l = ForceLimits {
            max_traction_n: 6000.0,
            max_braking_n: 12000.0,
        };
        assert_eq!(
            [l.clamp(7000.0), l.clamp(-13000.0), l.clamp(10.0)],
            [6000.0, -12000.0, 10.0]
        );
    }
}
