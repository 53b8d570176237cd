//! `[[manoeuvres]]`: changes of the platoon during a run, in SUMO. Each kind's section is its
//! own, in `crate::manoeuvre`.

pub use crate::manoeuvre::ManoeuvreSection;
