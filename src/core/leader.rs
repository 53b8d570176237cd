//! The virtual leader's input u_0(t) (eq. Model0): sin^2 manoeuvres or a recorded drive.

use crate::plant::{integrate, leader_derivative, State};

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

/// A recorded drive as a C^1 speed profile v(t): a cubic Hermite between samples, so that the
/// acceleration v' is continuous and the jerk v'' is bounded (piecewise linear).
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedProfile {
    time_s: Vec<f64>,
    speed_mps: Vec<f64>,
    /// v' at each sample, m/s^2.
    slope_mps2: Vec<f64>,
}

impl SpeedProfile {
    /// The monotone cubic (PCHIP, Fritsch-Carlson with Fritsch-Butland slopes, as SciPy's
    /// `PchipInterpolator`) through speeds at strictly increasing times (at least two): between
    /// two samples it stays between their speeds, so it never overshoots the recording.
    pub fn pchip(time_s: Vec<f64>, speed_mps: Vec<f64>) -> Self {
        let n = time_s.len();
        assert!(n >= 2 && speed_mps.len() == n, "two samples or more");
        let h: Vec<f64> = time_s.windows(2).map(|w| w[1] - w[0]).collect();
        let delta: Vec<f64> = (0..n - 1)
            .map(|k| (speed_mps[k + 1] - speed_mps[k]) / h[k])
            .collect();
        let mut d = vec![0.0; n];
        if n == 2 {
            d = vec![delta[0]; 2];
        } else {
            for k in 1..n - 1 {
                let (a, b) = (delta[k - 1], delta[k]);
                if a * b > 0.0 {
                    let (w1, w2) = (2.0 * h[k] + h[k - 1], h[k] + 2.0 * h[k - 1]);
                    d[k] = (w1 + w2) / (w1 / a + w2 / b);
                }
            }
            d[0] = end_slope(h[0], h[1], delta[0], delta[1]);
            d[n - 1] = end_slope(h[n - 2], h[n - 3], delta[n - 2], delta[n - 3]);
        }
        Self {
            time_s,
            speed_mps,
            slope_mps2: d,
        }
    }

    /// Acceleration linear between samples; speed its integral, `speed0_mps` at the first sample.
    pub fn from_accel(time_s: Vec<f64>, accel_mps2: Vec<f64>, speed0_mps: f64) -> Self {
        let n = time_s.len();
        assert!(n >= 2 && accel_mps2.len() == n, "two samples or more");
        let mut v = vec![speed0_mps; n];
        for k in 1..n {
            let h = time_s[k] - time_s[k - 1];
            v[k] = v[k - 1] + 0.5 * h * (accel_mps2[k - 1] + accel_mps2[k]);
        }
        // The cubic Hermite with these end values and slopes is that quadratic exactly.
        Self {
            time_s,
            speed_mps: v,
            slope_mps2: accel_mps2,
        }
    }

    /// The same profile with `dv_mps` added to every speed.
    pub fn shifted(mut self, dv_mps: f64) -> Self {
        self.speed_mps.iter_mut().for_each(|v| *v += dv_mps);
        self
    }

    /// The first and last sample times, s.
    pub fn span_s(&self) -> (f64, f64) {
        (self.time_s[0], self.time_s[self.time_s.len() - 1])
    }

    /// The samples' times, s.
    pub fn times_s(&self) -> &[f64] {
        &self.time_s
    }

    /// The segment k with t in [t_k, t_k+1); the end segments extend beyond the span.
    pub fn segment(&self, t: f64) -> usize {
        let n = self.time_s.len();
        self.time_s.partition_point(|&x| x <= t).clamp(1, n - 1) - 1
    }

    /// Segment k's length and s = (t - t_k)/h.
    fn local(&self, k: usize, t: f64) -> (f64, f64) {
        let h = self.time_s[k + 1] - self.time_s[k];
        (h, (t - self.time_s[k]) / h)
    }

    /// The Hermite terms of segment k: (v_k, h d_k, v_k+1, h d_k+1).
    fn terms(&self, k: usize, h: f64) -> [f64; 4] {
        let (v, d) = (&self.speed_mps, &self.slope_mps2);
        [v[k], h * d[k], v[k + 1], h * d[k + 1]]
    }

