//! Scenarios: the TOML file, validated once at the edge into a ready-to-run description.

pub mod file;
pub mod fleet;
pub mod realism;
pub mod recording;
pub mod streams;
pub mod tuning;
mod validate;

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::core::acc::{Acc, AccParams};
use crate::core::anti_windup::ForceLimits;
use crate::core::controller::LawKind;
use crate::core::degraded_cacc::{DegradedCacc, DegradedCaccParams};
use crate::core::dsc::DscGains;
use crate::core::eso::EsoGains;
use crate::core::et_eso_dsc::{ActuatorModel, EtEsoDsc};
use crate::core::leader::{LeaderDrive, Sin2Pulse};
use crate::core::linear::{Linear, LinearGains};
use crate::core::lower_level::NominalVehicle;
use crate::core::path_cacc::{PathCacc, PathCaccParams};
use crate::core::plant::{Disturbance, FollowerParams, State};
use crate::core::ploeg::{Ploeg, PloegParams};
use crate::core::upper_level::{AccelLaw, UpperLaw};
use crate::core::{AnyController, Controller, V2vUse};
use crate::error::InputError;
use crate::onboard::radio::Reception;
use crate::onboard::Onboard;
use crate::record::trace::FollowerRecord;
pub use file::{CcModel, ControllerSection, LeaderSection, ScenarioFile, V2vAccel};
pub use fleet::Fleet;
pub use realism::Realism;

/// One follower as the world sees it: hidden parameters and initial state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerSpec {
    pub params: FollowerParams,
    pub initial: State,
    /// r_i, front-to-front, m.
    pub spacing_m: f64,
    /// The follower's law: the default or its override.
    pub law: ControllerSection,
}

