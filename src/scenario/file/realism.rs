//! The realism tables as written: `[actuator]`, `[sensors.<channel>]`, `[radio]` and
//! `[[faults]]`. Absent tables mean the paper's assumptions: an unbounded, instant actuator,
//! exact sensors, an ideal radio and controllers that never fail.

use serde::{Deserialize, Serialize};

/// `[actuator]`: every follower's force limits, rate limit and input delay.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSection {
    pub max_traction_n: Option<f64>,
    pub max_traction_accel_mps2: Option<f64>,
    pub max_braking_n: Option<f64>,
    pub max_braking_accel_mps2: Option<f64>,
    pub tyre_friction: Option<f64>,
    pub rate_limit_n_per_s: Option<f64>,
    #[serde(default)]
    pub input_delay_s: f64,
}

/// One sensor channel's table, its figures in the channel's unit (`$unit`).
macro_rules! channel_section {
    ($name:ident, $noise:ident, $bias:ident, $quantum:ident) => {
        #[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize, Serialize)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            #[serde(default)]
            pub $noise: f64,
            #[serde(default)]
            pub $bias: f64,
            #[serde(default)]
            pub $quantum: f64,
            #[serde(default)]
            pub delay_s: f64,
            #[serde(default)]
            pub dropout_probability: f64,
            /// A new sample every this long, held between samples [default: every control period].
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub sample_period_s: Option<f64>,
        }

        impl $name {
            pub(crate) fn figures(&self) -> [(&'static str, f64); 5] {
                [
                    (stringify!($noise), self.$noise),
                    (stringify!($bias), self.$bias),
                    (stringify!($quantum), self.$quantum),
                    ("delay_s", self.delay_s),
                    ("dropout_probability", self.dropout_probability),
                ]
            }
        }
    };
}

channel_section!(GapSensor, noise_std_m, bias_m, quantum_m);
channel_section!(SpeedSensor, noise_std_mps, bias_mps, quantum_mps);
channel_section!(AccelSensor, noise_std_mps2, bias_mps2, quantum_mps2);

/// `[sensors]`: one table per channel; an absent channel is exact.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SensorsSection {
    #[serde(default)]
    pub gap: GapSensor,
    #[serde(default)]
    pub preceding_speed: SpeedSensor,
    #[serde(default)]
    pub speed: SpeedSensor,
    #[serde(default)]
    pub accel: AccelSensor,
}

/// `[radio.loss]`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, tag = "model", rename_all = "snake_case")]
pub enum LossSection {
    None,
    Bernoulli {
        probability: f64,
    },
    GilbertElliott {
        good_to_bad: f64,
        bad_to_good: f64,
        #[serde(default)]
        loss_in_good: f64,
        #[serde(default = "one")]
        loss_in_bad: f64,
    },
}

fn one() -> f64 {
    1.0
}

/// `[radio.delay]`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, tag = "model", rename_all = "snake_case")]
pub enum DelaySection {
    Constant { delay_s: f64 },
    Uniform { min_s: f64, max_s: f64 },
}

/// `[radio]`: the V2V channel of every link.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RadioSection {
    /// Plexe's default is 0.1 s.
    pub beacon_period_s: f64,
    #[serde(default = "no_loss")]
    pub loss: LossSection,
    #[serde(default = "no_delay")]
    pub delay: DelaySection,
    #[serde(default)]
    pub blackouts_s: Vec<[f64; 2]>,
}

fn no_loss() -> LossSection {
    LossSection::None
}

fn no_delay() -> DelaySection {
    DelaySection::Constant { delay_s: 0.0 }
}

/// What a vehicle does while its controller is down.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FallbackName {
    HoldForce,
    Coast,
    Brake,
}

/// One `[[faults]]` entry: follower `follower`'s controller crashes at `crash_s`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSection {
    pub follower: usize,
    pub crash_s: f64,
    /// When it restarts with its state reset; never when absent.
    pub restart_s: Option<f64>,
    pub fallback: FallbackName,
    /// The deceleration of `fallback = "brake"`, m/s^2.
    pub brake_decel_mps2: Option<f64>,
}

/// Which filter hands the law its inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    Kalman,
    LowPass,
}

/// `[estimator]`: a filter on board every follower between its sensors and its law.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorSection {
    pub kind: EstimatorKind,
    /// `low_pass`: the first-order filter's time constant, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_constant_s: Option<f64>,
    /// `kalman`: the predecessor's jerk bound, m/s^3 [default: 2.5, ISO 15622's ACC limit].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preceding_jerk_mps3: Option<f64>,
    /// `kalman`: the own car's jerk the nominal model does not explain, m/s^3 [default: the
    /// `[vehicles.disturbance]` bound, largest decay plus sine amplitude].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub own_jerk_mps3: Option<f64>,
}
