//! Vehicle models: the virtual leader (eq. Model0) and the nonlinear follower (eq. Model),
//! integrated with classical RK4.

use nalgebra::Vector3;

/// Gravitational acceleration g, m/s^2.
pub const G: f64 = 9.81;

/// State x = (p, v, a): position m, speed m/s, acceleration m/s^2.
pub type State = Vector3<f64>;

/// The external disturbance sigma(t) = l1*exp(-l2*t) + l3*sin(l4*t), m/s^3 (Section 5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disturbance {
    pub l1: f64,
    pub l2: f64,
    pub l3: f64,
    pub l4: f64,
}

impl Disturbance {
    /// sigma = 0.
    pub const NONE: Disturbance = Disturbance {
        l1: 0.0,
        l2: 0.0,
        l3: 0.0,
        l4: 0.0,
    };

    /// sigma(t).
    pub fn at(&self, t: f64) -> f64 {
        self.l1 * (-self.l2 * t).exp() + self.l3 * (self.l4 * t).sin()
    }
}

/// A road load in force terms: the road's grade and the wind, constant over the run.
///
/// eq. Model's a-dot is tau F' = u - F of a drive force F = m a + c v^2 + m g mu. A resisting force
/// F_d(v) adds m a = F - c v^2 - m g mu - F_d, so a-dot gains -F_d/(m tau) - F_d'/m: the force
/// disturbance is sigma = -(F_d/(m tau) + F_d'/m). With grade angle theta, F_d = m g (sin theta +
/// mu (cos theta - 1)) (constant); with a head wind w, the air force c v_r |v_r| on v_r = v + w
/// replaces c v^2, and its rate 2 c |v_r| a replaces 2 c v a.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoadLoad {
    /// sin theta of the road's grade angle, uphill positive.
    pub grade_sine: f64,
    /// w, the head wind along the road (tail wind negative), m/s.
    pub head_wind_mps: f64,
}

impl RoadLoad {
    /// A level road in still air.
    pub const NONE: RoadLoad = RoadLoad {
        grade_sine: 0.0,
        head_wind_mps: 0.0,
    };

    /// sin theta of a grade in percent (rise over run, x 100).
    pub fn grade_sine_of_percent(grade_percent: f64) -> f64 {
        let r = grade_percent / 100.0;
        r / (1.0 + r * r).sqrt()
    }

    /// F_d, the resisting force beyond eq. Model's on a car of mass m_kg, drag c and rolling
    /// coefficient mu at speed v_mps, N.
    pub fn force_n(&self, m_kg: f64, c: f64, mu: f64, v_mps: f64) -> f64 {
        let s = self.grade_sine;
        let vr = v_mps + self.head_wind_mps;
        m_kg * G * (s + mu * ((1.0 - s * s).sqrt() - 1.0)) + c * (vr * vr.abs() - v_mps * v_mps)
    }
}

/// The hidden true parameters of one follower (eq. Model).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowerParams {
    /// m_i, kg.
    pub m: f64,
    /// c_i, total air-resistance coefficient, kg/m.
    pub c: f64,
    /// mu_i, rolling-resistance coefficient.
    pub mu: f64,
    /// tau_i, inertial delay, s.
    pub tau: f64,
    /// sigma_i(t).
    pub sigma: Disturbance,
    /// The road load, a force disturbance beside sigma.
    pub road: RoadLoad,
}

impl FollowerParams {
    /// b_i = 1/(m_i tau_i), the true input gain (Section 3).
    pub fn b(&self) -> f64 {
        1.0 / (self.m * self.tau)
    }

    /// The input-free part of eq. Model's a-dot: -a/tau - c v^2/(m tau) - g mu/tau - 2 c v a/m + sigma(t).
    /// The unmodelled dynamics of eq. q_i are then drift + (b - b_hat) u.
    pub fn drift(&self, x: &State, t: f64) -> f64 {
        Coefficients::of(self).drift(x, self.sigma.at(t))
    }

    /// Right-hand side of eq. Model under a held input u.
    pub fn derivative(&self, x: &State, u: f64, t: f64) -> State {
        Coefficients::of(self).derivative(x, u, self.sigma.at(t))
    }

