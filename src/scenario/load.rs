//! Reads a scenario file and validates it once, at the edge, into its description.

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::core::leader::{LeaderDrive, Sin2Pulse};
use crate::core::lower_level::NominalVehicle;
use crate::core::plant::{Disturbance, FollowerParams, RoadLoad, State};
use crate::core::LawSpec;
use crate::error::InputError;
use crate::scenario::file::{self, GainEditSpec, LeaderSection, ScenarioFile, VehicleSection};
use crate::scenario::law::law_of;
use crate::scenario::spec::realism::Realism;
use crate::scenario::spec::{FollowerSpec, LeaderSpec, RunFacts, Scenario, Sections, Vehicles};
use crate::scenario::{recording, streams, validate};

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::new(path, "(file)", format!("cannot read: {e}")))?;
        if text
            .parse::<toml::Table>()
            .is_ok_and(|t| t.contains_key("platoons"))
        {
            return Err(InputError::new(
                path,
                "platoons",
                "this is a fleet file; this command takes one platoon's scenario (`platoon sim` and `platoon run` take fleets)",
            ));
        }
        Self::parse(path, &text)
    }

    /// Validates scenario text as if read from `path`.
    pub fn parse(path: &Path, text: &str) -> Result<Self, InputError> {
        let mut resolved = None;
        if let Ok(mut t) = text.parse::<toml::Table>() {
            validate::check_v2v_accel(path, &t)?;
            if validate::bandwidths::resolve(path, &mut t)? {
                resolved = Some(t);
            }
        }
        let file: ScenarioFile = match resolved {
            Some(t) => t.try_into().map_err(|e: toml::de::Error| {
                InputError::new(path, "(document)", e.message().trim())
            })?,
            None => Self::read(path, text)?,
        };
        validate::check(path, &file)?;
        let realism = validate::realism::check(&validate::Check::new(path), &file)?;
        let leader = leader_spec(path, &file)?;
        Ok(Self::build(path, file, realism, leader))
    }

    fn read(path: &Path, text: &str) -> Result<ScenarioFile, InputError> {
        toml::from_str(text).map_err(|e| {
            if text.parse::<toml::Table>().is_ok_and(|t| t.contains_key("platoons")) {
                return InputError::new(
                    path,
                    "platoons",
                    "this is a fleet file; this command takes one platoon's scenario (`platoon sim` and `platoon run` take fleets)",
                );
            }
            InputError::from_toml(path, text, &e)
        })
    }

    fn build(path: &Path, file: ScenarioFile, realism: Realism, leader: LeaderSpec) -> Self {
        let p = &file.platoon;
        let run = &file.run;
        let initial = initial_states(&file);
        let state = |i: usize| initial[i];
        let params = draw_params(&file);
        let followers = (0..p.followers)
            .map(|i| FollowerSpec {
                params: params[i],
                initial: state(i + 1),
                spacing_m: spacing(p, i),
                law: law_of(&file, i + 1),
            })
            .collect();
        let mut leader_initial = state(0);
        if let LeaderSpec::Recorded {
            drive: LeaderDrive::Recorded { profile, start_s },
            ..
        } = &leader
        {
            leader_initial[1] = profile.speed(*start_s);
            leader_initial[2] = profile.accel(*start_s);
        }
        Self {
            path: path.to_path_buf(),
            name: file.name.clone(),
            run: RunFacts {
                seed: run.seed,
                duration_s: run.duration_s,
                plant_step_s: run.plant_step_s,
                plant_substeps: validate::substeps(run).expect("validated"),
            },
            control_period_s: run.control_period_s,
            steps: (run.duration_s / run.control_period_s).round() as u64,
            leader,
            leader_initial,
            followers,
            vehicles: Vehicles {
                length_m: p.vehicle_length_m,
                nominal: nominal_vehicle(&file),
                max_accel_mps2: file
                    .vehicles
                    .max_accel_mps2
                    .unwrap_or(file::DEFAULT_MAX_ACCEL_MPS2),
                bounds: file.vehicles.clone(),
            },
            leader_broadcasts: file.leader.broadcasts(),
            law_name: None,
            realism,
            platoon: None,
            fleet: None,
            depart_step: 0,
            sections: Sections {
                controller: file.controller,
                controller_override: file.controller_override.clone(),
                comparison: file.comparison.clone(),
                objectives: file.objectives.clone(),
                sumo: file.sumo.clone(),
                manoeuvres: file.manoeuvres.clone(),
                sweep: file.sweep.clone().unwrap_or_default(),
            },
            source: file,
        }
    }

    /// The same scenario with `law` as every follower's law (no overrides), validated again.
    pub fn with_law(&self, law: LawSpec) -> Result<Scenario, InputError> {
        let mut file = self.source.clone();
        file.controller = law;
        file.controller_override.clear();
        self.rebuilt(file)
    }

    /// `file` in place of this scenario's, validated again.
    fn rebuilt(&self, file: ScenarioFile) -> Result<Scenario, InputError> {
        validate::check(&self.path, &file)?;
        let realism = validate::realism::check(&validate::Check::new(&self.path), &file)?;
        Ok(Self::build(&self.path, file, realism, self.leader.clone()))
    }

    /// The same scenario drawn again from `seed` in the vehicle box `vehicles`, validated again.
    pub fn redrawn(&self, seed: u64, vehicles: &VehicleSection) -> Result<Scenario, InputError> {
        let mut file = self.source.clone();
        file.run.seed = seed;
        file.vehicles = vehicles.clone();
        let mut s = self.rebuilt(file)?;
        s.law_name = self.law_name.clone();
        Ok(s)
    }

    /// The same scenario under the safety supervisor: its `[supervisor]`, or an empty one.
    pub fn supervised(&self) -> Result<Scenario, InputError> {
        if self.source.supervisor.is_some() {
            return Ok(self.clone());
        }
        let mut file = self.source.clone();
        file.supervisor = Some(Default::default());
        let realism =
            validate::realism::check(&validate::Check::new(&self.path), &file).map_err(|e| {
                InputError {
                    reason: format!(
                        "{} (--supervisor adds [supervisor] with its defaults)",
                        e.reason
                    ),
                    ..e
                }
            })?;
        let mut s = Self::build(&self.path, file, realism, self.leader.clone());
        (s.law_name, s.platoon, s.fleet, s.depart_step) = (
            self.law_name.clone(),
            self.platoon.clone(),
            self.fleet.clone(),
            self.depart_step,
        );
        Ok(s)
    }

    /// The same scenario with `edits` (recorded in `source`) added to its `[[gain_edits]]`, validated again.
    pub fn with_gain_edits(
        &self,
        edits: &[GainEditSpec],
        source: &Path,
    ) -> Result<Scenario, InputError> {
        let mut file = self.source.clone();
        file.gain_edits.extend_from_slice(edits);
        validate::check(&self.path, &file).map_err(|e| {
            InputError::new(
                source,
                "gain_edits",
                format!("the scenario does not take these edits: {e}"),
            )
        })?;
        let mut s = Self::build(&self.path, file, self.realism.clone(), self.leader.clone());
        s.law_name = self.law_name.clone();
        Ok(s)
    }

    /// The same scenario with the `[comparison.laws]` entry `name` as every follower's law.
    pub fn with_comparison_law(&self, name: &str) -> Result<Scenario, InputError> {
        let mut s = self.with_law(self.comparison_law(name)?)?;
        s.law_name = Some(name.to_string());
        Ok(s)
    }
}

