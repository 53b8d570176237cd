//! The followers' on-board sensors between the exact measurement and the controller: per channel
//! (gap, preceding speed, own speed, own acceleration) a sample period (the reading is held
//! between samples), a delay (latency), a bias, Gaussian noise, quantisation and dropouts. Each channel of each follower draws from its own seeded stream, in
//! simulated time. Exact sensors (the default) pass every number through untouched.

use std::collections::VecDeque;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::core::{Measurement, Missing};
use crate::scenario::spec::realism::{ChannelSpec, SensorSpec};
use crate::scenario::streams::{stream, Stream};

/// Channel numbers of the seeded streams.
const GAP: u32 = 0;
const PRECEDING_SPEED: u32 = 1;
const SPEED: u32 = 2;
const ACCEL: u32 = 3;

/// One channel of one follower.
#[derive(Clone, Debug)]
struct Channel {
    spec: ChannelSpec,
    rng: ChaCha8Rng,
    /// The last `delay_steps + 1` exact values, oldest first.
    history: VecDeque<f64>,
    /// The last sample's reading (None: dropped or none yet), held until the next sample.
    held: Option<f64>,
}

impl Channel {
    fn new(spec: ChannelSpec, seed: u64, follower: u32, channel: u32) -> Self {
        Self {
            spec,
            rng: stream(seed, Stream::Sensor { follower, channel }),
            history: VecDeque::with_capacity(spec.delay_steps + 1),
            held: None,
        }
    }

    /// The reading at step `seq` for an exact value, or None (no sample). Draws happen every step
    /// whatever the outcome, so one channel's draws never depend on another's, on a dropout or on
    /// the sample period.
    fn read(&mut self, seq: u64, exact: f64) -> Option<f64> {
        let s = self.spec;
        if s.is_exact() {
            return Some(exact);
        }
        if self.history.len() == s.delay_steps + 1 {
            self.history.pop_front();
        }
        self.history.push_back(exact);
        let noise = if s.noise_std > 0.0 {
            let z: f64 = StandardNormal.sample(&mut self.rng);
            s.noise_std * z
        } else {
            0.0
        };
        let dropped = s.dropout_probability > 0.0 && self.rng.random_bool(s.dropout_probability);
        if self.history.len() <= s.delay_steps {
            return None;
        }
        if !s.delivers_at(seq) {
            return self.held;
        }
        if dropped {
            self.held = None;
            return None;
        }
        let mut x = self.history[0];
        if s.bias != 0.0 {
            x += s.bias;
        }
        if s.noise_std > 0.0 {
            x += noise;
        }
        if s.quantum > 0.0 {
            x = (x / s.quantum).round() * s.quantum;
        }
        self.held = Some(x);
        Some(x)
    }
}

/// The four channels of one follower.
#[derive(Clone, Debug)]
struct FollowerSensors([Channel; 4]);

/// Every follower's sensors.
#[derive(Clone, Debug)]
pub struct Sensors {
    followers: Vec<FollowerSensors>,
    exact: bool,
}

impl Sensors {
    /// `followers` followers' sensors under `spec`, seeded by the scenario's seed.
    pub fn new(spec: &SensorSpec, followers: usize, seed: u64) -> Self {
        let followers = (1..=followers as u32)
            .map(|i| {
                FollowerSensors([
                    Channel::new(spec.gap, seed, i, GAP),
                    Channel::new(spec.preceding_speed, seed, i, PRECEDING_SPEED),
                    Channel::new(spec.speed, seed, i, SPEED),
                    Channel::new(spec.accel, seed, i, ACCEL),
                ])
            })
            .collect();
        Self {
            followers,
            exact: *spec == SensorSpec::EXACT,
        }
    }