/// How the leader moves.
#[derive(Debug, Clone, PartialEq)]
pub enum LeaderSpec {
    /// eq. Model0 with inertial delay and manoeuvres, integrated by the world.
    Virtual {
        inertial_delay_s: f64,
        pulses: Vec<Sin2Pulse>,
    },
    /// eq. Model0 driven through a recorded drive, integrated by the world.
    Recorded {
        inertial_delay_s: f64,
        drive: crate::core::leader::LeaderDrive,
        /// The CSV and the SHA-256 of its bytes.
        file: PathBuf,
        sha256: String,
    },
    /// A SUMO vehicle driven by SUMO.
    Sumo { vehicle_id: String },
}

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub path: PathBuf,
    pub file: ScenarioFile,
    pub control_period_s: f64,
    pub plant_substeps: u32,
    /// Number of control periods; steps 0..=steps are recorded.
    pub steps: u64,
    pub leader: LeaderSpec,
    pub leader_initial: State,
    pub followers: Vec<FollowerSpec>,
    pub vehicle_length_m: f64,
    /// Whether the leader broadcasts over V2V.
    pub leader_broadcasts: bool,
    /// The vehicle the lower-level force step assumes.
    pub nominal: NominalVehicle,
    /// A command's |force_n| / mass beyond which the world refuses it, m/s^2.
    pub max_accel_mps2: f64,
    /// The `[comparison.laws]` entry every follower runs, when one was chosen (`--law`).
    pub law_name: Option<String>,
    /// Actuators, sensors, radio and controller faults.
    pub realism: Realism,
    /// Its name in a fleet file; None for a lone platoon.
    pub platoon: Option<String>,
    /// The fleet file's name, for a platoon of one.
    pub fleet: Option<String>,
}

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
        if let Ok(t) = text.parse::<toml::Table>() {
            validate::check_v2v_accel(path, &t)?;
        }
        let file: ScenarioFile = toml::from_str(text).map_err(|e| {
            if text.parse::<toml::Table>().is_ok_and(|t| t.contains_key("platoons")) {
                return InputError::new(
                    path,
                    "platoons",
                    "this is a fleet file; this command takes one platoon's scenario (`platoon sim` and `platoon run` take fleets)",
                );
            }
            InputError::from_toml(path, text, &e)
        })?;
        validate::check(path, &file)?;
        let realism = realism::check(&validate::Check::new(path), &file)?;
        let leader = leader_spec(path, &file)?;
        Ok(Self::build(path, file, realism, leader))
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
            control_period_s: run.control_period_s,
            plant_substeps: validate::substeps(run).expect("validated"),
            steps: (run.duration_s / run.control_period_s).round() as u64,
            leader,
            leader_initial,
            followers,
            vehicle_length_m: p.vehicle_length_m,
            leader_broadcasts: file.leader.broadcasts(),
            nominal: nominal_vehicle(&file),
            max_accel_mps2: file
                .vehicles
                .max_accel_mps2
                .unwrap_or(file::DEFAULT_MAX_ACCEL_MPS2),
            law_name: None,
            realism,
            platoon: None,
            fleet: None,
            file,
        }
    }

    /// The scenario's folder, against which its relative paths resolve.
    pub fn dir(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new("."))
    }

    /// One fresh controller per follower; None for a follower whose law runs inside the world (sumo_cc).
    pub fn controllers(&self) -> Vec<Option<AnyController>> {
        self.followers
            .iter()
            .map(|f| self.controller(&f.law, f.spacing_m - self.vehicle_length_m))
            .collect()
    }

    /// Every follower as its transport hosts it: the controller with its radio receiver and
    /// fault schedule; None for a follower whose law runs inside the world (sumo_cc).
    pub fn onboard(&self) -> Vec<Option<Onboard>> {
        let shared = std::sync::Arc::new(self.clone());
        self.controllers()
            .into_iter()
            .enumerate()
            .map(|(i, c)| {
                c.map(|c| {
                    let reception = self.reception(i + 1, c.v2v_use());
                    Onboard::new(c, reception, self.realism.faults[i].clone(), self.nominal)
                        .with_tuning(
                            tuning::Tuner::new(shared.clone(), i + 1),
                            self.scheduled_edits(i + 1),
                        )
                })
            })
            .collect()
    }

    /// Follower `i`'s `[[gain_edits]]` as (step, gain, value).
    pub fn scheduled_edits(&self, i: usize) -> Vec<(u64, crate::core::Gain, f64)> {
        self.file
            .gain_edits
            .iter()
            .filter(|e| e.follower == i)
            .map(|e| (e.step, e.gain, e.value))
            .collect()
    }

    /// Follower `i`'s radio receiver for a law reading `v2v`.
    pub fn reception(&self, i: usize, v2v: V2vUse) -> Reception {
        Reception::new(
            self.realism.radio.as_ref(),
            self.file.run.seed,
            i as u32,
            v2v,
        )
    }

    pub(crate) fn controller(
        &self,
        law: &ControllerSection,
        desired_gap_m: f64,
    ) -> Option<AnyController> {
        let t = self.control_period_s;
        let which = v2v_accel(law);
        let upper =
            |l| AnyController::Accel(AccelLaw::new(l, self.nominal, t).with_v2v_accel(which));
        Some(match *law {
            ControllerSection::EtEsoDsc {
                k1,
                k2,
                k3,
                kappa1,
                kappa2,
                l,
                b_hat,
                h1,
                h2,
                trigger_threshold_n,
                discretisation,
                actuator,
            } => AnyController::EtEsoDsc(EtEsoDsc::new(
                EsoGains {
                    l,
                    b_hat,
                    m_threshold: trigger_threshold_n,
                    t,
                    discretisation,
                },
                DscGains {
                    k1,
                    k2,
                    k3,
                    kappa1,
                    kappa2,
                    h1,
                    h2,
                    b_hat,
                    t,
                    discretisation,
                },
                desired_gap_m,
                self.nominal,
                actuator.map_or_else(ActuatorModel::default, |a| law_actuator(&a, t)),
            )),
            ControllerSection::Linear { kp, kv, ka, kd } => AnyController::Linear(Linear::new(
                LinearGains { kp, kv, ka, kd },
                desired_gap_m,
                self.nominal,
            )),
            ControllerSection::Acc {
                time_gap_s,
                lambda_per_s,
                standstill_gap_m,
            } => upper(UpperLaw::Acc(Acc::new(AccParams {
                time_gap_s,
                lambda_per_s,
                standstill_gap_m,
            }))),
            ControllerSection::PathCacc {
                c1,
                xi,
                omega_n_rad_per_s,
                ..
            } => upper(UpperLaw::PathCacc(PathCacc::new(PathCaccParams {
                c1,
                xi,
                omega_n_rad_per_s,
                desired_gap_m,
            }))),
            ControllerSection::Ploeg { .. } => upper(UpperLaw::Ploeg(Ploeg::new(
                ploeg_params(law).expect("a Ploeg law"),
            ))),
            ControllerSection::DegradedCacc {
                v2v_timeout_s,
                estimator_time_constant_s,
                ..
            } => upper(UpperLaw::DegradedCacc(DegradedCacc::new(
                DegradedCaccParams {
                    ploeg: ploeg_params(law).expect("a Ploeg law"),
                    v2v_timeout_steps: (v2v_timeout_s / t).round() as u64,
                    estimator_time_constant_s,
                },
            ))),
            ControllerSection::SumoCc { .. } => return None,
        })
    }

    /// The same scenario with `law` as every follower's law (no overrides), validated again.
    pub fn with_law(&self, law: ControllerSection) -> Result<Scenario, InputError> {
        let mut file = self.file.clone();
        file.controller = law;
        file.controller_override.clear();
        validate::check(&self.path, &file)?;
        let realism = realism::check(&validate::Check::new(&self.path), &file)?;
        Ok(Self::build(&self.path, file, realism, self.leader.clone()))
    }

    /// The same scenario with `edits` (recorded in `source`) added to its `[[gain_edits]]`, validated again.
    pub fn with_gain_edits(
        &self,
        edits: &[tuning::GainEditSpec],
        source: &Path,
    ) -> Result<Scenario, InputError> {
        let mut file = self.file.clone();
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

    /// The law named `name` in `[comparison.laws]`.
    pub fn comparison_law(&self, name: &str) -> Result<ControllerSection, InputError> {
        let laws = self.file.comparison.as_ref().map(|c| &c.laws);
        laws.and_then(|l| l.get(name)).copied().ok_or_else(|| {
            let known = laws.map_or_else(
                || "the file has no [comparison.laws]".to_string(),
                |l| {
                    format!(
                        "it names {}",
                        l.keys().cloned().collect::<Vec<_>>().join(", ")
                    )
                },
            );
            InputError::new(
                &self.path,
                format!("comparison.laws.{name}"),
                format!("no such law: {known}"),
            )
        })
    }

    /// The scenario table follower `i`'s law comes from, e.g. `controller_override[2].law`.
    pub fn law_key(&self, i: usize) -> String {
        if let Some(name) = &self.law_name {
            return format!("comparison.laws.{name}");
        }
        self.file
            .controller_override
            .iter()
            .rposition(|o| o.followers.contains(&i))
            .map_or("controller".into(), |k| {
                format!("controller_override[{}].law", k + 1)
            })
    }

    /// Whether any follower's law reads V2V: then every vehicle broadcasts.
    pub fn radio_on(&self) -> bool {
        self.followers
            .iter()
            .any(|f| v2v_use(&f.law) != V2vUse::None)
    }

    /// The scenario key of the first law that only SUMO can run (`sumo_cc`), if any.
    pub fn sumo_only_law(&self) -> Option<String> {
        let i = self
            .followers
            .iter()
            .position(|f| matches!(f.law, ControllerSection::SumoCc { .. }))?;
        Some(format!("{}.kind", self.law_key(i + 1)))
    }

    /// What the recorder needs of each follower.
    pub fn recorded(&self) -> Vec<FollowerRecord> {
        let controllers = self.controllers();
        let in_world = crate::world::in_world::cc_followers(self);
        self.followers
            .iter()
            .enumerate()
            .map(|(i, f)| FollowerRecord {
                law: law_kind(&f.law),
                b_hat: match f.law {
                    ControllerSection::EtEsoDsc { b_hat, .. } => Some(b_hat),
                    _ => None,
                },
                constant_gap_m: f.spacing_m - self.vehicle_length_m,
                spacing: controllers[i].as_ref().map_or_else(
                    || {
                        let cc = in_world.iter().find(|c| c.follower == i + 1);
                        cc.expect("a follower without a controller runs inside the world")
                            .spacing
                    },
                    |c| c.spacing(),
                ),
            })
            .collect()
    }

    /// A digest of everything that shapes the controllers and the plants: the scenario file as
    /// parsed (without its description and objectives), the chosen comparison law and this
    /// program's version. 16 hex digits of SHA-256; equal on every host that runs the same run.
    pub fn fingerprint(&self) -> String {
        use sha2::Digest;
        let mut file = serde_json::to_value(&self.file).expect("a parsed scenario serialises");
        if let Some(map) = file.as_object_mut() {
            map.remove("description");
            map.remove("objectives");
            map.remove("sweep");
            if let LeaderSpec::Recorded { sha256, .. } = &self.leader {
                map.insert("recording_sha256".into(), sha256.clone().into());
            }
        }
        let shaping = serde_json::json!({
            "program": env!("CARGO_PKG_VERSION"),
            "law": self.law_name,
            "scenario": file,
        });
        let digest = sha2::Sha256::digest(shaping.to_string().as_bytes());
        hex::encode(&digest[..8])
    }

    /// Vehicle `v`'s initial state (0: the leader), with any random initial errors drawn.
    pub fn initial(&self, v: usize) -> State {
        match v {
            0 => self.leader_initial,
            i => self.followers[i - 1].initial,
        }
    }

    /// Vehicle `v`'s SUMO id (0: a virtual leader's): `leader`, `f1`, ..., prefixed `<platoon>.` in a fleet.
    pub fn vehicle_id(&self, v: usize) -> String {
        let prefix = self
            .platoon
            .as_ref()
            .map(|p| format!("{p}."))
            .unwrap_or_default();
        match v {
            0 => format!("{prefix}leader"),
            i => format!("{prefix}f{i}"),
        }
    }

    /// Number of followers.
    pub fn follower_count(&self) -> usize {
        self.followers.len()
    }
}

