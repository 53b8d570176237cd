//! The safety supervisor under any law: a ceiling on the follower's acceleration from a
//! stopping-distance barrier on the gap. Pure: no I/O, no clock.
//!
//! The safe set is the one of responsibility-sensitive safety (S. Shalev-Shwartz, S. Shammah,
//! A. Shashua, "On a formal model of safe and scalable self-driving cars", arXiv:1708.06374,
//! 2017, Def. 1): the follower keeps the acceleration it is commanded for its reaction time
//! `reaction_s` (input delay, lag and sensing), then brakes at `braking_mps2`, and still stops
//! `standstill_gap_m` behind a predecessor that brakes at `predecessor_braking_mps2` from now:
//!
//!   B(a) = gap - standstill_gap - D(v, a) + v_p^2 / (2 b_p) >= 0,
//!   D(v, a) = distance over the reaction time at a (to a standstill at most) + w^2 / (2 b),
//!   w = max(v + a reaction, 0).
//!
//! D grows with a, so the safe commands are a <= a_max, the largest a with B(a) = 0: the one-input
//! quadratic program of a control barrier function (A. D. Ames, J. W. Grizzle, P. Tabuada,
//! "Control barrier function based quadratic programs with application to adaptive cruise
//! control", CDC 2014), min (a - a_law)^2 subject to B(a) >= 0, whose solution is
//! min(a_law, a_max). Where no a >= -b keeps B >= 0, the ceiling is full braking, -b.
//!
//! The braking b is what the car can count on now: `braking_mps2` less its deficit, the
//! acceleration the car shows beyond its nominal model's response to the commands that act
//! (mass, road and the disturbance sigma; at most b - `MIN_BRAKING_MPS2`), low-passed over
//! `DEFICIT_TIME_CONSTANT_S` from a prior (by default the worst the car's design box allows). The ceiling on the command is the one on the car's acceleration
//! less that deficit: the car adds it to whatever it is told.

use super::delay_line::DelayLine;

/// The least braking the supervisor counts on, however large the deficit, m/s^2.
pub const MIN_BRAKING_MPS2: f64 = 0.5;
/// The time constant of the braking deficit's low-pass, s.
pub const DEFICIT_TIME_CONSTANT_S: f64 = 0.05;

/// The supervisor's assumptions about the car and the vehicle ahead.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupervisorParams {
    /// The braking the follower can count on, m/s^2 (> 0).
    pub braking_mps2: f64,
    /// The hardest braking assumed of the vehicle ahead, m/s^2 (> 0).
    pub predecessor_braking_mps2: f64,
    /// From a command to its full effect, s (> 0): input delay, inertial lag and sensing.
    pub reaction_s: f64,
    /// The gap left at a standstill, m (>= 0).
    pub standstill_gap_m: f64,
    /// The nominal force-to-acceleration lag of the car, s (> 0).
    pub lag_s: f64,
    /// The actuator's input delay the car knows of, control periods.
    pub delay_periods: usize,
    /// The deficit assumed before the car has shown its own, m/s^2 (>= 0).
    pub deficit_prior_mps2: f64,
}

impl SupervisorParams {
    /// The largest safe acceleration, m/s^2, for own speed `speed_mps`, the predecessor's
    /// `preceding_speed_mps` and bumper-to-bumper `gap_m`, braking at `b` m/s^2; -b where none is safe.
    pub fn ceiling_mps2(
        &self,
        speed_mps: f64,
        preceding_speed_mps: f64,
        gap_m: f64,
        b: f64,
    ) -> f64 {
        let tau = self.reaction_s;
        let v = speed_mps.max(0.0);
        let vp = preceding_speed_mps.max(0.0);
        // The distance the follower may cover before its standstill: B(a) = 0 <=> D(v, a) = room.
        let room = gap_m - self.standstill_gap_m + vp * vp / (2.0 * self.predecessor_braking_mps2);
        if room <= 0.0 {
            return -b;
        }
        // Still moving after the reaction time (w >= 0): D = tau (v + w) / 2 + w^2 / (2 b) = room.
        let c = tau * v / 2.0 - room;
        let w = b * (-tau / 2.0 + (tau * tau / 4.0 - 2.0 * c / b).sqrt());
        let a = if c <= 0.0 {
            (w - v) / tau
        } else {
            // Stopped within the reaction time: D = v^2 / (2 |a|) = room.
            -v * v / (2.0 * room)
        };
        a.max(-b)
    }
}