    /// What the controllers receive for the exact measurements (follower i at index i - 1).
    pub fn read(&mut self, exact: &[Measurement], out: &mut Vec<Measurement>) {
        out.clear();
        if self.exact {
            out.extend_from_slice(exact);
            return;
        }
        for (m, FollowerSensors([gap, pre, speed, accel])) in exact.iter().zip(&mut self.followers)
        {
            let mut missing = Missing::NONE;
            let read = |c: &mut Channel, x: f64, flag: &mut bool| {
                c.read(m.seq, x).unwrap_or_else(|| {
                    *flag = true;
                    0.0
                })
            };
            let gap_m = read(gap, m.gap_m, &mut missing.gap);
            let preceding_speed_mps =
                read(pre, m.preceding_speed_mps, &mut missing.preceding_speed);
            let speed_mps = read(speed, m.speed_mps, &mut missing.speed);
            let accel_mps2 = read(accel, m.accel_mps2, &mut missing.accel);
            out.push(Measurement {
                gap_m,
                preceding_speed_mps,
                speed_mps,
                accel_mps2,
                missing,
                ..*m
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(seq: u64, gap_m: f64) -> Measurement {
        Measurement {
            seq,
            time_s: seq as f64 * 0.1,
            speed_mps: 10.0,
            accel_mps2: 0.25,
            preceding_speed_mps: 10.5,
            gap_m,
            missing: Missing::NONE,
        }
    }

    fn run(spec: &SensorSpec, steps: u64) -> Vec<Measurement> {
        let mut s = Sensors::new(spec, 1, 7);
        let mut out = Vec::new();
        let mut all = Vec::new();
        for k in 0..steps {
            s.read(&[m(k, k as f64)], &mut out);
            all.push(out[0]);
        }
        all
    }

    #[test]
    fn exact_sensors_pass_every_bit_through() {
        assert_eq!(
            run(&SensorSpec::EXACT, 5),
            (0..5).map(|k| m(k, k as f64)).collect::<Vec<_>>()
        );
    }

    #[test]
    fn delay_bias_and_quantisation() {
        let spec = SensorSpec {
            gap: ChannelSpec {
                bias: 0.3,
                quantum: 0.5,
                delay_steps: 2,
                ..ChannelSpec::EXACT
            },
            ..SensorSpec::EXACT
        };
        let out = run(&spec, 5);
        assert!(out[0].missing.gap && out[1].missing.gap);
        // Step 4 reads step 2's gap, 2.0 + 0.3, rounded to 2.5; other channels exact.
        assert_eq!(out[4].gap_m, 2.5);
        assert_eq!(out[4].speed_mps, 10.0);
        assert!(!out[4].missing.gap);
    }

    #[test]
    fn noise_on_one_channel_leaves_the_others_draws_alone() {
        let drop = |p| ChannelSpec {
            dropout_probability: p,
            ..ChannelSpec::EXACT
        };
        let only_accel = SensorSpec {
            accel: drop(0.5),
            ..SensorSpec::EXACT
        };
        let both = SensorSpec {
            gap: ChannelSpec {
                noise_std: 1.0,
                ..drop(0.2)
            },
            ..only_accel
        };
        let missing_accel = |spec| {
            run(spec, 200)
                .iter()
                .map(|m| m.missing.accel)
                .collect::<Vec<_>>()
        };
        let a = missing_accel(&only_accel);
        assert_eq!(a, missing_accel(&both));
        let dropped = a.iter().filter(|x| **x).count();
        assert!(
            (60..140).contains(&dropped),
            "{dropped} of 200 dropped at p = 0.5"
        );
    }

    #[test]
    fn a_sample_is_held_until_the_next_and_arrives_after_its_latency() {
        // A sample every 4 steps, 2 steps late: step k reads the gap of step 4 floor((k - 2)/4).
        let spec = SensorSpec {
            gap: ChannelSpec {
                sample_period_steps: 4,
                delay_steps: 2,
                ..ChannelSpec::EXACT
            },
            ..SensorSpec::EXACT
        };
        let out = run(&spec, 12);
        assert!(out[0].missing.gap && out[1].missing.gap);
        let gaps: Vec<f64> = out[2..].iter().map(|m| m.gap_m).collect();
        assert_eq!(gaps, [0.0, 0.0, 0.0, 0.0, 4.0, 4.0, 4.0, 4.0, 8.0, 8.0]);
        assert!(out[2..].iter().all(|m| !m.missing.gap));
        assert_eq!(out[7].speed_mps, 10.0);
    }

    #[test]
    fn noise_is_held_with_its_sample_and_a_dropped_sample_stays_missing() {
        let noisy = |period| SensorSpec {
            speed: ChannelSpec {
                noise_std: 0.5,
                dropout_probability: 0.3,
                sample_period_steps: period,
                ..ChannelSpec::EXACT
            },
            ..SensorSpec::EXACT
        };
        let every = run(&noisy(1), 400);
        let slow = run(&noisy(10), 400);
        for (k, m) in slow.iter().enumerate() {
            let sample = &every[k - k % 10];
            // The same draws: the reading of the sample's step, held (missing if it was dropped).
            assert_eq!(m.missing.speed, sample.missing.speed, "step {k}");
            if !m.missing.speed {
                assert_eq!(m.speed_mps, sample.speed_mps, "step {k}");
            }
        }
        let dropped = slow.iter().step_by(10).filter(|m| m.missing.speed).count();
        assert!(
            (3..20).contains(&dropped),
            "{dropped} of 40 samples dropped at p = 0.3"
        );
    }
}
