//! Sweeps: one scenario over a grid of seeds and scenario keys, every run kept in memory and
//! reduced to one row per follower in sweep.csv, with aggregates per setting and figures.
//!
//! `grid` is the grid and the scenario of each point, `row` a run's line in sweep.csv.

pub mod grid;
pub mod row;

pub use grid::{Axis, Grid, Point};
pub use row::{FollowerRow, RunRow, Status};
