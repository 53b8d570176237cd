//! Event-triggered ESO platoon control (Liu, Li and Gu) coupled to SUMO, with Zenoh transport.
//!
//! Layout: `core` is the pure control and vehicle-model core (no I/O); `manoeuvre` holds the
//! platoon's manoeuvres, one module per kind (pure state machines); `world` holds the
//! simulation backends with their sensors and actuators; `onboard` is what runs around each
//! follower's controller (radio receiver, sample hold, faults); `transport` carries measurements and commands; `record` writes traces,
//! summaries and figures; `runner` is the one loop joining them; `scenario` reads the input files;
//! `design` evaluates the paper's stability conditions for a scenario's gains (pure, paper symbols).

pub mod assemble;
pub mod cli;
pub use platoon_core as core;
pub mod dashboard;
pub mod design;
pub mod envelope;
pub mod error;
pub mod manoeuvre;
pub mod onboard;
pub mod record;
pub mod runner;
pub mod scenario;
pub mod sweep;
pub mod transport;
pub mod world;

pub use error::InputError;

/// The README's code examples, compiled and run by `cargo test --doc`.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

/// The guide's Rust examples (docs/src), compiled and run by `cargo test --doc`.
#[cfg(doctest)]
#[doc = include_str!("../docs/src/envelopes.md")]
pub struct GuideEnvelopesDoctests;