    /// eq. Model over [t0, t0 + n h] under a held u by classical RK4, with the coefficients
    /// computed once, sigma once for the two mid-step stages, which share their time, and the
    /// end of each step's sigma reused as the start of the next.
    pub fn integrate(&self, x: &State, u: f64, t0: f64, h: f64, n: u32) -> State {
        let k = Coefficients::of(self);
        let mut x = *x;
        let (mut t, mut start) = (t0, self.sigma.at(t0));
        for j in 1..=n {
            let end_t = t0 + j as f64 * h;
            let (mid, end) = (self.sigma.at(t + 0.5 * h), self.sigma.at(end_t));
            let k1 = k.derivative(&x, u, start);
            let k2 = k.derivative(&(x + 0.5 * h * k1), u, mid);
            let k3 = k.derivative(&(x + 0.5 * h * k2), u, mid);
            let k4 = k.derivative(&(x + h * k3), u, end);
            x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            (t, start) = (end_t, end);
        }
        x
    }
}

/// The constant coefficients of eq. Model's a-dot, divided out once.
#[derive(Clone, Copy, Debug)]
struct Coefficients {
    /// 1/tau.
    inv_tau: f64,
    /// c/(m tau).
    drag: f64,
    /// g mu/tau.
    rolling: f64,
    /// 2 c/m.
    coupling: f64,
    /// b = 1/(m tau).
    b: f64,
    /// The road load's terms, when there is one.
    road: Option<RoadTerms>,
}

/// The road load's constant coefficients.
#[derive(Clone, Copy, Debug)]
struct RoadTerms {
    /// g (sin theta + mu (cos theta - 1))/tau.
    grade: f64,
    /// w, m/s.
    wind: f64,
}

impl Coefficients {
    fn of(p: &FollowerParams) -> Self {
        Self {
            inv_tau: 1.0 / p.tau,
            drag: p.c / (p.m * p.tau),
            rolling: G * p.mu / p.tau,
            coupling: 2.0 * p.c / p.m,
            b: p.b(),
            road: (p.road != RoadLoad::NONE).then(|| {
                let s = p.road.grade_sine;
                RoadTerms {
                    grade: G * (s + p.mu * ((1.0 - s * s).sqrt() - 1.0)) / p.tau,
                    wind: p.road.head_wind_mps,
                }
            }),
        }
    }

    fn drift(&self, x: &State, sigma: f64) -> f64 {
        let (v, a) = (x[1], x[2]);
        let base =
            -a * self.inv_tau - self.drag * v * v - self.rolling - self.coupling * v * a + sigma;
        match self.road {
            None => base,
            // -F_d/(m tau) - F_d'/m, with the air's force and rate on v + w replacing v's.
            Some(r) => {
                let vr = v + r.wind;
                base - r.grade
                    - self.drag * (vr * vr.abs() - v * v)
                    - self.coupling * (vr.abs() - v) * a
            }
        }
    }

    fn derivative(&self, x: &State, u: f64, sigma: f64) -> State {
        State::new(x[1], x[2], self.drift(x, sigma) + self.b * u)
    }
}

/// Right-hand side of eq. Model0 for the virtual leader with inertial delay tau_0.
pub fn leader_derivative(tau0: f64, x: &State, u0: f64) -> State {
    State::new(x[1], x[2], (u0 - x[2]) / tau0)
}

/// One classical RK4 step of x' = f(t, x) from t over h.
pub fn rk4(f: impl Fn(f64, &State) -> State, t: f64, x: &State, h: f64) -> State {
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &(x + 0.5 * h * k1));
    let k3 = f(t + 0.5 * h, &(x + 0.5 * h * k2));
    let k4 = f(t + h, &(x + h * k3));
    x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
}

