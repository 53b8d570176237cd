//! Records: the trace of every step of every vehicle, the figures accumulated from it, the summary
//! and the PNGs.

pub mod across;
pub mod animation;
pub mod comfort;
pub mod compare;
pub mod figures;
pub mod fleet;
pub mod gains;
pub mod live;
pub mod manoeuvres;
pub mod parquet;
pub mod plots;
pub mod row;
pub mod series;
pub mod style;
pub mod summary;
pub mod supervisor;
pub mod trace;

pub use summary::Summary;
pub use trace::{Recorder, Trace, TraceDigests, TraceFormat, TraceRow};