/// `[vehicles.nominal]`, or the middle of the bounds (the mean of given vehicles).
fn nominal_vehicle(file: &ScenarioFile) -> NominalVehicle {
    let v = &file.vehicles;
    if let Some(n) = v.nominal {
        return NominalVehicle {
            mass_kg: n.mass_kg,
            air_drag_kg_per_m: n.air_drag_kg_per_m,
            rolling_resistance: n.rolling_resistance,
        };
    }
    let mid = |b: [f64; 2]| 0.5 * (b[0] + b[1]);
    match &v.given {
        Some(g) => {
            let mean =
                |f: fn(&file::GivenVehicle) -> f64| g.iter().map(f).sum::<f64>() / g.len() as f64;
            NominalVehicle {
                mass_kg: mean(|g| g.mass_kg),
                air_drag_kg_per_m: mean(|g| g.air_drag_kg_per_m),
                rolling_resistance: mean(|g| g.rolling_resistance),
            }
        }
        None => NominalVehicle {
            mass_kg: mid(v.mass_kg),
            air_drag_kg_per_m: mid(v.air_drag_kg_per_m),
            rolling_resistance: mid(v.rolling_resistance),
        },
    }
}

fn spacing(p: &file::PlatoonSection, i: usize) -> f64 {
    p.spacing_per_follower_m
        .as_ref()
        .map_or(p.spacing_m, |s| s[i])
}

