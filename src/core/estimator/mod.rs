//! On-board filters between a follower's sensors and its law: a Kalman filter over the nominal
//! vehicle model (`kalman`) and a first-order low-pass baseline (`low_pass`). Pure: no I/O, no
//! clock.

pub mod kalman;
pub mod low_pass;

/// A sensor channel, in the order of `Measurement`'s readings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    Gap = 0,
    PrecedingSpeed = 1,
    Speed = 2,
    Accel = 3,
}

impl Channel {
    pub const ALL: [Channel; 4] = [
        Channel::Gap,
        Channel::PrecedingSpeed,
        Channel::Speed,
        Channel::Accel,
    ];
}

/// The variance of a reading with Gaussian noise of `noise_std` rounded to multiples of
/// `quantum`: noise_std^2 + quantum^2/12 (uniform rounding error).
pub fn reading_variance(noise_std: f64, quantum: f64) -> f64 {
    noise_std * noise_std + quantum * quantum / 12.0
}
