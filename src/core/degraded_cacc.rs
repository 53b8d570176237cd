//! Degraded CACC after Ploeg, Semsar-Kazerooni, Lijster, van de Wouw and Nijmeijer, "Graceful
//! degradation of cooperative adaptive cruise control", IEEE T-ITS 16(1), 2015.
//!
//! Ploeg's CACC (see `ploeg.rs`) feeds forward the predecessor's desired acceleration u_{i-1}
//! from V2V (or its measured one, with `v2v_accel = "measured"`). When the predecessor's
//! broadcast held is older than a timeout, or none is held, the law falls back to dCACC: u_{i-1}
//! is replaced by an estimate of the predecessor's actual acceleration from radar, a first-order
//! low-pass filtered difference of the radar's preceding speed (the paper uses a Kalman filter on
//! the same signal), whatever `v2v_accel` says. The estimator runs in both modes so it is settled
//! when V2V drops; the law returns to CACC as soon as a fresh broadcast is held.
//! A missing sensor sample is held (`sample_hold.rs`). Pure: no I/O, no clock.

use super::message::{Inbox, Measurement, Mode, V2vAccel};
use super::ploeg::{Ploeg, PloegParams};

/// Gains of the degraded CACC.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DegradedCaccParams {
    pub ploeg: PloegParams,
    /// A broadcast older than this many control periods is stale: the law degrades.
    pub v2v_timeout_steps: u64,
    /// Time constant of the low-pass filter on the radar's speed difference, s.
    pub estimator_time_constant_s: f64,
}

/// The predecessor's acceleration from successive radar speeds, low-pass filtered.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct RadarAccel {
    previous_speed_mps: Option<f64>,
    estimate_mps2: f64,
}

impl RadarAccel {
    fn update(&mut self, preceding_speed_mps: f64, dt_s: f64, time_constant_s: f64) -> f64 {
        if let Some(prev) = self.previous_speed_mps {
            let raw = (preceding_speed_mps - prev) / dt_s;
            let alpha = dt_s / (time_constant_s + dt_s);
            self.estimate_mps2 += alpha * (raw - self.estimate_mps2);
        }
        self.previous_speed_mps = Some(preceding_speed_mps);
        self.estimate_mps2
    }
}

/// One follower's degraded CACC: Ploeg's integrator, the radar estimator and the mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DegradedCacc {
    pub params: DegradedCaccParams,
    pub ploeg: Ploeg,
    radar: RadarAccel,
    pub mode: Mode,
}

impl DegradedCacc {
    /// A controller with u_i = 0, degraded until its first fresh broadcast.
    pub fn new(params: DegradedCaccParams) -> Self {
        Self {
            ploeg: Ploeg::new(params.ploeg),
            params,
            radar: RadarAccel::default(),
            mode: Mode::Degraded,
        }
    }

    /// The mode the inbox allows at step `seq`: CACC while the predecessor's broadcast is fresh.
    pub fn mode_for(&self, seq: u64, inbox: &Inbox) -> Mode {
        let fresh = inbox
            .predecessor
            .is_some_and(|p| seq.saturating_sub(p.seq) <= self.params.v2v_timeout_steps);
        if fresh {
            Mode::Cacc
        } else {
            Mode::Degraded
        }
    }

