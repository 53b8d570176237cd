//! World events, structured end to end: from the world to the summary and the envelope check.

use serde::{Deserialize, Serialize};

use crate::manoeuvre::ManoeuvreState;

/// A vehicle an event names: one of the platoon's (0 is the leader) or other traffic.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VehicleRef {
    Platoon(u32),
    Other(String),
}

impl VehicleRef {
    /// The follower number, when this is a follower of the platoon.
    pub fn follower(&self) -> Option<u32> {
        match self {
            VehicleRef::Platoon(i) if *i > 0 => Some(*i),
            _ => None,
        }
    }
}

impl std::fmt::Display for VehicleRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VehicleRef::Platoon(0) => write!(f, "the leader"),
            VehicleRef::Platoon(i) => write!(f, "follower {i}"),
            VehicleRef::Other(id) => write!(f, "vehicle {id:?}"),
        }
    }
}

/// A safety or lifecycle event reported by the world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WorldEvent {
    Collision {
        collider: VehicleRef,
        victim: VehicleRef,
        /// Whether the collider's ideal brake (full braking from the run's start, through its
        /// actuator) kept clear of the victim up to this instant: then the collision is the
        /// law's. Judged in the pure model only.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        avoidable_by_ideal_brake: Option<bool>,
    },
    Teleport {
        vehicle: VehicleRef,
    },
    Arrived {
        vehicle: VehicleRef,
    },
    Removed {
        vehicle: VehicleRef,
    },
    /// A follower's radar no longer sees its predecessor (it sees `seen`, or nothing).
    LostPredecessor {
        follower: u32,
        seen: Option<String>,
    },
    /// The world cannot continue (e.g. a plant would drive backwards on a road).
    Aborted {
        reason: String,
    },
    /// Manoeuvre `index` (1-based, as in the file) entered `state`; `reason` says why it failed.
    Manoeuvre {
        index: usize,
        manoeuvre: String,
        state: ManoeuvreState,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        reason: Option<String>,
    },
    /// Manoeuvre `index` waited at this step, for `reason`.
    ManoeuvreRefused {
        index: usize,
        manoeuvre: String,
        reason: String,
    },
}

impl WorldEvent {
    /// The platoon follower the event is about, if any (the collider of a collision).
    pub fn follower(&self) -> Option<u32> {
        match self {
            WorldEvent::Collision {
                collider, victim, ..
            } => collider.follower().or_else(|| victim.follower()),
            WorldEvent::Teleport { vehicle }
            | WorldEvent::Arrived { vehicle }
            | WorldEvent::Removed { vehicle } => vehicle.follower(),
            WorldEvent::LostPredecessor { follower, .. } => Some(*follower),
            WorldEvent::Aborted { .. }
            | WorldEvent::Manoeuvre { .. }
            | WorldEvent::ManoeuvreRefused { .. } => None,
        }
    }
}

impl std::fmt::Display for WorldEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WorldEvent::Collision {
                collider,
                victim,
                avoidable_by_ideal_brake,
            } => {
                write!(f, "{collider} collided with {victim}")?;
                match avoidable_by_ideal_brake {
                    Some(true) => write!(f, " (an ideal brake avoids it: the law's)"),
                    Some(false) => write!(f, " (unavoidable: an ideal brake collides too)"),
                    None => Ok(()),
                }
            }
            WorldEvent::Teleport { vehicle } => write!(f, "{vehicle} teleported"),
            WorldEvent::Arrived { vehicle } => write!(f, "{vehicle} arrived"),
            WorldEvent::Removed { vehicle } => write!(f, "{vehicle} left the simulation"),
            WorldEvent::LostPredecessor { follower, seen } => write!(
                f,
                "follower {follower} lost its predecessor (radar sees {})",
                seen.as_deref().unwrap_or("nothing within 200 m")
            ),
            WorldEvent::Aborted { reason } => write!(f, "run stopped: {reason}"),
            WorldEvent::Manoeuvre {
                index,
                manoeuvre,
                state,
                reason,
            } => {
                write!(f, "manoeuvres[{index}] ({manoeuvre}): {state}")?;
                match reason {
                    Some(r) => write!(f, " ({r})"),
                    None => Ok(()),
                }
            }
            WorldEvent::ManoeuvreRefused {
                index,
                manoeuvre,
                reason,
            } => write!(f, "manoeuvres[{index}] ({manoeuvre}): refused ({reason})"),
        }
    }
}

/// An event with the step and time it was seen at.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventRecord {
    pub step: u64,
    pub time_s: f64,
    pub event: WorldEvent,
}

impl std::fmt::Display for EventRecord {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "step {} (t = {:.3} s): {}",
            self.step, self.time_s, self.event
        )
    }
}