/// One follower's supervisor: its assumptions and its estimate of the braking it has.
#[derive(Clone, Debug, PartialEq)]
pub struct Supervisor {
    pub params: SupervisorParams,
    /// Control period, s.
    dt_s: f64,
    /// The nominal accelerations of the commands issued but not acting yet, m/s^2.
    line: DelayLine,
    /// The nominal car's acceleration under the commands that acted; None before the first step.
    model_mps2: Option<f64>,
    /// Acceleration beyond the model, low-passed, m/s^2 (positive: less braking than nominal).
    pub deficit_mps2: f64,
}

impl Supervisor {
    /// A supervisor of `params` stepped every `dt_s`.
    pub fn new(params: SupervisorParams, dt_s: f64) -> Self {
        Self {
            params,
            dt_s,
            line: DelayLine::new(params.delay_periods),
            model_mps2: None,
            deficit_mps2: params.deficit_prior_mps2,
        }
    }

    /// The braking the car can count on now, m/s^2.
    pub fn braking_mps2(&self) -> f64 {
        let b = self.params.braking_mps2;
        (b - self.deficit_mps2.max(0.0)).clamp(MIN_BRAKING_MPS2.min(b), b)
    }

    /// The step-k ceiling on the commanded (nominal) acceleration, m/s^2, at the on-board reading
    /// of own speed and acceleration, the predecessor's speed and the gap: the ceiling on the
    /// car's acceleration, less the deficit it will add. The acceleration updates the deficit.
    /// At a standstill the ceiling is at least 0: eq. Model would drive a braked car backwards.
    pub fn ceiling_mps2(
        &mut self,
        speed_mps: f64,
        accel_mps2: f64,
        preceding_speed_mps: f64,
        gap_m: f64,
    ) -> f64 {
        // A car at rest shows nothing of its braking: eq. Model's braked car would reverse.
        if accel_mps2.is_finite() && speed_mps > 0.0 {
            let model = *self.model_mps2.get_or_insert(accel_mps2);
            let alpha = self.dt_s / (DEFICIT_TIME_CONSTANT_S + self.dt_s);
            let b = self.params.braking_mps2;
            self.deficit_mps2 += alpha * (accel_mps2 - model - self.deficit_mps2);
            self.deficit_mps2 = self.deficit_mps2.clamp(-b, b);
        }
        let b = self.braking_mps2();
        let actual = self
            .params
            .ceiling_mps2(speed_mps, preceding_speed_mps, gap_m, b);
        // The car accelerates by the deficit beyond what it is told; with no safe acceleration
        // it is told all of the nominal braking beyond that, which a heavier car's actuator
        // exceeds; at rest, braking holds it.
        let deficit = self.deficit_mps2.max(0.0);
        let told = if actual <= -b {
            -self.params.braking_mps2 - deficit
        } else {
            actual - deficit
        };
        if speed_mps <= 0.0 {
            told.max(0.0)
        } else {
            told
        }
    }

    /// A braked car comes to a standstill and its brake holds it there; eq. Model would drive it
    /// backwards, through its lag. Once it would stop within its lag, the least acceleration,
    /// m/s^2, that brings it back to rest; None before.
    pub fn standstill_mps2(&self, speed_mps: f64, accel_mps2: f64) -> Option<f64> {
        let lag_s = self.params.lag_s;
        (speed_mps + accel_mps2.min(0.0) * lag_s <= 0.0).then(|| (-speed_mps / lag_s).max(0.0))
    }

