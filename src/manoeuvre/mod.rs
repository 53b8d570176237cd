//! The platoon's manoeuvres (`[[manoeuvres]]`), one module per kind: its file section, the
//! check of its keys, its own states with their data, and a pure step from each state to the
//! next (after plexe-pyapi's state machines). Each step a manoeuvre reads what the network
//! shows (`View`), changes the platoon it runs on (`Formation`: members, heads, links) and says
//! what SUMO must do before the next step (`Action`). No SUMO and no I/O here: the SUMO world
//! fills the view and carries out the actions.
//!
//! A new kind is a module implementing `Spec` and `Kind`, and one line in `kinds!` below; the
//! compiler then names what it must decide.

pub mod action;
pub mod cut_in;
pub mod formation;
pub mod join;
pub mod lane_change;
pub mod leave;
pub mod merge;
pub mod run;
pub mod spec;
pub mod split;
pub mod state;
pub mod view;

#[cfg(test)]
mod testing;

use serde::{Deserialize, Serialize};

use run::{Run, Running};
use spec::Spec;

pub use action::{Action, Target};
pub use formation::{Formation, Newcomer, AT_PLACE_M};
pub use state::ManoeuvreState;
pub use view::View;

/// The kinds of manoeuvre: each `Variant(module::Section)` is a `kind = "variant"` of the file
/// (in snake case), whose section and behaviour its module defines.
macro_rules! kinds {
    ($($variant:ident($($section:ident)::+),)+) => {
        /// One `[[manoeuvres]]` entry. Each starts at `start_s` and must reach its last state
        /// within `timeout_s` of entering each state, else it fails with the reason.
        #[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
        #[serde(tag = "kind", rename_all = "snake_case")]
        pub enum ManoeuvreSection {
            $($variant($($section)::+),)+
        }

        impl ManoeuvreSection {
            /// What its kind declares about it.
            pub fn spec(&self) -> &dyn Spec {
                match self {
                    $(Self::$variant(m) => m,)+
                }
            }

            /// It, ready to run from its waiting state.
            pub fn run(&self) -> Box<dyn Running> {
                match self {
                    $(Self::$variant(m) => Box::new(Run::new(m.clone())),)+
                }
            }
        }
    };
}

kinds! {
    CutIn(cut_in::CutIn),
    Join(join::Join),
    Split(split::Split),
    Merge(merge::Merge),
    LaneChange(lane_change::LaneChange),
    Leave(leave::Leave),
}

