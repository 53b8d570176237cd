//! Records: the trace of every step of every vehicle, the summary and the figures.

pub mod compare;
pub mod figures;
pub mod plots;
pub mod series;
pub mod summary;
pub mod trace;

pub use summary::Summary;
pub use trace::{Recorder, Trace, TraceRow};
