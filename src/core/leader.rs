//! The virtual leader's input u_0(t) (eq. Model0) for a sequence of sin^2 manoeuvres.

/// One manoeuvre: a_des(t) = A sin^2(pi (t - t_s)/D) on [t_s, t_s + D), 0 outside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sin2Pulse {
    /// t_s, s.
    pub start: f64,
    /// D, s.
    pub duration: f64,
    /// A, m/s^2 (negative for a deceleration).
    pub peak: f64,
}

impl Sin2Pulse {
    fn phase(&self, t: f64) -> Option<f64> {
        let s = t - self.start;
        (s >= 0.0 && s < self.duration).then(|| std::f64::consts::PI * s / self.duration)
    }

    /// a_des(t).
    pub fn accel(&self, t: f64) -> f64 {
        self.phase(t).map_or(0.0, |w| self.peak * w.sin().powi(2))
    }

    /// d(a_des)/dt = A (pi/D) sin(2 pi (t - t_s)/D).
    pub fn jerk(&self, t: f64) -> f64 {
        self.phase(t).map_or(0.0, |w| {
            self.peak * std::f64::consts::PI / self.duration * (2.0 * w).sin()
        })
    }
}

/// u_0(t) = a_des + tau_0 a_des', so that a_0 follows a_des exactly from a_0(0) = 0.
pub fn leader_input(pulses: &[Sin2Pulse], tau0: f64, t: f64) -> f64 {
    pulses.iter().map(|p| p.accel(t) + tau0 * p.jerk(t)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::plant::{integrate, leader_derivative, State};

    const PAPER: Sin2Pulse = Sin2Pulse {
        start: 6.0,
        duration: 3.0,
        peak: 2.0,
    };

    #[test]
    fn pulse_values_by_hand() {
        assert_eq!(PAPER.accel(5.0), 0.0);
        assert!((PAPER.accel(7.5) - 2.0).abs() < 1e-12);
        assert!((PAPER.jerk(6.75) - 2.0 * std::f64::consts::PI / 3.0).abs() < 1e-12);
        assert_eq!(PAPER.accel(9.0), 0.0);
    }

    #[test]
    fn leader_goes_from_10_to_13_mps() {
        // Integral of 2 sin^2 over 3 s is 3 m/s.
        let f = |t: f64, x: &State| leader_derivative(0.5, x, leader_input(&[PAPER], 0.5, t));
        let x = integrate(f, 0.0, &State::new(0.0, 10.0, 0.0), 1e-3, 10_000);
        assert!((x[1] - 13.0).abs() < 1e-6, "v = {}", x[1]);
        assert!(x[2].abs() < 1e-6);
    }
}
