//! The state d periods ahead, for a law whose command acts d periods late: the observer's model
//! a' = q_hat + b_hat u (eq. ESO), with q_hat and the preceding vehicle's speed held over the
//! horizon, stepped by forward Euler through the forces still in flight. This is the discrete
//! predictor of predictor-based ESO control (after Z. Artstein, "Linear systems with delayed
//! controls: a reduction", IEEE TAC 27(4), 1982, and the predictor-observer of S. Li, J. Yang,
//! W.-H. Chen, X. Chen, "Disturbance Observer-Based Control: Methods and Applications", CRC, 2014,
//! ch. 9): the surface controller then acts on the state its command will meet.

/// Spacing error, speed and acceleration: the states the surface controller reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Predicted {
    /// e_i, m.
    pub e: f64,
    /// v_i, m/s.
    pub v: f64,
    /// a_i, m/s^2.
    pub a: f64,
}

/// (e, v, a) after the forces `in_flight` (oldest first), one period T each.
pub fn ahead(
    now: Predicted,
    preceding_speed: f64,
    q_hat: f64,
    b_hat: f64,
    t: f64,
    in_flight: impl Iterator<Item = f64>,
) -> Predicted {
    in_flight.fold(now, |x, u| Predicted {
        e: x.e + t * (preceding_speed - x.v),
        v: x.v + t * x.a,
        a: x.a + t * (q_hat + b_hat * u),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_periods_by_hand() {
        // a: 0 -> 0.1 (q_hat + b_hat u = 1 + 0.001*1000 ... = 2?) checked term by term.
        let now = Predicted {
            e: 1.0,
            v: 10.0,
            a: 0.0,
        };
        let x = ahead(now, 11.0, 1.0, 0.001, 0.1, [1000.0, 0.0].into_iter());
        // Step 1: e = 1 + 0.1*1 = 1.1, v = 10, a = 0.1*(1 + 1) = 0.2.
        // Step 2: e = 1.1 + 0.1*1 = 1.2, v = 10 + 0.02 = 10.02, a = 0.2 + 0.1*1 = 0.3.
        assert!((x.e - 1.2).abs() < 1e-12 && (x.v - 10.02).abs() < 1e-12);
        assert!((x.a - 0.3).abs() < 1e-12);
        assert_eq!(ahead(now, 11.0, 1.0, 0.001, 0.1, std::iter::empty()), now);
    }
}