/// The kind of a law section.
/// The law's actuator model from a validated `[controller.actuator]`.
fn law_actuator(a: &file::LawActuatorSection, period_s: f64) -> ActuatorModel {
    ActuatorModel {
        limits: a
            .max_traction_n
            .zip(a.max_braking_n)
            .map(|(t, b)| ForceLimits {
                max_traction_n: t,
                max_braking_n: b,
            }),
        delay_periods: (a.input_delay_s / period_s).round() as usize,
        predictor: a.predictor,
    }
}

pub fn law_kind(law: &ControllerSection) -> LawKind {
    match law {
        ControllerSection::EtEsoDsc { .. } => LawKind::EtEsoDsc,
        ControllerSection::Linear { .. } => LawKind::Linear,
        ControllerSection::Acc { .. } => LawKind::Acc,
        ControllerSection::PathCacc { .. } => LawKind::PathCacc,
        ControllerSection::Ploeg { .. } => LawKind::Ploeg,
        ControllerSection::DegradedCacc { .. } => LawKind::DegradedCacc,
        ControllerSection::SumoCc { .. } => LawKind::SumoCc,
    }
}

/// Which broadcasts a law section reads.
pub fn v2v_use(law: &ControllerSection) -> V2vUse {
    match law {
        ControllerSection::EtEsoDsc { .. } | ControllerSection::Acc { .. } => V2vUse::None,
        ControllerSection::Linear { .. }
        | ControllerSection::Ploeg { .. }
        | ControllerSection::DegradedCacc { .. } => V2vUse::Predecessor,
        ControllerSection::PathCacc { .. } => V2vUse::PredecessorAndLeader,
        ControllerSection::SumoCc { model, .. } => match model {
            CcModel::Acc => V2vUse::None,
            CcModel::Ploeg => V2vUse::Predecessor,
            CcModel::PathCacc => V2vUse::PredecessorAndLeader,
        },
    }
}