    /// The command issued at this step, as a nominal acceleration, m/s^2: the model moves on
    /// under the one that acts (issued d periods ago) through the nominal lag.
    pub fn issued(&mut self, accel_mps2: f64) {
        let acting = self.line.acting(accel_mps2);
        self.line.push(accel_mps2);
        if let Some(a) = self.model_mps2.as_mut() {
            if acting.is_finite() {
                *a += self.dt_s / self.params.lag_s * (acting - *a);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: SupervisorParams = SupervisorParams {
        braking_mps2: 8.0,
        predecessor_braking_mps2: 8.0,
        reaction_s: 0.5,
        standstill_gap_m: 1.0,
        lag_s: 0.3,
        delay_periods: 0,
        deficit_prior_mps2: 0.0,
    };

    /// D(v, a) of the module's comment, m.
    fn stopping_m(p: &SupervisorParams, v: f64, a: f64) -> f64 {
        let tau = p.reaction_s;
        let w = v + a * tau;
        if w >= 0.0 {
            tau * (v + w) / 2.0 + w * w / (2.0 * p.braking_mps2)
        } else {
            v * v / (2.0 * -a)
        }
    }

    fn barrier(p: &SupervisorParams, v: f64, vp: f64, gap: f64, a: f64) -> f64 {
        gap - p.standstill_gap_m - stopping_m(p, v, a)
            + vp * vp / (2.0 * p.predecessor_braking_mps2)
    }

    #[test]
    fn the_ceiling_is_the_barrier_s_root() {
        for (v, vp, gap) in [
            (20.0, 20.0, 12.0),
            (20.0, 15.0, 30.0),
            (10.0, 12.0, 3.0),
            (30.0, 30.0, 40.0),
            (2.0, 0.0, 1.5),
            (13.0, 10.0, 3.5),
        ] {
            let a = P.ceiling_mps2(v, vp, gap, 8.0);
            if a > -P.braking_mps2 {
                let b = barrier(&P, v, vp, gap, a);
                assert!(b.abs() < 1e-9, "B({a}) = {b} at v {v} vp {vp} gap {gap}");
                assert!(barrier(&P, v, vp, gap, a + 1e-3) < 0.0);
            } else {
                assert!(barrier(&P, v, vp, gap, a) <= 1e-9);
            }
        }
    }

    #[test]
    fn equal_cars_at_equal_speeds_need_the_reaction_distance() {
        // v = v_p, b = b_p, a = 0: D - v_p^2/(2 b) = v tau, so B(0) = 0 at gap = 1 + 20 x 0.5.
        assert!(P.ceiling_mps2(20.0, 20.0, 11.0, 8.0).abs() < 1e-9);
        assert!(P.ceiling_mps2(20.0, 20.0, 12.0, 8.0) > 0.0);
        assert!(P.ceiling_mps2(20.0, 20.0, 10.0, 8.0) < 0.0);
    }

    #[test]
    fn no_room_is_full_braking_and_more_gap_more_ceiling() {
        assert_eq!(P.ceiling_mps2(20.0, 0.0, 0.5, 8.0), -8.0);
        let mut last = -8.0;
        for k in 0..400 {
            let a = P.ceiling_mps2(15.0, 12.0, 0.25 * k as f64, 8.0);
            assert!(a >= last, "{a} < {last} at gap {}", 0.25 * k as f64);
            last = a;
        }
        assert!(last > 10.0, "a far predecessor leaves the law alone");
    }

    #[test]
    fn a_car_that_brakes_less_than_it_is_told_counts_on_less() {
        let mut s = Supervisor::new(P, 1e-3);
        // Told -6 m/s^2 and settled there, it shows -2: a deficit of 4 m/s^2 after ~5 time constants.
        s.model_mps2 = Some(-6.0);
        for _ in 0..2000 {
            s.ceiling_mps2(15.0, -2.0, 15.0, 30.0);
            s.issued(-6.0);
        }
        assert!((s.deficit_mps2 - 4.0).abs() < 0.05, "{}", s.deficit_mps2);
        assert!((s.braking_mps2() - 4.0).abs() < 0.05);
        let less = s.ceiling_mps2(15.0, -2.0, 15.0, 30.0);
        let expected = P.ceiling_mps2(15.0, 15.0, 30.0, s.braking_mps2()) - s.deficit_mps2;
        assert!((less - expected).abs() < 1e-9);
        assert!(less < P.ceiling_mps2(15.0, 15.0, 30.0, 8.0) - 3.9);
        // A car that brakes better than told is not credited for it.
        let mut t = Supervisor::new(P, 1e-3);
        t.model_mps2 = Some(-2.0);
        for _ in 0..2000 {
            t.ceiling_mps2(15.0, -6.0, 15.0, 30.0);
            t.issued(-2.0);
        }
        assert_eq!(t.braking_mps2(), 8.0);
    }

    #[test]
    fn a_car_at_rest_behind_room_may_move() {
        assert!(P.ceiling_mps2(0.0, 0.0, 5.0, 8.0) > 0.0);
        assert_eq!(P.ceiling_mps2(0.0, 0.0, 1.0, 8.0), -8.0);
    }
}
