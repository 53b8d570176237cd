//! The scenario against what SUMO loaded, checked at start-up before anything is inserted or
//! written: the route, the vTypes and their lengths, the lane and the depart positions. Each
//! mismatch is an `InputError` naming the `[sumo]` (or `[platoon]`) key at fault. No I/O here.

use std::path::Path;

use crate::error::InputError;
use crate::manoeuvre::spec::{Car, LaneMeant, LaneUse};
use crate::scenario::file::SumoSection;
use crate::scenario::Scenario;

/// How far a vType's length may differ from `platoon.vehicle_length_m`, m.
pub const LENGTH_TOLERANCE_M: f64 = 1e-9;

/// A vType as SUMO loaded it.
#[derive(Clone, Debug, PartialEq)]
pub struct VType {
    pub id: String,
    pub length_m: f64,
    pub min_gap_m: f64,
    /// The route or additional file that defines it; empty when built in or not found.
    pub file: String,
}

impl VType {
    /// `vType "car" (from cars.rou.xml)`.
    fn name(&self) -> String {
        if self.file.is_empty() {
            format!("vType {:?}", self.id)
        } else {
            format!("vType {:?} (from {})", self.id, self.file)
        }
    }
}

/// What the loaded SUMO files define.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Loaded {
    pub routes: Vec<String>,
    pub vtypes: Vec<VType>,
    /// The network's edges, internal ones left out.
    pub edges: Vec<String>,
    /// Flow ids: a flow names its vehicles `<id>.0`, `<id>.1`, ...
    pub flows: Vec<String>,
    /// Ids of the vehicles and trips in the route files.
    pub vehicles: Vec<String>,
    /// The edges a leave's `exit_edge` names that a platoon car can reach from its route.
    pub reachable_exits: Vec<String>,
}

/// A route's first edge and its lanes' lengths.
#[derive(Clone, Debug, PartialEq)]
pub struct RouteStart {
    pub edge: String,
    pub lane_lengths_m: Vec<f64>,
}

/// The scenario's `[sumo]` section with the file names errors need.
pub struct Check<'a> {
    pub scenario: &'a Scenario,
    pub sumo: &'a SumoSection,
    /// The .sumocfg, for "in the SUMO files of ...".
    pub config: &'a Path,
    /// Whether any follower is driven by SUMO's CC model (then `cc_vehicle_type` is used).
    pub uses_cc: bool,
}

