//! The follower's `[estimator]` between its sensors and its law: the Kalman filter
//! (`core::estimator::kalman`) with its noise figures from the `[sensors]` tables, or the
//! low-pass baseline. The Kalman filter updates a channel only at the steps its sensor delivers a
//! new sample (its sample period and latency), and only predicts over a dropout.

use crate::core::estimator::kalman::{Kalman, KalmanConfig};
use crate::core::estimator::low_pass::LowPass;
use crate::core::estimator::{reading_variance, Channel};
use crate::core::lower_level::NominalVehicle;
use crate::core::Measurement;
use crate::scenario::spec::realism::{ChannelSpec, EstimatorSpec, KalmanSpec, SensorSpec};

/// The variance floor of an exact channel, so that the filter's gain stays finite, unit^2.
const EXACT_VARIANCE_FLOOR: f64 = 1e-12;
/// Power spectral density of the accelerometer bias's random walk: a drift of about 0.1 mg
/// (1e-3 m/s^2) over 100 s, m^2/s^5.
const BIAS_WALK_PSD: f64 = 1e-8;
/// Prior standard deviation of the bias: a MEMS accelerometer's offset after calibration, 5 mg.
const BIAS_PRIOR_STD_MPS2: f64 = 0.049;
/// Prior standard deviation of the predecessor's acceleration before any reading of it, m/s^2.
const PRECEDING_ACCEL_PRIOR_STD_MPS2: f64 = 2.0;

#[derive(Clone, Debug)]
enum Filter {
    LowPass(LowPass),
    /// The configuration, and the filter once every channel has had a sample.
    Kalman(KalmanConfig, Option<Box<Kalman>>),
}

/// One follower's estimator.
#[derive(Clone, Debug)]
pub struct Estimator {
    sensors: SensorSpec,
    fresh: Filter,
    filter: Filter,
}

impl Estimator {
    /// The estimator of `spec` for a follower with `sensors`, believing in `nominal`, whose
    /// commands act `input_delay_steps` control periods of `dt_s` after they were issued.
    pub fn new(
        spec: &EstimatorSpec,
        sensors: &SensorSpec,
        nominal: NominalVehicle,
        dt_s: f64,
        input_delay_steps: usize,
    ) -> Self {
        let filter = match *spec {
            EstimatorSpec::LowPass { time_constant_s } => {
                Filter::LowPass(LowPass::new(time_constant_s, dt_s))
            }
            EstimatorSpec::Kalman(k) => Filter::Kalman(
                kalman_config(&k, sensors, nominal, dt_s, input_delay_steps),
                None,
            ),
        };
        Self {
            sensors: *sensors,
            fresh: filter.clone(),
            filter,
        }
    }

    /// Back to its state before the first step (the controller restarted).
    pub fn reset(&mut self) {
        self.filter = self.fresh.clone();
    }

    /// What the law reads at this step: `sensed` as the sensors delivered it (with its missing
    /// channels), `held` the same with every missing channel held, `issued_n` the force the law
    /// issued at the previous step.
    pub fn filter(
        &mut self,
        sensed: &Measurement,
        held: &Measurement,
        issued_n: f64,
    ) -> Measurement {
        let readings = [
            held.gap_m,
            held.preceding_speed_mps,
            held.speed_mps,
            held.accel_mps2,
        ];
        let [gap_m, preceding_speed_mps, speed_mps, accel_mps2] = match &mut self.filter {
            Filter::LowPass(f) => f.step(readings),
            Filter::Kalman(cfg, filter) => match filter {
                None => filter
                    .insert(Box::new(Kalman::new(*cfg, readings)))
                    .estimate(),
                Some(k) => {
                    k.predict(issued_n);
                    let m = &sensed.missing;
                    let missing = [m.gap, m.preceding_speed, m.speed, m.accel];
                    for c in Channel::ALL {
                        let spec = channel(&self.sensors, c);
                        if !missing[c as usize] && spec.delivers_at(sensed.seq) {
                            k.update(c, readings[c as usize], spec.delay_steps);
                        }
                    }
                    k.estimate()
                }
            },
        };
        Measurement {
            gap_m,
            preceding_speed_mps,
            speed_mps,
            accel_mps2,
            ..*held
        }
    }
}

fn channel(s: &SensorSpec, c: Channel) -> &ChannelSpec {
    match c {
        Channel::Gap => &s.gap,
        Channel::PrecedingSpeed => &s.preceding_speed,
        Channel::Speed => &s.speed,
        Channel::Accel => &s.accel,
    }
}

/// The filter's figures: each reading's variance from its channel's noise and quantum; the
/// jerks as white noise whose spectral density is jerk^2 times the sample period of the
/// channels that see it (the radar's for the predecessor, the slower of wheel speed and
/// accelerometer for the own car), so that the acceleration may change by the jerk bound times
/// one sample period between samples (Bar-Shalom's guideline for the process noise).
fn kalman_config(
    k: &KalmanSpec,
    s: &SensorSpec,
    nominal: NominalVehicle,
    dt_s: f64,
    input_delay_steps: usize,
) -> KalmanConfig {
    let var = |c: Channel| {
        let ch = channel(s, c);
        reading_variance(ch.noise_std, ch.quantum).max(EXACT_VARIANCE_FLOOR)
    };
    let period_s = |a: Channel, b: Channel| {
        channel(s, a)
            .sample_period_steps
            .max(channel(s, b).sample_period_steps) as f64
            * dt_s
    };
    let radar_s = period_s(Channel::Gap, Channel::PrecedingSpeed);
    let own_s = period_s(Channel::Speed, Channel::Accel);
    KalmanConfig {
        dt_s,
        tau_s: k.nominal_tau_s,
        nominal,
        input_delay_steps,
        measurement_var: Channel::ALL.map(var),
        preceding_jerk_psd: k.preceding_jerk_mps3.powi(2) * radar_s,
        own_jerk_psd: k.own_jerk_mps3.powi(2) * own_s,
        bias_walk_psd: BIAS_WALK_PSD,
        preceding_accel_prior_var: PRECEDING_ACCEL_PRIOR_STD_MPS2.powi(2),
        bias_prior_var: BIAS_PRIOR_STD_MPS2.powi(2),
        max_lag_steps: Channel::ALL
            .map(|c| channel(s, c).delay_steps)
            .into_iter()
            .max()
            .unwrap_or(0),
    }
}
