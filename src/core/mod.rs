//! The pure core: vehicle models, the paper's control law and the linear baseline.
//!
//! Nothing here does I/O, reads a clock or allocates per step. Time enters as an
//! argument. Paper symbols (z1, beta1, eta2, q_hat, ...) live only in this module.

pub mod controller;
pub mod dsc;
pub mod eso;
pub mod et_eso_dsc;
pub mod leader;
pub mod linear;
pub mod message;
pub mod plant;

pub use controller::{AnyController, Controller};
pub use message::{Command, CommandStatus, Measurement, V2v};
