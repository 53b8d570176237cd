//! The pure core: vehicle models, the paper's control law, the linear baseline and the comparison
//! laws (ACC, PATH CACC, Ploeg, degraded CACC) with their lower-level force step.
//!
//! Nothing here does I/O, reads a clock or allocates per step. Time enters as an
//! argument. Paper symbols (z1, beta1, eta2, q_hat, ...) live only in this module and in
//! `design`, which checks the paper's conditions on them.

pub mod acc;
pub mod anti_windup;
pub mod bandwidth;
pub mod bounds;
pub mod controller;
pub mod degraded_cacc;
pub mod delay_line;
pub mod discretisation;
pub mod dsc;
pub mod eso;
pub mod estimator;
pub mod et_eso_dsc;
pub mod ideal_brake;
pub mod law;
pub mod leader;
pub mod linear;
pub mod lower_level;
pub mod mailbox;
pub mod message;
pub mod path_cacc;
pub mod plant;
pub mod ploeg;
pub mod predictor;
pub mod ramp;
pub mod sample_hold;
pub mod spacing;
pub mod supervisor;
pub mod tuning;
pub mod upper_level;

pub use controller::{AnyController, Controller};
pub use law::{Law, LawName, LawSpec};
pub use message::{
    Command, CommandStatus, Inbox, Link, Measurement, Missing, Mode, V2v, V2vAccel, V2vUse,
};
pub use spacing::SpacingPolicy;
pub use tuning::{Gain, GainEdit};
