//! Sweeps: one scenario over a grid of seeds and scenario keys, every run kept in memory and
//! reduced to one row per follower in sweep.csv, with aggregates per setting and figures.
//!
//! `grid` is the grid and the scenario of each point, `row` a run's line in sweep.csv,
//! `aggregate` the figures per setting (aggregates.csv) and `plots` the sweep's PNGs.

pub mod aggregate;
pub mod grid;
pub mod plots;
pub mod row;

pub use grid::{Axis, Grid, Point};
pub use row::{FollowerRow, RunRow, Status};