/// Integrates x' = f(t, x) over [t0, t0 + n*h] in n RK4 sub-steps.
pub fn integrate(f: impl Fn(f64, &State) -> State, t0: f64, x: &State, h: f64, n: u32) -> State {
    let mut x = *x;
    for j in 0..n {
        x = rk4(&f, t0 + j as f64 * h, &x, h);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> FollowerParams {
        FollowerParams {
            m: 1600.0,
            c: 0.3,
            mu: 0.03,
            tau: 0.25,
            sigma: Disturbance {
                l1: 10.0,
                l2: 0.2,
                l3: 0.7,
                l4: 5.0,
            },
            road: RoadLoad::NONE,
        }
    }

    #[test]
    fn drift_matches_hand_computation() {
        // v = 10, a = 1, t = 0: -4 - 0.3*100/400 - 9.81*0.03/0.25 - 2*0.3*10/1600 + 10
        let p = params();
        let expected = -4.0 - 0.075 - 1.1772 - 0.00375 + 10.0;
        assert!((p.drift(&State::new(0.0, 10.0, 1.0), 0.0) - expected).abs() < 1e-12);
        assert!((p.b() - 1.0 / 400.0).abs() < 1e-15);
    }

    #[test]
    fn the_road_load_is_its_force_over_m_tau_and_its_rate_over_m() {
        // 4 % uphill, 10 m/s head wind, v = 20, a = 1: F_d = m g (s + mu (cos - 1)) + c (30^2 - 20^2),
        // F_d' = 2 c (30 - 20) a; drift drops by F_d/(m tau) + F_d'/m.
        let mut p = params();
        let level = p.drift(&State::new(0.0, 20.0, 1.0), 0.0);
        p.road = RoadLoad {
            grade_sine: RoadLoad::grade_sine_of_percent(4.0),
            head_wind_mps: 10.0,
        };
        let s = 0.04 / (1.0f64 + 0.0016).sqrt();
        let f_d = 1600.0 * G * (s + 0.03 * ((1.0 - s * s).sqrt() - 1.0)) + 0.3 * (900.0 - 400.0);
        assert!((p.road.force_n(1600.0, 0.3, 0.03, 20.0) - f_d).abs() < 1e-9);
        let rate = 2.0 * 0.3 * 10.0 * 1.0;
        let expected = level - f_d / (1600.0 * 0.25) - rate / 1600.0;
        let got = p.drift(&State::new(0.0, 20.0, 1.0), 0.0);
        assert!((got - expected).abs() < 1e-12, "{got} vs {expected}");
        // 627.3 N of grade on 1600 kg, -0.38 N of rolling on the slope, 150 N of extra air.
        assert!((f_d - 776.96).abs() < 0.01, "{f_d}");
    }

    #[test]
    fn a_car_that_holds_its_speed_uphill_pushes_the_grade_force() {
        // At steady v, a-dot = 0 = drift + b u: u = m g sin + c v^2 + m g mu cos.
        let mut p = params();
        p.sigma = Disturbance::NONE;
        p.road = RoadLoad {
            grade_sine: RoadLoad::grade_sine_of_percent(5.0),
            head_wind_mps: 0.0,
        };
        let (v, s) = (25.0, RoadLoad::grade_sine_of_percent(5.0));
        let u = p.m * G * s + p.c * v * v + p.m * G * p.mu * (1.0 - s * s).sqrt();
        let x = State::new(0.0, v, 0.0);
        assert!((p.drift(&x, 0.0) + p.b() * u).abs() < 1e-12);
    }

    #[test]
    fn the_follower_integrator_is_the_generic_rk4() {
        // Equal up to rounding: a step's end time is t0 + j h here, (t0 + (j - 1) h) + h there.
        let p = params();
        let x0 = State::new(3.0, 10.0, 0.5);
        let generic = integrate(|t, x| p.derivative(x, 2500.0, t), 0.3, &x0, 1e-4, 10);
        let fast = p.integrate(&x0, 2500.0, 0.3, 1e-4, 10);
        assert!(
            (fast - generic).norm() <= 1e-12 * generic.norm(),
            "{fast} vs {generic}"
        );
    }

    #[test]
    fn rk4_is_exact_for_a_cubic_position() {
        // Constant jerk 6 from rest: p = t^3, v = 3t^2, a = 6t; RK4 is exact for this polynomial.
        let f = |_t: f64, x: &State| State::new(x[1], x[2], 6.0);
        let x = integrate(f, 0.0, &State::zeros(), 0.1, 10);
        assert!((x - State::new(1.0, 3.0, 6.0)).norm() < 1e-12);
    }

    #[test]
    fn leader_acceleration_relaxes_to_input() {
        // a' = (u0 - a)/tau0: after one tau0 from 0 under u0 = 1, a = 1 - e^-1.
        let x = integrate(
            |_, x| leader_derivative(0.5, x, 1.0),
            0.0,
            &State::zeros(),
            1e-3,
            500,
        );
        assert!((x[2] - (1.0 - (-1.0f64).exp())).abs() < 1e-9);
    }
}