/// Every follower's true parameters: given, or drawn uniformly in the bounds by the seeded RNG.
/// Every vehicle's initial state, leader first, with the seeded random initial errors added.
fn initial_states(file: &ScenarioFile) -> Vec<State> {
    let p = &file.platoon;
    let mut states: Vec<State> = (0..=p.followers)
        .map(|i| {
            State::new(
                p.initial_position_m[i],
                p.initial_speed_mps[i],
                p.initial_accel_mps2[i],
            )
        })
        .collect();
    let Some(r) = &p.random_initial else {
        return states;
    };
    let mut shift_m = 0.0;
    for (i, s) in states.iter_mut().enumerate().skip(1) {
        let mut rng = streams::stream(
            file.run.seed,
            streams::Stream::Initial { follower: i as u32 },
        );
        let mut draw = |max: f64| {
            if max > 0.0 {
                rng.random_range(-max..=max)
            } else {
                0.0
            }
        };
        // e_i = p_(i-1) - p_i - r_i: moving p_i back by the draw (and everyone behind it) adds
        // exactly the draw to e_i.
        shift_m += draw(r.max_spacing_error_m);
        s[0] -= shift_m;
        s[1] += draw(r.max_speed_error_mps);
        s[2] += draw(r.max_accel_mps2);
    }
    states
}

fn draw_params(file: &ScenarioFile) -> Vec<FollowerParams> {
    let mut params = draw_cars(file);
    if let Some(r) = &file.vehicles.road_load {
        for (i, p) in params.iter_mut().enumerate() {
            p.road = draw_road_load(r, file.run.seed, i as u32 + 1);
        }
    }
    params
}

/// Follower `follower`'s road load, from its own stream (the cars' draws are unchanged).
fn draw_road_load(r: &file::RoadLoadBounds, seed: u64, follower: u32) -> RoadLoad {
    let mut rng = streams::stream(seed, streams::Stream::RoadLoad { follower });
    let mut draw = |b: [f64; 2]| {
        if b[0] == b[1] {
            b[0]
        } else {
            rng.random_range(b[0]..=b[1])
        }
    };
    RoadLoad {
        grade_sine: RoadLoad::grade_sine_of_percent(draw(r.grade_percent)),
        head_wind_mps: draw(r.head_wind_mps),
    }
}