/// Which broadcast acceleration a law section feeds forward (`desired` for laws without the key).
pub fn v2v_accel(law: &ControllerSection) -> V2vAccel {
    match *law {
        ControllerSection::PathCacc { v2v_accel, .. }
        | ControllerSection::Ploeg { v2v_accel, .. }
        | ControllerSection::DegradedCacc { v2v_accel, .. }
        | ControllerSection::SumoCc { v2v_accel, .. } => v2v_accel,
        _ => V2vAccel::Desired,
    }
}

/// The Ploeg gains of a Ploeg or degraded-CACC law.
pub(crate) fn ploeg_params(law: &ControllerSection) -> Option<PloegParams> {
    match *law {
        ControllerSection::Ploeg {
            time_gap_s,
            kp,
            kd,
            standstill_gap_m,
            ..
        }
        | ControllerSection::DegradedCacc {
            time_gap_s,
            kp,
            kd,
            standstill_gap_m,
            ..
        } => Some(PloegParams {
            time_gap_s,
            kp,
            kd,
            standstill_gap_m,
        }),
        _ => None,
    }
}

/// Follower i's law (1-based): its override, or the default.
pub(crate) fn law_of(file: &ScenarioFile, i: usize) -> ControllerSection {
    file.controller_override
        .iter()
        .rev()
        .find(|o| o.followers.contains(&i))
        .map_or(file.controller, |o| o.law)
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