impl ManoeuvreSection {
    /// The name in files and summaries.
    pub fn kind(&self) -> &'static str {
        self.spec().kind()
    }

    pub fn start_s(&self) -> f64 {
        self.spec().start_s()
    }

    /// The follower it concerns; None: the whole platoon.
    pub fn follower(&self) -> Option<usize> {
        self.spec().follower()
    }

    /// `Spec::delta_exempt`.
    pub fn delta_exempt(&self, followers: usize) -> Vec<usize> {
        self.spec().delta_exempt(followers)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One section of each kind, as a file gives it.
    const FILE: &str = r#"
        [[m]]
        kind = "cut_in"
        start_s = 1.0
        follower = 2
        vehicle_id = "c"
        vehicle_type = "t"
        from_lane = 2
        [[m]]
        kind = "join"
        start_s = 1.0
        follower = 2
        from_lane = 2
        [[m]]
        kind = "split"
        start_s = 1.0
        follower = 2
        [[m]]
        kind = "merge"
        start_s = 1.0
        follower = 2
        [[m]]
        kind = "lane_change"
        start_s = 1.0
        lane = 2
        [[m]]
        kind = "leave"
        start_s = 1.0
        follower = 2
        lane = 0
    "#;

    #[derive(Deserialize, Serialize)]
    struct File {
        m: Vec<ManoeuvreSection>,
    }

    #[test]
    fn every_kind_reads_its_section_and_names_itself_as_the_file_does() {
        let f: File = toml::from_str(FILE).unwrap();
        assert_eq!(f.m.len(), 6);
        for m in &f.m {
            let back = toml::Value::try_from(m).unwrap();
            assert_eq!(back["kind"].as_str(), Some(m.kind()), "{m:?}");
            let again: ManoeuvreSection = back.try_into().unwrap();
            assert_eq!(&again, m);
        }
        let kinds: Vec<&str> = f.m.iter().map(ManoeuvreSection::kind).collect();
        assert_eq!(
            kinds,
            ["cut_in", "join", "split", "merge", "lane_change", "leave"]
        );
    }

    /// The first bad key of manoeuvre k of `FILE` after `edit`.
    fn first_bad(edit: (&str, &str), k: usize) -> Option<(String, String)> {
        let f: File = toml::from_str(&FILE.replacen(edit.0, edit.1, 1)).unwrap();
        let all: Vec<&dyn Spec> = f.m.iter().map(ManoeuvreSection::spec).collect();
        testing::first_bad(&all, k)
    }

    #[test]
    fn each_kind_checks_its_own_keys() {
        let none = ("", "");
        for k in [0, 1, 2, 4, 5] {
            assert_eq!(first_bad(none, k), None, "manoeuvres[{}]", k + 1);
        }
        // The merge's follower 2 came in with the join already.
        let merge = first_bad(none, 3).unwrap();
        assert_eq!(merge.0, "manoeuvres[4].follower");
        assert!(merge.1.contains("comes in with manoeuvres[2]"), "{merge:?}");
        let cases = [
            (("vehicle_id = \"c\"", "vehicle_id = \"\""), 0, "vehicle_id"),
            (
                ("vehicle_type = \"t\"", "vehicle_type = \"\""),
                0,
                "vehicle_type",
            ),
            (
                ("from_lane = 2\n", "from_lane = 2\nleave_s = 0.5\n"),
                0,
                "leave_s",
            ),
            (
                ("from_lane = 2\n", "from_lane = 2\nleave_s = 60.0\n"),
                0,
                "leave_s",
            ),
            (
                ("from_lane = 2\n", "from_lane = 2\nleave_s = 5.05\n"),
                0,
                "leave_s",
            ),
            (
                ("kind = \"join\"", "kind = \"join\"\napproach_mps = 0.0"),
                1,
                "approach_mps",
            ),
            (
                ("kind = \"split\"", "kind = \"split\"\nramp_s = 0.0"),
                2,
                "ramp_s",
            ),
            (
                (
                    "kind = \"split\"",
                    "kind = \"split\"\ncruise_speed_mps = -1.0",
                ),
                2,
                "cruise_speed_mps",
            ),
            (
                ("kind = \"merge\"", "kind = \"merge\"\nsettle_s = 0.0"),
                3,
                "settle_s",
            ),
            (("lane = 0", "lane = 0\nopen_gap_m = -1.0"), 5, "open_gap_m"),
            (("lane = 0", "lane = 0\nsettle_s = 0.0"), 5, "settle_s"),
        ];
        for (edit, k, key) in cases {
            let bad = first_bad(edit, k).unwrap_or_else(|| panic!("{edit:?}: no error"));
            assert_eq!(bad.0, format!("manoeuvres[{}].{key}", k + 1), "{edit:?}");
        }
    }

    #[test]
    fn a_merge_needs_its_group_behind_its_place() {
        let f: File = toml::from_str(FILE).unwrap();
        let merge = [f.m[3].spec()];
        assert_eq!(testing::first_bad(&merge, 0), None, "10 m behind");
        let f: File = toml::from_str(&FILE.replacen(
            "follower = 2\n        [[m]]\n        kind = \"lane_change\"",
            "follower = 3\n        [[m]]\n        kind = \"lane_change\"",
            1,
        ))
        .unwrap();
        let merge = [f.m[3].spec()];
        let bad = testing::first_bad(&merge, 0).expect("0 m behind");
        assert_eq!(bad.0, "manoeuvres[1].follower");
        assert!(bad.1.contains("behind its place"), "{bad:?}");
    }

    #[test]
    fn a_second_cut_in_with_the_same_car_is_refused() {
        let f: File = toml::from_str(FILE).unwrap();
        let all = [f.m[0].spec(), f.m[0].spec()];
        let bad = testing::first_bad(&all, 1).expect("refused");
        assert_eq!(bad.0, "manoeuvres[2].vehicle_id");
        assert!(bad.1.contains("manoeuvres[1]'s car too"), "{bad:?}");
    }

    #[test]
    fn an_unknown_key_of_a_kind_is_refused() {
        let text = FILE.replacen("lane = 0", "lane = 0\nramp = 3.0", 1);
        let e = toml::from_str::<File>(&text).err().expect("refused");
        assert!(e.to_string().contains("unknown field `ramp`"), "{e}");
    }
}
