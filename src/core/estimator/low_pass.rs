//! The baseline filter: each channel through a first-order low-pass of time constant T,
//! y+ = y + beta (x - y) with beta = dt/(T + dt) (backward Euler), started at the first reading.

/// The low-pass of every channel of one follower.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LowPass {
    beta: f64,
    y: Option<[f64; 4]>,
}

impl LowPass {
    /// A filter of time constant `time_constant_s` stepped every `dt_s`.
    pub fn new(time_constant_s: f64, dt_s: f64) -> Self {
        Self {
            beta: dt_s / (time_constant_s + dt_s),
            y: None,
        }
    }

    /// One control period with the readings `x` (held between samples): the filtered readings.
    pub fn step(&mut self, x: [f64; 4]) -> [f64; 4] {
        let beta = self.beta;
        let y = match self.y {
            None => x,
            Some(y) => std::array::from_fn(|i| y[i] + beta * (x[i] - y[i])),
        };
        self.y = Some(y);
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_rises_as_a_first_order_lag() {
        let mut f = LowPass::new(0.1, 0.001);
        assert_eq!(f.step([0.0; 4]), [0.0; 4]);
        let mut y = [0.0; 4];
        for _ in 0..100 {
            y = f.step([1.0, 2.0, 3.0, 4.0]);
        }
        // After one time constant, 1 - (1 - beta)^100 ~ 1 - e^-1 of the step.
        let expect = 1.0 - (1.0f64 - 0.001 / 0.101).powi(100);
        assert!((y[0] - expect).abs() < 1e-12 && (expect - 0.632).abs() < 0.01);
        assert!((y[3] - 4.0 * expect).abs() < 1e-12);
    }
}