    /// v(t), m/s.
    pub fn speed(&self, t: f64) -> f64 {
        let k = self.segment(t);
        let (h, s) = self.local(k, t);
        let (s2, s3) = (s * s, s * s * s);
        dot(
            self.terms(k, h),
            [
                2.0 * s3 - 3.0 * s2 + 1.0,
                s3 - 2.0 * s2 + s,
                3.0 * s2 - 2.0 * s3,
                s3 - s2,
            ],
        )
    }

    /// v'(t), m/s^2.
    pub fn accel(&self, t: f64) -> f64 {
        self.accel_on(self.segment(t), t)
    }

    /// v'(t) by segment k's cubic, m/s^2.
    pub fn accel_on(&self, k: usize, t: f64) -> f64 {
        let (h, s) = self.local(k, t);
        let s2 = s * s;
        let b = [
            6.0 * s2 - 6.0 * s,
            3.0 * s2 - 4.0 * s + 1.0,
            6.0 * s - 6.0 * s2,
            3.0 * s2 - 2.0 * s,
        ];
        dot(self.terms(k, h), b) / h
    }

    /// v''(t), m/s^3 (from the right at a sample).
    pub fn jerk(&self, t: f64) -> f64 {
        self.jerk_on(self.segment(t), t)
    }

    /// v''(t) by segment k's cubic, m/s^3.
    pub fn jerk_on(&self, k: usize, t: f64) -> f64 {
        let (h, s) = self.local(k, t);
        let b = [12.0 * s - 6.0, 6.0 * s - 4.0, 6.0 - 12.0 * s, 6.0 * s - 2.0];
        dot(self.terms(k, h), b) / (h * h)
    }
}

