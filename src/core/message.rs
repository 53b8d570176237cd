//! The messages shared by core, transport and recorder: one definition each.

use serde::{Deserialize, Serialize};

/// One follower's on-board measurement at a control instant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measurement {
    /// Control step index k; the command for this measurement carries the same number.
    pub seq: u64,
    /// Simulation time of the sample, s.
    pub time_s: f64,
    /// Own speed, m/s.
    pub speed_mps: f64,
    /// Own acceleration, m/s^2.
    pub accel_mps2: f64,
    /// Speed of the preceding vehicle (radar), m/s.
    pub preceding_speed_mps: f64,
    /// Bumper-to-bumper gap to the preceding vehicle (radar), m.
    pub gap_m: f64,
    /// Channels without a sample this step (a dropout, or a delayed sensor not yet filled); their
    /// numbers are 0 and mean nothing.
    #[serde(default, skip_serializing_if = "Missing::is_none")]
    pub missing: Missing,
}

/// Which sensor channels of a measurement carry no sample.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Missing {
    pub gap: bool,
    pub preceding_speed: bool,
    pub speed: bool,
    pub accel: bool,
}

impl Missing {
    /// Every channel has its sample.
    pub const NONE: Missing = Missing {
        gap: false,
        preceding_speed: false,
        speed: false,
        accel: false,
    };

    /// True when no channel is missing.
    pub fn is_none(&self) -> bool {
        *self == Self::NONE
    }
}

impl Measurement {
    /// True when every field is a finite number.
    pub fn is_finite(&self) -> bool {
        [
            self.time_s,
            self.speed_mps,
            self.accel_mps2,
            self.preceding_speed_mps,
            self.gap_m,
        ]
        .iter()
        .all(|x| x.is_finite())
    }
}

/// A vehicle's V2V broadcast: its own sensor values and its controller's latest command.
///
/// Sent at step `seq`; a receiver may use it from step `seq + 1` on (one control period of latency).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct V2v {
    /// The sender: 0 is the leader, j is follower j.
    pub vehicle: u32,
    /// Control step index at which it was sent.
    pub seq: u64,
    /// The sender's measured speed, m/s.
    pub speed_mps: f64,
    /// The sender's measured acceleration, m/s^2.
    pub accel_mps2: f64,
    /// The sender's command as a desired acceleration, m/s^2 (the leader sends its measured one).
    pub desired_accel_mps2: f64,
}

impl V2v {
    /// True when every number is finite.
    pub fn is_finite(&self) -> bool {
        [self.speed_mps, self.accel_mps2, self.desired_accel_mps2]
            .iter()
            .all(|x| x.is_finite())
    }

    /// The acceleration a law reading `which` takes from this broadcast, m/s^2.
    pub fn accel_for(&self, which: V2vAccel) -> f64 {
        match which {
            V2vAccel::Desired => self.desired_accel_mps2,
            V2vAccel::Measured => self.accel_mps2,
        }
    }

    /// Follower `vehicle`'s broadcast after answering `m` with `c`.
    pub fn of_follower(vehicle: u32, m: &Measurement, c: &Command) -> Self {
        Self {
            vehicle,
            seq: m.seq,
            speed_mps: m.speed_mps,
            accel_mps2: m.accel_mps2,
            desired_accel_mps2: c.desired_accel_mps2,
        }
    }
}

/// Which of a sender's broadcast accelerations a V2V law feeds forward (Plexe's `ccca`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum V2vAccel {
    /// The sender's controller (desired) acceleration: SUMO's default, `ccca` = 1.
    #[default]
    Desired,
    /// The sender's measured acceleration: plexe-pyapi's `ccca` = 0.
    Measured,
}

impl V2vAccel {
    /// True for the default, `desired`.
    pub fn is_desired(&self) -> bool {
        *self == V2vAccel::Desired
    }

    /// Its name in scenario files.
    pub fn as_str(self) -> &'static str {
        match self {
            V2vAccel::Desired => "desired",
            V2vAccel::Measured => "measured",
        }
    }
}