    /// One control period: the desired acceleration, m/s^2. In CACC mode the feed-forward is the
    /// broadcast acceleration `which`; degraded, it is the radar estimate (a measured one) either way.
    pub fn desired_accel_mps2(
        &mut self,
        m: &Measurement,
        inbox: &Inbox,
        dt_s: f64,
        which: V2vAccel,
    ) -> f64 {
        let estimated = self.radar.update(
            m.preceding_speed_mps,
            dt_s,
            self.params.estimator_time_constant_s,
        );
        self.mode = self.mode_for(m.seq, inbox);
        let feedforward = match (self.mode, inbox.predecessor) {
            (Mode::Cacc, Some(p)) => p.accel_for(which),
            _ => estimated,
        };
        self.ploeg.step(
            m.speed_mps,
            m.accel_mps2,
            m.preceding_speed_mps,
            feedforward,
            m.gap_m,
            dt_s,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::message::{Missing, V2v};

    fn law() -> DegradedCacc {
        DegradedCacc::new(DegradedCaccParams {
            ploeg: PloegParams::default(),
            v2v_timeout_steps: 3,
            estimator_time_constant_s: 0.0,
        })
    }

    fn measurement(seq: u64, preceding_speed_mps: f64) -> Measurement {
        Measurement {
            seq,
            time_s: seq as f64 * 0.1,
            speed_mps: 10.0,
            accel_mps2: 0.0,
            preceding_speed_mps,
            gap_m: 7.0,
            missing: Missing::NONE,
        }
    }

    fn broadcast(seq: u64, desired_accel_mps2: f64) -> V2v {
        V2v {
            vehicle: 1,
            seq,
            speed_mps: 10.0,
            accel_mps2: 0.0,
            desired_accel_mps2,
        }
    }

    #[test]
    fn fresh_v2v_is_cacc_stale_is_degraded_and_it_comes_back() {
        let l = law();
        let held = |seq| Inbox {
            predecessor: Some(broadcast(seq, 1.0)),
            leader: None,
        };
        assert_eq!(l.mode_for(10, &Inbox::default()), Mode::Degraded);
        assert_eq!(l.mode_for(10, &held(7)), Mode::Cacc);
        assert_eq!(l.mode_for(10, &held(6)), Mode::Degraded);
        assert_eq!(l.mode_for(11, &held(10)), Mode::Cacc);
    }

    #[test]
    fn measured_feeds_forward_the_broadcast_acceleration_not_the_command() {
        let fresh = Inbox {
            predecessor: Some(V2v {
                accel_mps2: 0.3,
                ..broadcast(0, 2.0)
            }),
            leader: None,
        };
        let (mut desired, mut measured) = (law(), law());
        let m = measurement(1, 10.0);
        desired.desired_accel_mps2(&m, &fresh, 0.1, V2vAccel::Desired);
        measured.desired_accel_mps2(&m, &fresh, 0.1, V2vAccel::Measured);
        let by_hand = |up| Ploeg::new(PloegParams::default()).step(10.0, 0.0, 10.0, up, 7.0, 0.1);
        assert_eq!(desired.ploeg.desired_accel_mps2, by_hand(2.0));
        assert_eq!(measured.ploeg.desired_accel_mps2, by_hand(0.3));
    }

    #[test]
    fn degraded_feeds_forward_the_radar_estimate_of_the_predecessor() {
        // Radar speeds 10.0 then 10.2 over 0.1 s: 2 m/s^2 unfiltered (time constant 0).
        let (mut cacc, mut degraded) = (law(), law());
        let fresh = Inbox {
            predecessor: Some(broadcast(0, 2.0)),
            leader: None,
        };
        for (seq, vp) in [(0, 10.0), (1, 10.2)] {
            cacc.desired_accel_mps2(&measurement(seq, vp), &fresh, 0.1, V2vAccel::Desired);
            degraded.desired_accel_mps2(
                &measurement(seq, vp),
                &Inbox::default(),
                0.1,
                V2vAccel::Desired,
            );
        }
        assert_eq!(cacc.mode, Mode::Cacc);
        assert_eq!(degraded.mode, Mode::Degraded);
        // Same u_{i-1} = 2 m/s^2 at step 1; at step 0 the estimate was still 0 (one sample).
        let mut by_hand = Ploeg::new(PloegParams::default());
        by_hand.step(10.0, 0.0, 10.0, 0.0, 7.0, 0.1);
        let expected = by_hand.step(10.0, 0.0, 10.2, 2.0, 7.0, 0.1);
        assert!((degraded.ploeg.desired_accel_mps2 - expected).abs() < 1e-12);
    }
}
