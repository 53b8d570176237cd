//! The validated realism of a scenario, as plain descriptions: the actuators, the sensors, the
//! radio and the controllers' faults. The world (`world::actuator`, `world::sensors`) and the
//! on-board stack (`onboard::radio`, `onboard::fault`) build their running parts from these.

/// The validated realism of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Realism {
    pub actuator: Option<ActuatorSpec>,
    pub sensors: SensorSpec,
    pub radio: Option<RadioSpec>,
    /// Follower i's fault windows at index i - 1, in time order.
    pub faults: Vec<Vec<FaultWindow>>,
    /// The on-board filter between the sensors and the law; None: the law reads the sensors.
    pub estimator: Option<EstimatorSpec>,
    /// The safety supervisor between the law and the car; None: the law's command acts.
    pub supervisor: Option<crate::core::supervisor::SupervisorParams>,
}

impl Realism {
    /// True when the scenario keeps every one of the paper's assumptions.
    pub fn is_ideal(&self) -> bool {
        self.actuator.is_none()
            && self.sensors == SensorSpec::EXACT
            && self.radio.is_none()
            && self.faults.iter().all(Vec::is_empty)
            && self.estimator.is_none()
            && self.supervisor.is_none()
    }
}

/// A force bound: in N, or as an acceleration times the vehicle's true mass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ForceBound {
    Unlimited,
    Newtons(f64),
    AccelMps2(f64),
}

/// Every follower's actuator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorSpec {
    pub max_traction: ForceBound,
    pub max_braking: ForceBound,
    /// Tyre-road friction coefficient: |force| <= friction m g.
    pub tyre_friction: Option<f64>,
    pub rate_limit_n_per_s: Option<f64>,
    /// A command acts on the plant this many control periods after it was issued.
    pub delay_steps: usize,
}

/// One channel's imperfections, in the channel's unit (m, m/s or m/s^2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelSpec {
    pub noise_std: f64,
    pub bias: f64,
    /// Resolution: the reading is rounded to a multiple of it (0: none).
    pub quantum: f64,
    /// The reading is the value of this many control periods ago.
    pub delay_steps: usize,
    pub dropout_probability: f64,
    /// A new sample is taken every this many control periods and held in between.
    pub sample_period_steps: u64,
}

impl ChannelSpec {
    /// A perfect sensor.
    pub const EXACT: ChannelSpec = ChannelSpec {
        noise_std: 0.0,
        bias: 0.0,
        quantum: 0.0,
        delay_steps: 0,
        dropout_probability: 0.0,
        sample_period_steps: 1,
    };

    /// True for a perfect sensor.
    pub fn is_exact(&self) -> bool {
        *self == Self::EXACT
    }

    /// Whether a sample arrives at step `seq`: one is taken every `sample_period_steps` from
    /// step 0 and arrives `delay_steps` later.
    pub fn delivers_at(&self, seq: u64) -> bool {
        let d = self.delay_steps as u64;
        seq >= d && (seq - d).is_multiple_of(self.sample_period_steps)
    }
}

/// Every follower's sensors, the same specification for each.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorSpec {
    pub gap: ChannelSpec,
    pub preceding_speed: ChannelSpec,
    pub speed: ChannelSpec,
    pub accel: ChannelSpec,
}

impl SensorSpec {
    /// Perfect sensors.
    pub const EXACT: SensorSpec = SensorSpec {
        gap: ChannelSpec::EXACT,
        preceding_speed: ChannelSpec::EXACT,
        speed: ChannelSpec::EXACT,
        accel: ChannelSpec::EXACT,
    };
}

/// How beacons are lost on a link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Loss {
    None,
    /// Each beacon is lost with this probability.
    Bernoulli {
        probability: f64,
    },
    /// A two-state burst channel; the state moves once per beacon, before the beacon's loss draw.
    GilbertElliott {
        good_to_bad: f64,
        bad_to_good: f64,
        loss_in_good: f64,
        loss_in_bad: f64,
    },
}

/// How long a beacon takes, s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Delay {
    Constant { delay_s: f64 },
    Uniform { min_s: f64, max_s: f64 },
}

/// The platoon's radio.
#[derive(Clone, Debug, PartialEq)]
pub struct RadioSpec {
    /// A vehicle beacons at steps that are multiples of this.
    pub beacon_period_steps: u64,
    pub loss: Loss,
    pub delay: Delay,
    /// Steps [from, until) in which every beacon sent is lost.
    pub blackouts_steps: Vec<[u64; 2]>,
    pub control_period_s: f64,
}

/// What the vehicle does while its controller is down.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fallback {
    /// Keep the last force the controller commanded.
    HoldForce,
    /// No traction force.
    Coast,
    /// Brake at this deceleration, through the nominal vehicle, m/s^2.
    Brake { decel_mps2: f64 },
}

/// The controller is down from step `from_step` until `until_step` (never back when None).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultWindow {
    pub from_step: u64,
    pub until_step: Option<u64>,
    pub fallback: Fallback,
}

/// The on-board filter every follower runs between its sensors and its law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EstimatorSpec {
    /// Each channel through a first-order low-pass of this time constant, s.
    LowPass { time_constant_s: f64 },
    /// A Kalman filter over the nominal vehicle model (`core::estimator`).
    Kalman(KalmanSpec),
}

/// The Kalman filter's physical assumptions; its measurement noise comes from `SensorSpec`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KalmanSpec {
    /// The predecessor's jerk bound, m/s^3.
    pub preceding_jerk_mps3: f64,
    /// The own car's jerk the nominal model does not explain, m/s^3.
    pub own_jerk_mps3: f64,
    /// The nominal inertial delay of the force-to-acceleration lag, s.
    pub nominal_tau_s: f64,
}
