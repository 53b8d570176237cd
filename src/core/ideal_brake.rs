//! The physics floor of a collision: a follower's true plant (eq. Model) that brakes as hard as
//! its actuator lets it from the run's start, against the real predecessor. If even it meets
//! the predecessor by the time the real follower does, no law could have avoided the collision.

use super::plant::{FollowerParams, State};

/// One follower's ideal-brake shadow.
#[derive(Clone, Copy, Debug)]
pub struct IdealBrake {
    params: FollowerParams,
    state: State,
    /// A braked car at a standstill stays there (eq. Model alone would drive it backwards).
    stopped: bool,
    /// Its gap to the predecessor has been negative at some sample.
    collided: bool,
}

impl IdealBrake {
    /// The shadow of a follower of true parameters `params` from its initial state.
    pub fn new(params: FollowerParams, initial: State) -> Self {
        Self {
            params,
            state: initial,
            stopped: initial[1] <= 0.0,
            collided: false,
        }
    }

    /// Its state now: position m, speed m/s, acceleration m/s^2.
    pub fn state(&self) -> State {
        self.state
    }

    /// Samples the gap to a predecessor whose rear is at `predecessor_rear_m`; returns whether the
    /// shadow has met its predecessor at this or any earlier sample.
    pub fn observe(&mut self, predecessor_rear_m: f64) -> bool {
        self.collided |= predecessor_rear_m - self.state[0] < 0.0;
        self.collided
    }

    /// Whether it has met its predecessor at any sample so far.
    pub fn collided(&self) -> bool {
        self.collided
    }

    /// eq. Model over [t0, t0 + n h] under the held `force_n` (its actuator's full braking, after
    /// the input delay and rate limit); at a standstill it holds v = a = 0.
    pub fn advance(&mut self, force_n: f64, t0: f64, h: f64, n: u32) {
        if self.stopped {
            return;
        }
        self.state = self.params.integrate(&self.state, force_n, t0, h, n);
        if self.state[1] <= 0.0 {
            self.state[1] = 0.0;
            self.state[2] = 0.0;
            self.stopped = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Disturbance, RoadLoad};

    fn car() -> FollowerParams {
        FollowerParams {
            m: 1500.0,
            c: 0.3,
            mu: 0.02,
            tau: 0.25,
            sigma: Disturbance::NONE,
            road: RoadLoad::NONE,
        }
    }

    /// Follower at 20 m/s, `gap_m` behind a predecessor at 20 m/s that brakes at 10 m/s^2 from
    /// t = 0 to a standstill; the follower brakes at 8 m/s^2 x its mass after `delay_s`.
    fn meets(gap_m: f64, delay_s: f64) -> bool {
        let (dt, v0, b_pre) = (0.001, 20.0, 10.0);
        let p = car();
        let mut shadow = IdealBrake::new(p, State::new(0.0, v0, 0.0));
        for k in 0..20_000 {
            let t = k as f64 * dt;
            let tp = t.min(v0 / b_pre);
            let rear = gap_m + v0 * tp - 0.5 * b_pre * tp * tp;
            shadow.observe(rear);
            let force = if t < delay_s { 0.0 } else { -8.0 * p.m };
            shadow.advance(force, t, dt / 10.0, 10);
        }
        shadow.collided()
    }

    #[test]
    fn an_eight_metre_per_s2_car_cannot_avoid_a_ten_metre_per_s2_stop_from_a_short_gap() {
        assert!(meets(2.0, 0.05));
    }

    #[test]
    fn from_a_large_gap_the_ideal_brake_avoids_it() {
        // Stops: predecessor in 20 m, follower in about 25 m plus its lag: 40 m is ample.
        assert!(!meets(40.0, 0.05));
    }

    #[test]
    fn the_input_delay_counts_against_the_brake() {
        // 12 m avoids it at once but not after a second of delay at 20 m/s.
        assert!(!meets(12.0, 0.0));
        assert!(meets(12.0, 1.0));
    }

    #[test]
    fn a_braked_car_stays_at_its_standstill() {
        let p = car();
        let mut shadow = IdealBrake::new(p, State::new(0.0, 1.0, 0.0));
        for k in 0..5000 {
            shadow.advance(-8.0 * p.m, k as f64 * 0.001, 0.001, 1);
        }
        let x = shadow.state();
        assert_eq!((x[1], x[2]), (0.0, 0.0));
        assert!(x[0] > 0.0 && x[0] < 1.0, "{x}");
    }
}
