//! Hostile clients of a run, in real processes: a run with one against the same run without it.
//! Their verdicts rest on trace bytes and the bridge's own counts, never on wall times (printed as
//! a report); they run in their own binary, after `tests/it/`, so that their report is quieter.

#[path = "../it/zenoh_support/mod.rs"]
mod zenoh_support;

mod zenoh_hostile;