impl Check<'_> {
    fn fail(&self, key: &str, reason: String) -> InputError {
        InputError::new(&self.scenario.path, key, reason)
    }

    /// The route exists, and every vType the platoon uses exists with the scenario's length (and,
    /// for the CC vType, minGap 0). Returns the platoon vType.
    pub fn loaded<'l>(&self, l: &'l Loaded) -> Result<&'l VType, InputError> {
        let s = self.sumo;
        if !l.routes.contains(&s.route) {
            return Err(self.fail(
                "sumo.route",
                format!(
                    "no route {:?} in the SUMO files of {} (it has {})",
                    s.route,
                    self.config.display(),
                    list(&l.routes)
                ),
            ));
        }
        let car = self.vtype(l, "sumo.vehicle_type", &s.vehicle_type)?;
        self.length(car, "the platoon's vehicles (sumo.vehicle_type)")?;
        if let Some(id) = s.cc_vehicle_type.as_ref().filter(|_| self.uses_cc) {
            let cc = self.vtype(l, "sumo.cc_vehicle_type", id)?;
            self.length(cc, "the sumo_cc followers (sumo.cc_vehicle_type)")?;
            // SUMO's CC model keeps (bumper gap - minGap) at its desired gap; our figures use the bumper gap.
            if cc.min_gap_m.abs() > LENGTH_TOLERANCE_M {
                return Err(self.fail(
                    "sumo.cc_vehicle_type",
                    format!(
                        "{} has minGap {} m, but it must be 0: SUMO's CC model regulates the bumper gap minus minGap, so the sumo_cc followers would settle {} m farther than the scenario's spacing",
                        cc.name(),
                        cc.min_gap_m,
                        cc.min_gap_m
                    ),
                ));
            }
        }
        Ok(car)
    }

    /// A SUMO-driven leader's vType has the scenario's length.
    pub fn leader(&self, leader: &VType) -> Result<(), InputError> {
        self.length(leader, "the leader (leader.vehicle_id)")
    }

    /// Each manoeuvre's lane exists where the route starts and means something, a leave's exit
    /// edge is reachable, and a cut-in's car is new to the network with a loaded vType.
    pub fn manoeuvres(&self, r: &RouteStart, l: &Loaded) -> Result<(), InputError> {
        let lanes = r.lane_lengths_m.len();
        for (k, m) in self.scenario.sections.manoeuvres.iter().enumerate() {
            let at = |key: &str| format!("manoeuvres[{}].{key}", k + 1);
            let needs = m.spec().network();
            let Some(used) = needs.lane else { continue };
            let lane = used.lane;
            if lane as usize >= lanes {
                return Err(self.fail(
                    &at(used.key),
                    format!(
                        "lane {lane} does not exist: edge {:?}, where route {:?} starts, has {lanes} lane(s), indices 0..={}",
                        r.edge,
                        self.sumo.route,
                        lanes.saturating_sub(1)
                    ),
                ));
            }
            self.lane_meant(k, used)?;
            if let Some(edge) = needs.exit_edge {
                self.exit_edge(&at("exit_edge"), edge, l)?;
            }
            if let Some(car) = needs.car {
                self.new_car(k, car, l)?;
            }
        }
        Ok(())
    }

    /// Manoeuvre k's car is new to the network, and its vType is loaded.
    fn new_car(&self, k: usize, car: Car, l: &Loaded) -> Result<(), InputError> {
        let at = |key: &str| format!("manoeuvres[{}].{key}", k + 1);
        self.new_vehicle_id(&at("vehicle_id"), car.id, l)?;
        if l.vtypes.iter().any(|t| t.id == car.vehicle_type) {
            return Ok(());
        }
        let ids: Vec<String> = l.vtypes.iter().map(|t| t.id.clone()).collect();
        Err(self.fail(
            &at("vehicle_type"),
            format!(
                "no vType {:?} in the SUMO files of {} (it has {})",
                car.vehicle_type,
                self.config.display(),
                list(&ids)
            ),
        ))
    }

    /// The platoon's lane when manoeuvre k starts: `sumo.lane`, or the last lane change before.
    fn platoon_lane_at(&self, k: usize) -> (u32, String) {
        let all = &self.scenario.sections.manoeuvres;
        let t = all[k].start_s();
        let changes = all.iter().enumerate().filter_map(|(j, m)| {
            let lane = m.spec().network().moves_platoon_to?;
            (m.start_s() < t).then_some((m.start_s(), j, lane))
        });
        match changes.max_by(|a, b| a.0.total_cmp(&b.0)) {
            Some((_, j, lane)) => (lane, format!("after manoeuvres[{}]", j + 1)),
            None => (self.sumo.lane, "sumo.lane".to_string()),
        }
    }

    /// A manoeuvre's lane means something: a joiner and a cut-in car come from the lane beside
    /// the platoon's; a leave and a lane change go to a lane that is not the platoon's.
    fn lane_meant(&self, k: usize, used: LaneUse) -> Result<(), InputError> {
        let (own, source) = self.platoon_lane_at(k);
        let key = format!("manoeuvres[{}].{}", k + 1, used.key);
        let lane = used.lane;
        match used.meant {
            LaneMeant::Beside(who) if lane.abs_diff(own) != 1 => Err(self.fail(
                &key,
                format!(
                    "lane {lane} is not beside the platoon's lane {own} ({source}): a {who} changes into the gap from the next lane"
                ),
            )),
            LaneMeant::Away if lane == own => Err(self.fail(
                &key,
                format!("lane {lane} is the platoon's own lane ({source}): name another"),
            )),
            LaneMeant::Beside(_) | LaneMeant::Away => Ok(()),
        }
    }

    /// A leave's exit edge is in the network and a car on the platoon's route can reach it.
    fn exit_edge(&self, key: &str, edge: &str, l: &Loaded) -> Result<(), InputError> {
        if !l.edges.iter().any(|e| e == edge) {
            return Err(self.fail(
                key,
                format!(
                    "no edge {edge:?} in the network of {} (it has {})",
                    self.config.display(),
                    list(&l.edges)
                ),
            ));
        }
        if !l.reachable_exits.iter().any(|e| e == edge) {
            return Err(self.fail(
                key,
                format!(
                    "edge {edge:?} cannot be reached from any edge of route {:?} by a {:?} car",
                    self.sumo.route, self.sumo.vehicle_type
                ),
            ));
        }
        Ok(())
    }

    /// A cut-in car's id is no vehicle's or trip's of the route files, and no flow will give it.
    fn new_vehicle_id(&self, key: &str, id: &str, l: &Loaded) -> Result<(), InputError> {
        if l.vehicles.iter().any(|v| v == id) {
            return Err(self.fail(
                key,
                format!("{id:?} is a vehicle of the route files: name a new car"),
            ));
        }
        let by_flow = l.flows.iter().find(|f| {
            id.strip_prefix(f.as_str())
                .and_then(|rest| rest.strip_prefix('.'))
                .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
        });
        if let Some(f) = by_flow {
            return Err(self.fail(
                key,
                format!("flow {f:?} names its vehicles {f}.0, {f}.1, ...: {id:?} may be one of them; name a car no flow names"),
            ));
        }
        Ok(())
    }

    /// The lane exists on the route's first edge, and every depart position (initial position plus
    /// offset) lies on it with the whole vehicle.
    pub fn start(&self, r: &RouteStart, car: &VType) -> Result<(), InputError> {
        let s = self.sumo;
        let Some(&lane_m) = r.lane_lengths_m.get(s.lane as usize) else {
            return Err(self.fail(
                "sumo.lane",
                format!(
                    "lane {} does not exist: edge {:?}, where route {:?} starts, has {} lane(s), indices 0..={}",
                    s.lane,
                    r.edge,
                    s.route,
                    r.lane_lengths_m.len(),
                    r.lane_lengths_m.len().saturating_sub(1)
                ),
            ));
        };
        for i in 0..=self.scenario.follower_count() {
            let x = self.scenario.initial(i)[0];
            let depart_m = x + s.position_offset_m;
            let fits = depart_m <= lane_m && depart_m - car.length_m >= 0.0;
            if !fits {
                return Err(self.fail(
                    "platoon.initial_position_m",
                    format!(
                        "vehicle {i} does not fit on lane {}_{}: its front at {x} m + sumo.position_offset_m = {} m is {depart_m} m, outside [{}, {lane_m}] m (vehicle length {} m, lane length {lane_m} m)",
                        r.edge, s.lane, s.position_offset_m, car.length_m, car.length_m
                    ),
                ));
            }
        }
        Ok(())
    }

    fn vtype<'l>(&self, l: &'l Loaded, key: &str, id: &str) -> Result<&'l VType, InputError> {
        l.vtypes.iter().find(|t| t.id == id).ok_or_else(|| {
            let ids: Vec<String> = l.vtypes.iter().map(|t| t.id.clone()).collect();
            self.fail(
                key,
                format!(
                    "no vType {id:?} in the SUMO files of {} (it has {})",
                    self.config.display(),
                    list(&ids)
                ),
            )
        })
    }

    /// `platoon.vehicle_length_m` equals the vType's length: gaps are SUMO's, desired gaps ours.
    fn length(&self, t: &VType, used_by: &str) -> Result<(), InputError> {
        let want = self.scenario.vehicles.length_m;
        if (t.length_m - want).abs() <= LENGTH_TOLERANCE_M {
            return Ok(());
        }
        Err(self.fail(
            "platoon.vehicle_length_m",
            format!(
                "is {want} m, but {}, the vType of {used_by}, is {} m long: SUMO measures the gaps with its length, so the platoon would settle {} m off the intended spacing; make them equal",
                t.name(),
                t.length_m,
                (t.length_m - want).abs()
            ),
        ))
    }
}

