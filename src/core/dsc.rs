//! The modified dynamic-surface controller: eqs. alpha_1i, z_1i, beta_1i, alpha_2i, z_2i,
//! beta_2i and u_i.
//!
//! Discretisation: the filters kappa beta' + beta = alpha are advanced by forward Euler,
//! beta_{k+1} = beta_k - T eta_k/kappa, so that the -eta/kappa feed-forward in alpha_2 and u
//! equals the discrete derivative of beta (shared/NOTES.md). beta_1(0) = alpha_1(0) and
//! beta_2(0) = alpha_2(0) (the paper prints alpha_1(0) for the latter; the proof needs eta_2(0) = 0).
//! Under `Discretisation::ZeroOrderHold` the filters move exactly,
//! beta_{k+1} = beta_k - (1 - exp(-T/kappa)) eta_k, and the feed-forward is that step over T,
//! so that it still equals the discrete derivative of beta.
//! The cross-coupling terms take the anti-windup compensated surfaces (`anti_windup`).

use super::discretisation::Discretisation;

/// Controller gains (Section 3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DscGains {
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    /// kappa_1, s.
    pub kappa1: f64,
    /// kappa_2, s.
    pub kappa2: f64,
    /// h_1, virtual velocity gain.
    pub h1: f64,
    /// h_2, virtual acceleration gain.
    pub h2: f64,
    pub b_hat: f64,
    /// T, control period, s.
    pub t: f64,
    /// How the filters move over T.
    pub discretisation: Discretisation,
}

/// Filter states beta_1, beta_2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dsc {
    pub gains: DscGains,
    pub beta1: f64,
    pub beta2: f64,
    started: bool,
    /// 1 - exp(-T/kappa_1), 1 - exp(-T/kappa_2) (zero-order hold only).
    shares: [f64; 2],
}

impl Dsc {
    /// A controller whose filters initialise on the first sample.
    pub fn new(gains: DscGains) -> Self {
        Self {
            gains,
            beta1: 0.0,
            beta2: 0.0,
            started: false,
            shares: shares(&gains),
        }
    }

    /// New gains; the filter states are kept.
    pub fn set_gains(&mut self, gains: DscGains) {
        self.gains = gains;
        self.shares = shares(&gains);
    }

    /// The filter's feed-forward -beta' and its step over T, for eta = beta - alpha.
    fn filter(&self, eta: f64, kappa: f64, share: f64) -> (f64, f64) {
        match self.gains.discretisation {
            Discretisation::ForwardEuler => (eta / kappa, self.gains.t * eta / kappa),
            Discretisation::ZeroOrderHold => (share * eta / self.gains.t, share * eta),
        }
    }

    /// u_i from e_i, v_i, a_i, v_{i-1} and q_hat_i (eq. u_i), the cross terms compensated by
    /// `[xi_0, xi_1]` of the anti-windup (`anti_windup.rs`); then advances the filters by T.
    pub fn control(
        &mut self,
        e: f64,
        v: f64,
        a: f64,
        v_prev: f64,
        q_hat: f64,
        [xi0, xi1]: [f64; 2],
    ) -> f64 {
        let DscGains {
            k1,
            k2,
            k3,
            kappa1,
            kappa2,
            h1,
            h2,
            b_hat,
            ..
        } = self.gains;
        // eq. alpha_1i
        let alpha1 = (v_prev + k1 * e) / h1;
        if !self.started {
            self.beta1 = alpha1;
        }
        let eta1 = self.beta1 - alpha1;
        let z1 = v / h1 - self.beta1; // eq. z_1i
        let (e_bar, z1_bar) = (e - xi0, z1 - xi1);
        let (ff1, step1) = self.filter(eta1, kappa1, self.shares[0]);
        let alpha2 = h1 * (-k2 * z1 - ff1 + h1 * e_bar) / h2; // eq. alpha_2i
        if !self.started {
            self.beta2 = alpha2;
            self.started = true;
        }
        let eta2 = self.beta2 - alpha2;
        let z2 = a / h2 - self.beta2; // eq. z_2i
        let (ff2, step2) = self.filter(eta2, kappa2, self.shares[1]);
        // eq. u_i
        let u = h2 * (-q_hat / h2 - k3 * z2 - h2 * z1_bar / h1 - ff2) / b_hat;
        // eqs. beta_1i, beta_2i: beta' = (alpha - beta)/kappa = -eta/kappa
        self.beta1 -= step1;
        self.beta2 -= step2;
        u
    }
}

fn shares(g: &DscGains) -> [f64; 2] {
    let share = |kappa| Discretisation::ZeroOrderHold.step_share(g.t, kappa);
    [share(g.kappa1), share(g.kappa2)]
}

/// The eps = 0.1 gains of Section 5 at T = 1 ms (the unit tests' here and in design).
pub const PAPER_GAINS: DscGains = DscGains {
    k1: 0.8,
    k2: 1.5,
    k3: 300.0,
    kappa1: 0.05,
    kappa2: 0.01,
    h1: 2.0,
    h2: 8.0,
    b_hat: 0.003,
    t: 1e-3,
    discretisation: Discretisation::ForwardEuler,
};

#[cfg(test)]
mod tests {
    use super::*;

    const GAINS: DscGains = PAPER_GAINS;
    const FREE: [f64; 2] = [0.0; 2];

    #[test]
    fn first_sample_by_hand() {
        // e = 1, v = 10, a = 0, v_prev = 10, q_hat = 0:
        // alpha1 = (10 + 0.8)/2 = 5.4 = beta1, z1 = 5 - 5.4 = -0.4,
        // alpha2 = 2 (1.5*0.4 + 2)/8 = 0.65 = beta2, z2 = -0.65,
        // u = 8 (300*0.65 + 8*0.4/2)/0.003 = 8*196.6/0.003.
        let mut dsc = Dsc::new(GAINS);
        let u = dsc.control(1.0, 10.0, 0.0, 10.0, 0.0, FREE);
        assert!((u - 8.0 * 196.6 / 0.003).abs() < 1e-6, "u = {u}");
        assert!((dsc.beta1 - 5.4).abs() < 1e-12);
        assert!((dsc.beta2 - 0.65).abs() < 1e-12);
    }

    #[test]
    fn filters_move_by_forward_euler() {
        // Second sample with e = 0: alpha1 = 5, eta1 = 0.4, beta1 -> 5.4 - 1e-3*0.4/0.05 = 5.392.
        let mut dsc = Dsc::new(GAINS);
        dsc.control(1.0, 10.0, 0.0, 10.0, 0.0, FREE);
        dsc.control(0.0, 10.0, 0.0, 10.0, 0.0, FREE);
        assert!((dsc.beta1 - 5.392).abs() < 1e-12);
    }

    #[test]
    fn equilibrium_gives_the_force_that_cancels_q_hat() {
        // At e = 0, equal speeds v = 2 h1 ... i.e. z1 = 0, a = 0: u = -q_hat/b_hat.
        let mut dsc = Dsc::new(GAINS);
        let u = dsc.control(0.0, 10.0, 0.0, 10.0, -1.5, FREE);
        assert!((u - 1.5 / 0.003).abs() < 1e-9);
    }
}