/// Which broadcasts a law reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum V2vUse {
    /// On-board sensors only.
    None,
    /// The preceding vehicle's broadcast.
    Predecessor,
    /// The preceding vehicle's and the leader's broadcasts.
    PredecessorAndLeader,
}

impl V2vUse {
    /// Whether the predecessor's broadcast is read.
    pub fn predecessor(self) -> bool {
        self != V2vUse::None
    }

    /// Whether the leader's broadcast is read.
    pub fn leader(self) -> bool {
        self == V2vUse::PredecessorAndLeader
    }
}

/// Follower i's place in a platoon whose topology changes (manoeuvres), sent with its step-k
/// measurement. A run without manoeuvres sends none: every follower keeps the fixed string.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// Whether the follower is a member its controller drives (false: SUMO's driver drives it).
    pub member: bool,
    /// How often the vehicle its radar is locked on has changed since the start.
    pub switches: u32,
    /// The vehicle whose broadcast its law reads as its predecessor's: the nearest member ahead
    /// (0: the leader).
    pub v2v_from: u32,
    /// The vehicle whose broadcast its law reads as its leader's: the leader of its part of a
    /// split platoon (0: the platoon's leader).
    pub v2v_leader: u32,
    /// Whether the vehicle ahead is that sender (false: a car with no V2V of ours; the law then
    /// holds the last broadcast, as under radio loss).
    pub v2v_ahead: bool,
    /// Gap held beyond the law's own reference (a planned move): m, m/s, m/s^2.
    pub extra_gap: super::ramp::Motion,
    /// How long the jump of a switch is absorbed over, s.
    pub settle_s: f64,
}

/// The broadcasts a follower holds at a step: the latest received from each sender it reads.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inbox {
    pub predecessor: Option<V2v>,
    pub leader: Option<V2v>,
}

/// What became of a command: computed, held after a rejected or missing input, a transport
/// fallback, or held by the world after refusing an implausible force.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandStatus {
    /// Computed from this step's measurement.
    Ok,
    /// The input was non-finite or incomplete; the previous command is held.
    HeldBadInput,
    /// The law needs V2V data it does not hold yet (or any more); the previous command is held.
    HeldNoV2v,
    /// The command missed the transport deadline; the previous command is held.
    HeldLate,
    /// The world refused the command's force (not finite, or beyond its follower's physical
    /// bound); the previous applied command is held.
    RejectedImplausible,
    /// A sensor channel the law reads has given no sample yet; the previous command is held.
    HeldMissingSample,
    /// The follower's controller is down (a scheduled fault); the vehicle applies its fallback.
    ControllerDown,
    /// The vehicle is not a platoon member at this step (before a join, after a leave): SUMO's
    /// driver drives it and the controller idles.
    NotMember,
}

impl CommandStatus {
    /// Name used in traces.
    pub fn as_str(self) -> &'static str {
        match self {
            CommandStatus::Ok => "ok",
            CommandStatus::HeldBadInput => "held_bad_input",
            CommandStatus::HeldNoV2v => "held_no_v2v",
            CommandStatus::HeldLate => "held_late",
            CommandStatus::RejectedImplausible => "rejected_implausible",
            CommandStatus::HeldMissingSample => "held_missing_sample",
            CommandStatus::ControllerDown => "controller_down",
            CommandStatus::NotMember => "not_member",
        }
    }
}

/// A follower's command with its diagnostics.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Command {
    /// Step index of the measurement this answers.
    pub seq: u64,
    /// Traction force applied to the plant, N.
    pub force_n: f64,
    /// The command as a desired acceleration, m/s^2 (for force laws, through the nominal vehicle).
    pub desired_accel_mps2: f64,
    /// The spacing error the law acts on, under its own spacing policy, m (positive: too far).
    pub spacing_error_m: f64,
    /// The observer's estimate of the unmodelled dynamics, m/s^3 (ESO controllers only).
    pub unmodelled_estimate_mps3: Option<f64>,
    /// Whether the event trigger fired at this step (ESO controllers only).
    pub triggered: bool,
    /// How the command came about.
    pub status: CommandStatus,
    /// The law's mode (degraded CACC) or the vehicle's fallback while its controller is down.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<Mode>,
    /// The send step of the predecessor's broadcast held at this step (laws that read it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub predecessor_v2v_seq: Option<u64>,
    /// A gain change the controller handled at this step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gain_edit: Option<super::tuning::GainEdit>,
    /// Live gain requests refused since the previous command because the queue was full.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub gain_requests_overflowed: u32,
    /// The law's force before the safety supervisor lowered it, N; None: the supervisor let it be.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub supervised_from_n: Option<f64>,
}