fn draw_cars(file: &ScenarioFile) -> Vec<FollowerParams> {
    let v = &file.vehicles;
    if let Some(given) = &v.given {
        return given
            .iter()
            .map(|g| FollowerParams {
                m: g.mass_kg,
                c: g.air_drag_kg_per_m,
                mu: g.rolling_resistance,
                tau: g.inertial_delay_s,
                sigma: Disturbance {
                    l1: g.decay_amplitude_mps3,
                    l2: g.decay_rate_per_s,
                    l3: g.sine_amplitude_mps3,
                    l4: g.sine_freq_rad_per_s,
                },
                road: RoadLoad::NONE,
            })
            .collect();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(file.run.seed);
    let mut draw = |b: [f64; 2]| {
        if b[0] == b[1] {
            b[0]
        } else {
            rng.random_range(b[0]..=b[1])
        }
    };
    let d = &v.disturbance;
    (0..file.platoon.followers)
        .map(|_| FollowerParams {
            m: draw(v.mass_kg),
            c: draw(v.air_drag_kg_per_m),
            mu: draw(v.rolling_resistance),
            tau: draw(v.inertial_delay_s),
            sigma: Disturbance {
                l1: draw(d.decay_amplitude_mps3),
                l2: draw(d.decay_rate_per_s),
                l3: draw(d.sine_amplitude_mps3),
                l4: draw(d.sine_freq_rad_per_s),
            },
            road: RoadLoad::NONE,
        })
        .collect()
}

/// How the leader of a checked scenario file moves; a recorded drive is read and checked here.
fn leader_spec(path: &Path, file: &ScenarioFile) -> Result<LeaderSpec, InputError> {
    Ok(match &file.leader {
        LeaderSection::Virtual {
            inertial_delay_s,
            manoeuvres,
            ..
        } => LeaderSpec::Virtual {
            inertial_delay_s: *inertial_delay_s,
            pulses: manoeuvres
                .iter()
                .map(|m| Sin2Pulse {
                    start: m.start_s,
                    duration: m.duration_s,
                    peak: m.peak_accel_mps2,
                })
                .collect(),
        },
        LeaderSection::Recorded {
            file: csv,
            inertial_delay_s,
            start_s,
            ..
        } => {
            let r = recording::load(path, file, csv, *start_s)?;
            LeaderSpec::Recorded {
                inertial_delay_s: *inertial_delay_s,
                drive: r.drive,
                file: r.file,
                sha256: r.sha256,
            }
        }
        LeaderSection::Sumo { vehicle_id, .. } => LeaderSpec::Sumo {
            vehicle_id: vehicle_id.clone(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn real_car(seed: u64, road_load: bool) -> Scenario {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("sumo_scenarios/real_car/variants/road_load_monte_carlo_050ms.toml");
        let mut text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("seed = 2024\n") && text.contains("[vehicles.road_load]"));
        text = text.replace("seed = 2024\n", &format!("seed = {seed}\n"));
        if !road_load {
            let (a, b) = (
                text.find("[vehicles.road_load]").unwrap(),
                text.find("[leader]").unwrap(),
            );
            text.replace_range(a..b, "");
        }
        Scenario::parse(&path, &text).unwrap()
    }

    #[test]
    fn each_follower_draws_its_road_load_in_the_box_from_the_seed() {
        let (lo, hi) = (
            RoadLoad::grade_sine_of_percent(-4.0),
            RoadLoad::grade_sine_of_percent(4.0),
        );
        let roads =
            |s: &Scenario| -> Vec<RoadLoad> { s.followers.iter().map(|f| f.params.road).collect() };
        let a = roads(&real_car(7, true));
        assert!(a.iter().all(
            |r| (lo..=hi).contains(&r.grade_sine) && (-10.0..=10.0).contains(&r.head_wind_mps)
        ));
        assert!(
            a.windows(2).all(|w| w[0] != w[1]),
            "each follower draws its own: {a:?}"
        );
        assert_eq!(a, roads(&real_car(7, true)), "the same seed draws the same");
        assert_ne!(a, roads(&real_car(8, true)));
        // Over many seeds the draws reach near both ends of the box.
        let all: Vec<RoadLoad> = (1..40).flat_map(|s| roads(&real_car(s, true))).collect();
        let extreme = |f: fn(&RoadLoad) -> f64| {
            all.iter()
                .map(f)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                    (l.min(x), h.max(x))
                })
        };
        let (g, w) = (extreme(|r| r.grade_sine), extreme(|r| r.head_wind_mps));
        assert!(g.0 < 0.9 * lo && g.1 > 0.9 * hi, "{g:?}");
        assert!(w.0 < -9.0 && w.1 > 9.0, "{w:?}");
    }

    #[test]
    fn the_road_load_leaves_every_other_draw_as_it_was() {
        let (with, without) = (real_car(99, true), real_car(99, false));
        for (a, b) in with.followers.iter().zip(&without.followers) {
            assert_eq!(b.params.road, RoadLoad::NONE);
            assert_eq!(
                FollowerParams {
                    road: RoadLoad::NONE,
                    ..a.params
                },
                b.params
            );
            assert_eq!(a.initial, b.initial);
        }
    }
}