/// Ids for a message, at most `LIST_AT_MOST` of them.
fn list(ids: &[String]) -> String {
    const LIST_AT_MOST: usize = 20;
    if ids.is_empty() {
        return "none".into();
    }
    let shown: Vec<String> = ids
        .iter()
        .take(LIST_AT_MOST)
        .map(|i| format!("{i:?}"))
        .collect();
    match ids.len() - shown.len() {
        0 => shown.join(", "),
        more => format!("{}, and {more} more", shown.join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario() -> Scenario {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        Scenario::load(&root.join("sumo_scenarios/paper_straight/eps_0_1.toml")).unwrap()
    }

    fn car(id: &str, length_m: f64, min_gap_m: f64) -> VType {
        VType {
            id: id.into(),
            length_m,
            min_gap_m,
            file: "cars.rou.xml".into(),
        }
    }

    fn loaded(types: Vec<VType>) -> Loaded {
        Loaded {
            routes: vec!["platoon_route".into()],
            vtypes: types,
            ..Loaded::default()
        }
    }

    #[test]
    fn a_cut_in_id_that_a_flow_or_a_vehicle_of_the_route_files_may_use_is_refused() {
        let mut l = loaded(vec![]);
        l.flows = vec!["bg_through".into()];
        l.vehicles = vec!["v0".into()];
        let key = "manoeuvres[1].vehicle_id";
        let e = run(sumo_section(), false, |c| {
            c.new_vehicle_id(key, "bg_through.5", &l)
        });
        let e = e.unwrap_err();
        assert_eq!(e.key, key);
        assert!(e.reason.contains("flow \"bg_through\""), "{e}");
        assert!(run(sumo_section(), false, |c| c.new_vehicle_id(key, "v0", &l)).is_err());
        for free in [
            "bg_through",
            "bg_through.",
            "bg_through.x",
            "bg_through_5",
            "cutter",
        ] {
            let ok = run(sumo_section(), false, |c| c.new_vehicle_id(key, free, &l));
            assert!(ok.is_ok(), "{free}");
        }
    }

    #[test]
    fn an_exit_edge_must_be_in_the_network_and_reachable() {
        let mut l = loaded(vec![]);
        l.edges = vec!["main".into(), "off".into(), "island".into()];
        l.reachable_exits = vec!["off".into()];
        let key = "manoeuvres[1].exit_edge";
        assert!(run(sumo_section(), false, |c| c.exit_edge(key, "off", &l)).is_ok());
        let e = run(sumo_section(), false, |c| c.exit_edge(key, "nowhere", &l)).unwrap_err();
        assert!(e.reason.contains("no edge \"nowhere\""), "{e}");
        let e = run(sumo_section(), false, |c| c.exit_edge(key, "island", &l)).unwrap_err();
        assert!(e.reason.contains("cannot be reached"), "{e}");
    }

    fn run<T>(sumo: SumoSection, uses_cc: bool, f: impl Fn(&Check) -> T) -> T {
        let s = scenario();
        let check = Check {
            scenario: &s,
            sumo: &sumo,
            config: Path::new("x.sumocfg"),
            uses_cc,
        };
        f(&check)
    }

    fn sumo_section() -> SumoSection {
        scenario().sections.sumo.unwrap()
    }

    #[test]
    fn a_length_within_the_tolerance_passes_and_beyond_it_is_refused() {
        let ok = loaded(vec![car("platoon_car", 4.0 + 5e-10, 0.0)]);
        assert!(run(sumo_section(), false, |c| c.loaded(&ok).is_ok()));
        let off = loaded(vec![car("platoon_car", 4.0 + 2e-9, 0.0)]);
        let e = run(sumo_section(), false, |c| c.loaded(&off).unwrap_err());
        assert_eq!(e.key, "platoon.vehicle_length_m");
        assert!(e.reason.contains("cars.rou.xml"), "{e}");
    }

    #[test]
    fn the_cc_vtype_is_checked_only_when_a_follower_uses_it() {
        let mut sumo = sumo_section();
        sumo.cc_vehicle_type = Some("cc_car".into());
        let l = loaded(vec![car("platoon_car", 4.0, 2.5), car("cc_car", 4.0, 1.0)]);
        assert!(run(sumo.clone(), false, |c| c.loaded(&l).is_ok()));
        let e = run(sumo.clone(), true, |c| c.loaded(&l).unwrap_err());
        assert_eq!(e.key, "sumo.cc_vehicle_type");
        let l = loaded(vec![car("platoon_car", 4.0, 2.5)]);
        let e = run(sumo, true, |c| c.loaded(&l).unwrap_err());
        assert_eq!(e.key, "sumo.cc_vehicle_type");
        assert!(e.reason.contains("\"platoon_car\""), "{e}");
    }

    #[test]
    fn an_unknown_route_is_named_with_the_known_ones() {
        let mut sumo = sumo_section();
        sumo.route = "r2".into();
        let l = loaded(vec![car("platoon_car", 4.0, 0.0)]);
        let e = run(sumo, false, |c| c.loaded(&l).unwrap_err());
        assert_eq!(e.key, "sumo.route");
        assert!(e.reason.contains("\"platoon_route\""), "{e}");
    }

    #[test]
    fn depart_positions_must_put_each_whole_vehicle_on_the_lane() {
        // Positions run from 14.8 m (last follower) to 80 m (leader); the offset is 20 m.
        let c4 = car("platoon_car", 4.0, 0.0);
        let start = |lane_m: f64| RouteStart {
            edge: "e0".into(),
            lane_lengths_m: vec![lane_m],
        };
        assert!(run(sumo_section(), false, |c| c
            .start(&start(100.0), &c4)
            .is_ok()));
        let e = run(sumo_section(), false, |c| {
            c.start(&start(99.9), &c4).unwrap_err()
        });
        assert_eq!(e.key, "platoon.initial_position_m");
        assert!(e.reason.contains("sumo.position_offset_m"), "{e}");
        let mut sumo = sumo_section();
        sumo.position_offset_m = -10.9;
        let e = run(sumo, false, |c| c.start(&start(100.0), &c4).unwrap_err());
        assert!(e.reason.contains("vehicle 8"), "{e}");
        let mut sumo = sumo_section();
        sumo.lane = 1;
        let e = run(sumo, false, |c| c.start(&start(100.0), &c4).unwrap_err());
        assert_eq!(e.key, "sumo.lane");
    }
}