fn is_zero(n: &u32) -> bool {
    *n == 0
}

/// A law's operating mode, or the fallback a vehicle applies while its controller is down.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Degraded CACC with fresh V2V from its predecessor.
    Cacc,
    /// Degraded CACC without it: the predecessor's acceleration estimated from radar.
    Degraded,
    /// Controller down: the last force is held.
    FallbackHold,
    /// Controller down: no traction force.
    FallbackCoast,
    /// Controller down: braking at a stated deceleration.
    FallbackBrake,
    /// The safety supervisor lowered the law's command (`core::supervisor`).
    Supervised,
}

impl Mode {
    /// Name used in traces.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Cacc => "cacc",
            Mode::Degraded => "degraded",
            Mode::FallbackHold => "fallback_hold",
            Mode::FallbackCoast => "fallback_coast",
            Mode::FallbackBrake => "fallback_brake",
            Mode::Supervised => "supervised",
        }
    }
}

impl Command {
    /// The same command lowered by the safety supervisor to `force_n`, asking for
    /// `desired_accel_mps2`; unchanged when it asks for no more.
    pub fn supervised(self, force_n: f64, desired_accel_mps2: f64) -> Self {
        if force_n >= self.force_n {
            return self;
        }
        self.replaced(force_n, desired_accel_mps2)
    }

    /// The same command replaced by the safety supervisor with `force_n`, asking for
    /// `desired_accel_mps2`.
    pub fn replaced(self, force_n: f64, desired_accel_mps2: f64) -> Self {
        Self {
            force_n,
            desired_accel_mps2,
            mode: Some(Mode::Supervised),
            supervised_from_n: Some(self.force_n),
            ..self
        }
    }

    /// The command held from `previous` at step `seq`, with status `status`.
    pub fn held(previous: &Command, seq: u64, spacing_error_m: f64, status: CommandStatus) -> Self {
        Self {
            seq,
            spacing_error_m,
            unmodelled_estimate_mps3: None,
            triggered: false,
            status,
            mode: None,
            gain_edit: None,
            gain_requests_overflowed: 0,
            supervised_from_n: None,
            ..*previous
        }
    }

    /// A command computed at step `seq` by a law without an event-triggered observer.
    pub fn computed(seq: u64, force_n: f64, desired_accel_mps2: f64, spacing_error_m: f64) -> Self {
        Self {
            seq,
            force_n,
            desired_accel_mps2,
            spacing_error_m,
            unmodelled_estimate_mps3: None,
            triggered: false,
            status: CommandStatus::Ok,
            mode: None,
            predecessor_v2v_seq: None,
            gain_edit: None,
            gain_requests_overflowed: 0,
            supervised_from_n: None,
        }
    }

    /// The placeholder a transport returns for a follower whose law runs inside the world; the
    /// world replaces it with the command its controller applied.
    pub fn in_world(seq: u64) -> Self {
        Self {
            seq,
            ..Self::INITIAL
        }
    }

    /// The command before the first step: no force, no acceleration.
    pub const INITIAL: Command = Command {
        seq: 0,
        force_n: 0.0,
        desired_accel_mps2: 0.0,
        spacing_error_m: 0.0,
        unmodelled_estimate_mps3: None,
        triggered: false,
        status: CommandStatus::Ok,
        mode: None,
        predecessor_v2v_seq: None,
        gain_edit: None,
        gain_requests_overflowed: 0,
        supervised_from_n: None,
    };
}