fn dot(a: [f64; 4], b: [f64; 4]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// SciPy's one-sided three-point end slope, kept monotone.
fn end_slope(h0: f64, h1: f64, m0: f64, m1: f64) -> f64 {
    let sgn = |x: f64| if x == 0.0 { 0.0 } else { x.signum() };
    let d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
    if sgn(d) != sgn(m0) {
        0.0
    } else if sgn(m0) != sgn(m1) && d.abs() > 3.0 * m0.abs() {
        3.0 * m0
    } else {
        d
    }
}

/// What drives the virtual leader: sin^2 manoeuvres, or a recorded drive from `start_s` on.
#[derive(Clone, Debug, PartialEq)]
pub enum LeaderDrive {
    Manoeuvres(Vec<Sin2Pulse>),
    Recorded {
        profile: std::sync::Arc<SpeedProfile>,
        /// The recording's time at the run's t = 0, s.
        start_s: f64,
    },
}

impl LeaderDrive {
    /// u_0(t) = a_des + tau_0 a_des', with a_des the recording's v' when recorded.
    pub fn input(&self, tau0: f64, t: f64) -> f64 {
        match self {
            LeaderDrive::Manoeuvres(pulses) => leader_input(pulses, tau0, t),
            LeaderDrive::Recorded { profile, start_s } => {
                recorded_input(profile, profile.segment(start_s + t), tau0, start_s + t)
            }
        }
    }
}

/// u_0 = a_des + tau_0 a_des' by segment k of a recording, at the recording's time t.
fn recorded_input(p: &SpeedProfile, k: usize, tau0: f64, t: f64) -> f64 {
    p.accel_on(k, t) + tau0 * p.jerk_on(k, t)
}

/// eq. Model0's state advanced over [t0, t0 + n h] (run time) through a recording from `start_s`.
/// u_0 jumps at the samples (the jerk does), so each RK4 step takes the cubic of the segment its
/// midpoint lies on: a step that ends on a sample stays exact.
pub fn advance_recorded(
    p: &SpeedProfile,
    start_s: f64,
    tau0: f64,
    x: &State,
    t0: f64,
    h: f64,
    n: u32,
) -> State {
    let mut x = *x;
    for j in 0..n {
        let t = t0 + j as f64 * h;
        let k = p.segment(start_s + t + 0.5 * h);
        let f =
            |t: f64, x: &State| leader_derivative(tau0, x, recorded_input(p, k, tau0, start_s + t));
        x = integrate(f, t, &x, h, 1);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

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

    fn profile() -> SpeedProfile {
        SpeedProfile::pchip(vec![0.0, 1.0, 2.0, 3.0], vec![0.0, 1.0, 1.0, 0.0])
    }

    #[test]
    fn pchip_values_by_hand() {
        // Slopes 1.5, 0, 0, -1.5; on [0, 1] v = 1.5 s - 0.5 s^3.
        let p = profile();
        assert!((p.speed(0.5) - 0.6875).abs() < 1e-12);
        assert!((p.accel(0.5) - 1.125).abs() < 1e-12);
        assert!((p.jerk(0.5) + 1.5).abs() < 1e-12);
        assert_eq!((p.speed(1.5), p.accel(1.5), p.jerk(1.5)), (1.0, 0.0, 0.0));
        assert!((p.speed(2.5) - 0.6875).abs() < 1e-12);
        assert!((p.accel(3.0) + 1.5).abs() < 1e-12);
        let line = SpeedProfile::pchip(vec![0.0, 2.0], vec![1.0, 3.0]);
        assert_eq!(
            (line.speed(1.0), line.accel(1.0), line.jerk(1.0)),
            (2.0, 1.0, 0.0)
        );
    }

    #[test]
    fn pchip_accel_is_continuous_and_speed_never_overshoots() {
        let t: Vec<f64> = (0..40)
            .map(|k| k as f64 * 0.5 + (k % 3) as f64 * 0.1)
            .collect();
        let v: Vec<f64> = (0..40).map(|k| ((k * 7919) % 13) as f64).collect();
        let p = SpeedProfile::pchip(t.clone(), v.clone());
        for k in 1..t.len() - 1 {
            let (l, r) = (p.accel(t[k] - 1e-9), p.accel(t[k] + 1e-9));
            assert!((l - r).abs() < 1e-6, "a jumps at t = {}: {l} vs {r}", t[k]);
            assert!((p.speed(t[k]) - v[k]).abs() < 1e-12);
        }
        for k in 0..t.len() - 1 {
            let (lo, hi) = (v[k].min(v[k + 1]), v[k].max(v[k + 1]));
            for j in 0..=50 {
                let x = p.speed(t[k] + (t[k + 1] - t[k]) * j as f64 / 50.0);
                assert!(
                    x >= lo - 1e-12 && x <= hi + 1e-12,
                    "overshoot on segment {k}"
                );
            }
        }
    }

    #[test]
    fn accel_profile_is_linear_accel_and_its_integral() {
        let p = SpeedProfile::from_accel(vec![0.0, 1.0, 2.0, 3.0], vec![0.0, 1.0, 1.0, 0.0], 2.0);
        assert!((p.speed(0.5) - 2.125).abs() < 1e-12);
        assert!((p.speed(3.0) - 4.0).abs() < 1e-12);
        assert!((p.accel(1.5) - 1.0).abs() < 1e-12 && (p.accel(2.5) - 0.5).abs() < 1e-12);
        assert!((p.jerk(0.5) - 1.0).abs() < 1e-12 && (p.jerk(2.5) + 1.0).abs() < 1e-12);
        assert!((p.shifted(-2.0).speed(0.5) - 0.125).abs() < 1e-12);
    }

    #[test]
    fn the_leader_follows_a_recorded_speed() {
        let drive = LeaderDrive::Recorded {
            profile: std::sync::Arc::new(profile()),
            start_s: 0.5,
        };
        let p = profile();
        let x0 = State::new(0.0, p.speed(0.5), p.accel(0.5));
        let x = advance_recorded(&p, 0.5, 0.5, &x0, 0.0, 1e-3, 2000);
        // Integrating u_0 across the samples instead leaves an error of the order h * jump.
        let f = |t: f64, x: &State| leader_derivative(0.5, x, drive.input(0.5, t));
        let across = integrate(f, 0.0, &x0, 1e-3, 2000);
        assert!((across[1] - x[1]).abs() < 1e-3);
        assert!((x[1] - p.speed(2.5)).abs() < 1e-9, "v = {}", x[1]);
        assert!((x[2] - p.accel(2.5)).abs() < 1e-9, "a = {}", x[2]);
    }
}
