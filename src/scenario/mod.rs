//! Scenarios as data: the TOML file (`file`), validated once at the edge (`validate`, `load`)
//! into plain, typed descriptions (`spec`). Nothing here builds a running part: `assemble` does.

pub mod file;
pub mod fleet;
pub mod law;
mod load;
pub mod recording;
pub mod spec;
pub mod streams;
pub mod tuning;
mod validate;

pub use file::{LeaderSection, V2vAccel};
pub use fleet::Fleet;
pub use spec::realism::Realism;
pub use spec::{FollowerSpec, LeaderSpec, RunFacts, Scenario, Sections, Vehicles};
