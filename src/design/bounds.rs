//! The constants of Lemma 1 and Theorem 1, computed from the parameter box (A3), the disturbance
//! bounds (A2), the leader's range (A1), delta and the gains. Pure.
//!
//! Every bound holds on the proof's compact set Omega (|e|, |z_1|, |z_2|, |eta_1|, |eta_2| <= delta),
//! as in Appendix B.

use serde::Serialize;

use super::{DesignInput, FollowerCase};
use crate::core::plant::G;
use crate::scenario::file::{Bounds as Interval, DisturbanceBounds};

/// The parameter box of `[vehicles]` (A3) and the disturbance bounds of `[vehicles.disturbance]` (A2).
#[derive(Clone, Debug)]
pub struct ParameterBox {
    pub mass_kg: Interval,
    pub air_drag_kg_per_m: Interval,
    pub rolling_resistance: Interval,
    pub inertial_delay_s: Interval,
    pub disturbance: DisturbanceBounds,
}

/// The larger magnitude of an interval's ends.
fn max_abs(b: Interval) -> f64 {
    b[0].abs().max(b[1].abs())
}

impl ParameterBox {
    /// b_lo = 1/(m_hi tau_hi) (Lemma 1's underline b).
    pub fn b_lo(&self) -> f64 {
        1.0 / (self.mass_kg[1] * self.inertial_delay_s[1])
    }

    /// b_hi = 1/(m_lo tau_lo) (Lemma 1's overline b).
    pub fn b_hi(&self) -> f64 {
        1.0 / (self.mass_kg[0] * self.inertial_delay_s[0])
    }

    /// cb = max{(b_hi - b_hat)/b_hat, (b_hat - b_lo)/b_hat} (Lemma 1).
    pub fn cb_bar(&self, b_hat: f64) -> f64 {
        ((self.b_hi() - b_hat) / b_hat).max((b_hat - self.b_lo()) / b_hat)
    }

    /// sigma_1 >= sup |sigma|: |l1 e^(-l2 t) + l3 sin(l4 t)| <= max|l1| + max|l3| (A2).
    pub fn sigma1(&self) -> f64 {
        let d = &self.disturbance;
        max_abs(d.decay_amplitude_mps3) + max_abs(d.sine_amplitude_mps3)
    }

    /// sigma_2 >= sup |sigma'|: |-l1 l2 e^(-l2 t) + l3 l4 cos(l4 t)| <= max|l1| max|l2| + max|l3| max|l4| (A2).
    pub fn sigma2(&self) -> f64 {
        let d = &self.disturbance;
        max_abs(d.decay_amplitude_mps3) * max_abs(d.decay_rate_per_s)
            + max_abs(d.sine_amplitude_mps3) * max_abs(d.sine_freq_rad_per_s)
    }
}

/// One follower's constants (Lemma 1, Theorem 1 and their proofs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bounds {
    /// i, 1-based.
    pub follower: usize,
    pub b_lo: f64,
    pub b_hi: f64,
    /// cb_bar (Lemma 1).
    pub cb_bar: f64,
    pub sigma1: f64,
    pub sigma2: f64,
    /// e1bar, the bound on the observer error |e_1i| (Lemma 1).
    pub e1_bar: f64,
    /// vbar_i = (2 h1 + k1) delta + vbar_{i-1} (Theorem 1), m/s.
    pub v_bar: f64,
    /// abar_i = (2 h2 + h1 k2 + h1^2 + h1/kappa1) delta (Theorem 1), m/s^2.
    pub a_bar: f64,
    /// abar_{i-1}: a0bar for follower 1, m/s^2.
    pub a_prev_bar: f64,
    /// alpha_3 >= |alpha_1'| (Theorem 1).
    pub alpha3: f64,
    /// alpha_4 >= |alpha_2'| (Theorem 1).
    pub alpha4: f64,
    /// c_1 of the |q'| bound (proof of Theorem 1, used by Lemma 1).
    pub c1: f64,
    /// c_2 of the |q'| bound.
    pub c2: f64,
    /// B of |u'| <= l |psi| + B (eq. absdu_i), N/s.
    pub big_b: f64,
}

/// The constants of every follower, in order (vbar and abar_{i-1} chain along the platoon).
pub fn per_follower(input: &DesignInput) -> Vec<Bounds> {
    let mut out: Vec<Bounds> = Vec::with_capacity(input.followers.len());
    for f in &input.followers {
        let (v_prev_bar, a_prev_bar) = match out.last() {
            Some(b) => (b.v_bar, b.a_bar),
            None => (input.leader.v0_bar, input.leader.a0_bar),
        };
        out.push(follower(input, f, v_prev_bar, a_prev_bar));
    }
    out
}

