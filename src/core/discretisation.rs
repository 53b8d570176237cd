//! How the observer (eq. ESO) and the surface filters (eqs. beta_1i, beta_2i) are advanced over
//! one control period T with their inputs held.

use serde::{Deserialize, Serialize};

/// The update of a first-order system x' = -(x - x_eq)/tc over T, x_eq held.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Discretisation {
    /// x += T (x_eq - x)/tc: the paper-faithful default, stable for T/tc < 2.
    #[default]
    ForwardEuler,
    /// x = x_eq + exp(-T/tc) (x - x_eq): exact under a zero-order hold, stable for every T.
    ZeroOrderHold,
}

impl Discretisation {
    /// The scenario's name for it.
    pub fn as_str(self) -> &'static str {
        match self {
            Discretisation::ForwardEuler => "forward_euler",
            Discretisation::ZeroOrderHold => "zero_order_hold",
        }
    }

    /// The share of the distance to equilibrium covered in one period: T/tc or 1 - exp(-T/tc).
    pub fn step_share(self, period_s: f64, time_constant_s: f64) -> f64 {
        match self {
            Discretisation::ForwardEuler => period_s / time_constant_s,
            Discretisation::ZeroOrderHold => -(-period_s / time_constant_s).exp_m1(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_by_hand() {
        assert_eq!(Discretisation::ForwardEuler.step_share(1e-3, 0.01), 0.1);
        let zoh = Discretisation::ZeroOrderHold.step_share(1e-3, 0.01);
        assert!((zoh - (1.0 - (-0.1f64).exp())).abs() < 1e-15);
        // Exact: stays below 1 however coarse the period.
        assert!(Discretisation::ZeroOrderHold.step_share(10.0, 0.01) <= 1.0);
    }
}
