//! Every integration test, in one binary: each module is one former `tests/<name>.rs`. Real SUMO,
//! real Zenoh and the release binary (`CARGO_BIN_EXE_platoon`). The wall-time comparisons of
//! hostile clients are in `tests/wall_time/`: they need the machine to themselves.

mod common;
mod zenoh_support;

mod animation;
mod byte_identity;
mod comfort;
mod command_guard;
mod compare;
mod dashboard;
mod design;
mod docs;
mod envelope_cli;
mod envelope_scenarios;
mod fleet;
mod gain_edits;
mod gui;
mod hosts_netns;
mod laws_in_sumo;
mod manoeuvres;
mod modules;
mod out_folders;
mod paper_claims;
mod parquet;
mod properties;
mod python_examples;
mod realism;
mod records;
mod scenario_errors;
mod sumo_backend;
mod supervisor;
mod sweep;
mod tune;
mod zenoh_in_process;
mod zenoh_mtls;
mod zenoh_processes;
mod zenoh_python;
mod zenoh_security;