/// e1bar (Lemma 1): |e_1i(0)| <= e1bar, with tau_lo for |a(0)|/tau and the 2 c v(0) a(0)/m term.
pub fn e1_bar(p: &ParameterBox, f: &FollowerCase) -> f64 {
    let (v, a) = (f.initial[1], f.initial[2]);
    let (m_lo, c_hi, mu_hi, tau_lo) = (
        p.mass_kg[0],
        p.air_drag_kg_per_m[1],
        p.rolling_resistance[1],
        p.inertial_delay_s[0],
    );
    let b_hat = f.eso.b_hat;
    a.abs() / tau_lo
        + c_hi * v * v / (m_lo * tau_lo)
        + 2.0 * c_hi * (v * a).abs() / m_lo
        + G * mu_hi / tau_lo
        + (p.b_hi() - b_hat).max(b_hat - p.b_lo()) * f.u0.abs()
        + p.sigma1()
        + f.q_hat0.abs()
}

fn follower(input: &DesignInput, f: &FollowerCase, v_prev_bar: f64, a_prev_bar: f64) -> Bounds {
    let p = &input.params;
    let delta = input.delta;
    let g = f.dsc;
    let (k1, k2, k3, kappa1, kappa2, h1, h2) = (g.k1, g.k2, g.k3, g.kappa1, g.kappa2, g.h1, g.h2);
    let (l, b_hat) = (f.eso.l, f.eso.b_hat);
    let (m_lo, c_hi, tau_lo) = (p.mass_kg[0], p.air_drag_kg_per_m[1], p.inertial_delay_s[0]);
    let cb = p.cb_bar(b_hat);
    let e1_bar = e1_bar(p, f);
    let v_bar = (2.0 * h1 + k1) * delta + v_prev_bar;
    let a_bar = (2.0 * h2 + h1 * k2 + h1 * h1 + h1 / kappa1) * delta;
    // eq. dalpha_1i on Omega
    let alpha3 = a_prev_bar / h1 + (2.0 * k1 + k1 * k1 / h1) * delta;
    // eq. dalpha_2i on Omega; alpha_1'/kappa_1 is bounded by alpha_3/kappa_1, outside delta
    let alpha4 = ((k1 * h1 * h1
        + k2 * h1 * h1
        + (h1 / (kappa1 * kappa1) - h1.powi(3)).abs()
        + (h1 * k2 * k2 - h1.powi(3)).abs())
        / h2
        + 2.0 * k2)
        * delta
        + alpha3 / kappa1;
    // b_hat |u'| - (l + k3)|e1| - l b_hat |psi| on Omega (eq. u_i2, h_2 times its bracket)
    let u_rest = h2
        * ((h2
            + (k2 + k3) * h2 / h1
            + (k3 * k3 - h2 * h2 / (h1 * h1)).abs()
            + (h2 * h2 / (h1 * h1) - 1.0 / (kappa2 * kappa2)).abs())
            * delta
            + alpha4 / kappa2);
    let plant = 1.0 / tau_lo + 2.0 * c_hi * v_bar / m_lo;
    let c1 = plant * (k3 + h2 / h1 + 1.0 / kappa2) * h2 * delta
        + 2.0 * c_hi * v_bar * a_bar / (m_lo * tau_lo)
        + 2.0 * c_hi * a_bar * a_bar / m_lo
        + p.sigma2()
        + cb * u_rest;
    let c2 = plant + cb * k3;
    Bounds {
        follower: f.index,
        b_lo: p.b_lo(),
        b_hi: p.b_hi(),
        cb_bar: cb,
        sigma1: p.sigma1(),
        sigma2: p.sigma2(),
        e1_bar,
        v_bar,
        a_bar,
        a_prev_bar,
        alpha3,
        alpha4,
        c1,
        c2,
        big_b: ((l + k3) * e1_bar + u_rest) / b_hat,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_box() -> ParameterBox {
        ParameterBox {
            mass_kg: [1500.0, 2000.0],
            air_drag_kg_per_m: [0.2, 0.4],
            rolling_resistance: [0.02, 0.05],
            inertial_delay_s: [0.2, 0.4],
            disturbance: DisturbanceBounds {
                decay_amplitude_mps3: [1.0, 20.0],
                decay_rate_per_s: [0.1, 0.5],
                sine_amplitude_mps3: [0.5, 1.0],
                sine_freq_rad_per_s: [4.0, 8.0],
            },
        }
    }

    #[test]
    fn section_5_box_by_hand() {
        // b in [1/800, 1/300]; b_hat = 0.003: cb = max(0.000333/0.003, 0.00175/0.003) = 0.5833.
        let p = paper_box();
        assert!((p.b_lo() - 1.0 / 800.0).abs() < 1e-15);
        assert!((p.b_hi() - 1.0 / 300.0).abs() < 1e-15);
        assert!((p.cb_bar(0.003) - 0.00175 / 0.003).abs() < 1e-12);
        // sigma_1 = 20 + 1, sigma_2 = 20*0.5 + 1*8.
        assert_eq!(p.sigma1(), 21.0);
        assert_eq!(p.sigma2(), 18.0);
    }
}
