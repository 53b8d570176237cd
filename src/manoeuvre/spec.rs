//! What every kind of manoeuvre declares about itself, read by the scenario's validation, the
//! SUMO world's start-up checks and the records: when it runs, whom it concerns, what it needs
//! of the road network, and the check of its own keys.

use super::formation::Newcomer;
use crate::error::InputError;

/// A manoeuvre's file section, whatever its kind.
pub trait Spec {
    /// Its name in files and summaries (its `kind`).
    fn kind(&self) -> &'static str;
    fn start_s(&self) -> f64;
    /// How long it may stay in one state, s, before it fails.
    fn timeout_s(&self) -> f64;
    /// The follower it concerns; None: the whole platoon.
    fn follower(&self) -> Option<usize>;
    /// The followers whose gap it moves by design while it runs, of `followers` in line: |e| <= δ
    /// is not judged on them from its first state to its last.
    fn delta_exempt(&self, followers: usize) -> Vec<usize>;
    /// The follower that is no member until it completes, if any.
    fn newcomer(&self) -> Option<Newcomer>;
    /// The earliest time it can complete, s: the ramps and settling times it waits out whatever
    /// the traffic.
    fn earliest_end_s(&self) -> f64;
    /// The latest time it may still be running, s, for the overlap check.
    fn latest_end_s(&self) -> f64;
    /// Its own keys, checked before anything runs (the keys every kind has are checked before).
    fn validate(&self, c: &Keys) -> Result<(), InputError>;
    /// What it needs of the road network.
    fn network(&self) -> Network<'_>;
}

/// What a manoeuvre needs of the road network: checked once SUMO has loaded it
/// (src/world/sumo_check.rs), and used when the platoon is put into it.
#[derive(Clone, Debug, PartialEq)]
pub struct Network<'a> {
    /// The lane it names.
    pub lane: Option<LaneUse>,
    /// The edge SUMO's driver takes a vehicle to once it has left (an off-ramp, say).
    pub exit_edge: Option<&'a str>,
    /// A car of the traffic it puts into the network.
    pub car: Option<Car<'a>>,
    /// A follower that departs on a lane of its own, and that lane (a joiner).
    pub departs_on: Option<(usize, u32)>,
    /// The lane the whole platoon is on once it has run (a lane change).
    pub moves_platoon_to: Option<u32>,
}

/// A lane a manoeuvre names: its key, its index, and what it must be.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneUse {
    pub key: &'static str,
    pub lane: u32,
    pub meant: LaneMeant,
}

/// How a manoeuvre's lane relates to the platoon's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LaneMeant {
    /// The lane beside it, from which `who` ("a joiner") changes into the platoon's gap.
    Beside(&'static str),
    /// Any lane but the platoon's, which the platoon or a vehicle of it changes to.
    Away,
}

/// A car a manoeuvre puts into the network: its SUMO id (new to the network) and vType.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Car<'a> {
    pub id: &'a str,
    pub vehicle_type: &'a str,
}

/// The scenario's checks a manoeuvre's validation uses (the scenario's validator), each naming
/// the key at fault with the same words as every other section's.
pub trait Checker {
    fn fail(&self, key: &str, reason: String) -> Result<(), InputError>;
    fn positive(&self, key: &str, x: f64) -> Result<(), InputError>;
    fn non_negative(&self, key: &str, x: f64) -> Result<(), InputError>;
    /// `x` is a whole number of control periods of `period_s`.
    fn periods(&self, key: &str, x: f64, period_s: f64) -> Result<(), InputError>;
}

/// What a manoeuvre's validation sees: the checker, the run and the platoon, and every manoeuvre
/// of the file. Its keys are named `manoeuvres[<index + 1>].<key>`.
pub struct Keys<'a> {
    pub checker: &'a dyn Checker,
    /// Its place among `all`, 0-based.
    pub index: usize,
    pub all: &'a [&'a dyn Spec],
    /// `run.duration_s` and `run.control_period_s`.
    pub duration_s: f64,
    pub control_period_s: f64,
    /// `platoon.spacing_m` and `platoon.initial_position_m`.
    pub spacing_m: f64,
    pub initial_position_m: &'a [f64],
}

impl Keys<'_> {
    /// `manoeuvres[k].<key>`.
    pub fn at(&self, key: &str) -> String {
        format!("manoeuvres[{}].{key}", self.index + 1)
    }

    pub fn fail(&self, key: &str, reason: impl Into<String>) -> Result<(), InputError> {
        self.checker.fail(&self.at(key), reason.into())
    }

    pub fn positive(&self, key: &str, x: f64) -> Result<(), InputError> {
        self.checker.positive(&self.at(key), x)
    }

    pub fn non_negative(&self, key: &str, x: f64) -> Result<(), InputError> {
        self.checker.non_negative(&self.at(key), x)
    }

    pub fn periods(&self, key: &str, x: f64) -> Result<(), InputError> {
        self.checker
            .periods(&self.at(key), x, self.control_period_s)
    }

    /// The earlier manoeuvre (0-based) whose car is `id`.
    pub fn earlier_car(&self, id: &str) -> Option<usize> {
        self.all[..self.index]
            .iter()
            .position(|o| o.network().car.is_some_and(|c| c.id == id))
    }

    /// A newcomer `follower` is no member until this manoeuvre completes: no other may bring it
    /// in too, or concern it before.
    pub fn newcomer(&self, follower: usize) -> Result<(), InputError> {
        let me = self.all[self.index];
        let twice = self.all[..self.index]
            .iter()
            .position(|o| o.newcomer().is_some_and(|c| c.follower == follower));
        if let Some(j) = twice {
            let why = format!(
                "follower {follower} comes in with manoeuvres[{}] already",
                j + 1
            );
            self.fail("follower", why)?;
        }
        let before = self.all.iter().position(|o| {
            o.newcomer().is_none() && o.follower() == Some(follower) && o.start_s() < me.start_s()
        });
        if let Some(j) = before {
            let why = format!(
                "follower {follower} is not a member before its {}, but manoeuvres[{}] concerns it at {} s",
                me.kind(),
                j + 1,
                self.all[j].start_s()
            );
            self.fail("start_s", why)?;
        }
        Ok(())
    }
}

/// The keys' defaults, shared by the kinds that have them.
pub fn default_settle_s() -> f64 {
    8.0
}

pub fn default_timeout_s() -> f64 {
    20.0
}

pub fn default_open_gap_m() -> f64 {
    10.0
}

pub fn default_approach_mps() -> f64 {
    2.0
}

pub fn default_ramp_s() -> f64 {
    5.0
}
