//! Smooth reference moves: a quintic from a start state (value, rate, acceleration) to rest at a
//! target over a fixed time. Its jerk is bounded and continuous inside the move, so a spacing
//! reference moved along it never asks a law for a force step. Pure: time is an argument.

/// A value, its rate and its acceleration at one instant (m, m/s, m/s^2 for a gap).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Motion {
    pub value: f64,
    pub rate: f64,
    pub accel: f64,
}

/// The largest acceleration a switch transient may ask of a spacing reference, m/s^2.
pub const SETTLE_ACCEL_MPS2: f64 = 1.0;

/// How long a jump `start` of a spacing reference takes to absorb: `settle_s`, longer when the
/// jump is so large that the move would ask more than `SETTLE_ACCEL_MPS2` (a rest-to-rest
/// quintic over d in T peaks at 5.77 d / T^2; a start rate v takes about 2 v / a to bring to rest).
pub fn settle_time_s(start: Motion, settle_s: f64) -> f64 {
    let a = SETTLE_ACCEL_MPS2;
    let by_gap = (5.78 * start.value.abs() / a).sqrt();
    let by_rate = 2.0 * start.rate.abs() / a;
    settle_s.max(by_gap).max(by_rate).max(f64::EPSILON)
}

/// A move from `start` (at t = 0) to rest at `target` (from t = duration on).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quintic {
    /// Coefficients of p(t) = sum c_n t^n.
    c: [f64; 6],
    target: f64,
    duration_s: f64,
}

impl Quintic {
    /// The move from `start` to rest at `target` in `duration_s` (> 0) seconds.
    pub fn new(start: Motion, target: f64, duration_s: f64) -> Self {
        let t = duration_s;
        let (p0, v0, a0) = (start.value, start.rate, start.accel);
        let d = target - p0;
        // Rest at t = T: p(T) = target, p'(T) = p''(T) = 0.
        let c3 = (10.0 * d - 6.0 * v0 * t - 1.5 * a0 * t * t) / t.powi(3);
        let c4 = (-15.0 * d + 8.0 * v0 * t + 1.5 * a0 * t * t) / t.powi(4);
        let c5 = (6.0 * d - 3.0 * v0 * t - 0.5 * a0 * t * t) / t.powi(5);
        Self {
            c: [p0, v0, 0.5 * a0, c3, c4, c5],
            target,
            duration_s,
        }
    }

    /// Where the move is `t` seconds after it began (before 0: its start; after: at rest).
    pub fn at(&self, t: f64) -> Motion {
        if t >= self.duration_s {
            return Motion {
                value: self.target,
                ..Motion::default()
            };
        }
        let t = t.max(0.0);
        let c = &self.c;
        Motion {
            value: c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5])))),
            rate: c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5]))),
            accel: 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5])),
        }
    }

    /// How long the move takes, s.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// The largest |jerk| over the move, m/s^3 (jerk is a quadratic in t: its ends and vertex).
    pub fn peak_jerk(&self) -> f64 {
        let c = &self.c;
        let jerk = |t: f64| 6.0 * c[3] + 24.0 * c[4] * t + 60.0 * c[5] * t * t;
        let mut peak = jerk(0.0).abs().max(jerk(self.duration_s).abs());
        if c[5] != 0.0 {
            let vertex = -24.0 * c[4] / (120.0 * c[5]);
            if (0.0..self.duration_s).contains(&vertex) {
                peak = peak.max(jerk(vertex).abs());
            }
        }
        peak
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_move_starts_where_asked_and_ends_at_rest_on_its_target() {
        let start = Motion {
            value: -6.0,
            rate: 1.5,
            accel: 0.3,
        };
        let q = Quintic::new(start, 2.0, 8.0);
        let s = q.at(0.0);
        assert!((s.value + 6.0).abs() < 1e-12 && (s.rate - 1.5).abs() < 1e-12);
        assert!((s.accel - 0.3).abs() < 1e-12);
        let near_end = q.at(8.0 - 1e-9);
        assert!((near_end.value - 2.0).abs() < 1e-6 && near_end.rate.abs() < 1e-6);
        assert_eq!(q.at(9.0).value, 2.0);
    }

    #[test]
    fn the_peak_jerk_bounds_every_sampled_jerk() {
        let q = Quintic::new(Motion::default(), 10.0, 5.0);
        let dt = 1e-3;
        let mut worst: f64 = 0.0;
        for k in 1..4999 {
            let t = k as f64 * dt;
            let j = (q.at(t + dt).accel - q.at(t - dt).accel) / (2.0 * dt);
            worst = worst.max(j.abs());
        }
        assert!(
            worst <= q.peak_jerk() * 1.001,
            "{worst} > {}",
            q.peak_jerk()
        );
        // 60 d / T^3 for a rest-to-rest move.
        assert!((q.peak_jerk() - 60.0 * 10.0 / 125.0).abs() < 1e-9);
    }
}
