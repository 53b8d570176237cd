//! The event-triggered extended state observer: eqs. ESO, ET1 and ET2.
//!
//! Discretisation at control period T: the trigger is evaluated at each sample t_k = kT,
//! and s is advanced by forward Euler with gamma held over [t_k, t_k + T). Forward Euler is
//! stable when l*T*b/b_hat < 2 (see `EsoGains::euler_margin`). Under
//! `Discretisation::ZeroOrderHold`, s moves exactly with a and gamma held:
//! s_{k+1} = s_eq + exp(-l T) (s_k - s_eq), s_eq = -l a - b_hat gamma, stable for every T.

use super::discretisation::Discretisation;

/// Observer gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EsoGains {
    /// l_i, observer gain, 1/s.
    pub l: f64,
    /// b_hat_i, the design estimate of b_i = 1/(m_i tau_i).
    pub b_hat: f64,
    /// M_i, triggering threshold on |psi| = |gamma - u|, N.
    pub m_threshold: f64,
    /// T, control period, s.
    pub t: f64,
    /// How s moves over T.
    pub discretisation: Discretisation,
}

impl EsoGains {
    /// l*T*b/b_hat for a true gain b: forward Euler of the closed observer loop needs < 2.
    pub fn euler_margin(&self, b: f64) -> f64 {
        self.l * self.t * b / self.b_hat
    }
}

/// Observer state: s_i and the held input gamma_i.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EtEso {
    pub gains: EsoGains,
    /// s_i, with s_i(0) = 0.
    pub s: f64,
    /// gamma_i = u(t_k), the input last sent to the observer (eq. ET1).
    pub gamma: f64,
    /// Whether t_1 = 0 has happened.
    started: bool,
    /// Number of triggering instants so far.
    pub triggers: u64,
    /// 1 - exp(-l T) (zero-order hold only).
    share: f64,
}

impl EtEso {
    /// A fresh observer with s(0) = 0.
    pub fn new(gains: EsoGains) -> Self {
        Self {
            gains,
            s: 0.0,
            gamma: 0.0,
            started: false,
            triggers: 0,
            share: share(&gains),
        }
    }

    /// New gains; s, gamma and the trigger count are kept.
    pub fn set_gains(&mut self, gains: EsoGains) {
        self.gains = gains;
        self.share = share(&gains);
    }

    /// q_hat = s + l a (eq. ESO).
    pub fn q_hat(&self, a: f64) -> f64 {
        self.s + self.gains.l * a
    }

    /// Eqs. ET1-ET2: send u to the observer when |gamma - u| >= M, or at t_1 = 0. Returns whether it fired.
    pub fn sample_input(&mut self, u: f64) -> bool {
        let fire = !self.started || (self.gamma - u).abs() >= self.gains.m_threshold;
        if fire {
            self.gamma = u;
            self.started = true;
            self.triggers += 1;
        }
        fire
    }

    /// s' = -l s - l^2 a - l b_hat gamma (eq. ESO), one step of T.
    pub fn advance(&mut self, a: f64) {
        let EsoGains { l, b_hat, t, .. } = self.gains;
        match self.gains.discretisation {
            Discretisation::ForwardEuler => {
                self.s += t * (-l * self.s - l * l * a - l * b_hat * self.gamma)
            }
            Discretisation::ZeroOrderHold => {
                self.s -= self.share * (self.s + l * a + b_hat * self.gamma)
            }
        }
    }
}

fn share(g: &EsoGains) -> f64 {
    Discretisation::ZeroOrderHold.step_share(g.t, 1.0 / g.l)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GAINS: EsoGains = EsoGains {
        l: 1200.0,
        b_hat: 0.003,
        m_threshold: 50.0,
        t: 1e-3,
        discretisation: Discretisation::ForwardEuler,
    };

    #[test]
    fn first_sample_always_triggers_then_threshold_applies() {
        let mut eso = EtEso::new(GAINS);
        assert!(eso.sample_input(10.0));
        assert!(!eso.sample_input(59.9));
        assert!(eso.sample_input(60.0));
        assert_eq!(eso.gamma, 60.0);
        assert_eq!(eso.triggers, 2);
    }

    #[test]
    fn euler_step_by_hand() {
        // s = 0, a = 1, gamma = 100: s' = -1200^2 - 1200*0.003*100 = -1_440_360; s = -1440.36.
        let mut eso = EtEso::new(GAINS);
        eso.sample_input(100.0);
        eso.advance(1.0);
        assert!((eso.s + 1440.36).abs() < 1e-9);
        assert!((eso.q_hat(1.0) - (-240.36)).abs() < 1e-9);
    }

    #[test]
    fn estimates_a_constant_unmodelled_term() {
        // Plant a' = q + b_hat u with q = -3 and u = 0: q_hat converges to q.
        let mut eso = EtEso::new(GAINS);
        let (mut a, q) = (0.0, -3.0);
        for _ in 0..200 {
            eso.sample_input(0.0);
            eso.advance(a);
            a += GAINS.t * q;
        }
        assert!((eso.q_hat(a) - q).abs() < 1e-6, "q_hat = {}", eso.q_hat(a));
    }

    #[test]
    fn exact_update_is_stable_where_euler_is_not() {
        // l T = 3 > 2: Euler diverges, the exact update reaches s_eq = -l a - b_hat gamma.
        let coarse = |discretisation| EsoGains {
            t: 2.5e-3,
            discretisation,
            ..GAINS
        };
        let mut euler = EtEso::new(coarse(Discretisation::ForwardEuler));
        let mut exact = EtEso::new(coarse(Discretisation::ZeroOrderHold));
        for eso in [&mut euler, &mut exact] {
            eso.sample_input(100.0);
            for _ in 0..100 {
                eso.advance(1.0);
            }
        }
        assert!(euler.s.abs() > 1e6, "Euler s = {}", euler.s);
        assert!(
            (exact.s - (-1200.0 - 0.3)).abs() < 1e-9,
            "exact s = {}",
            exact.s
        );
    }
}
