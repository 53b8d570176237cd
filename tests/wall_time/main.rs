//! Tests that compare wall times: a run with a hostile client against the same run without it.
//! They run in their own binary, after `tests/it/`, so that no other test shares the cores with them.

#[path = "../it/zenoh_support/mod.rs"]
mod zenoh_support;

mod zenoh_hostile;
