//! Scenarios: the TOML file, validated once at the edge into a ready-to-run description.

pub mod file;
mod validate;

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::core::dsc::DscGains;
use crate::core::eso::EsoGains;
use crate::core::et_eso_dsc::EtEsoDsc;
use crate::core::leader::Sin2Pulse;
use crate::core::linear::{Linear, LinearGains};
use crate::core::plant::{Disturbance, FollowerParams, State};
use crate::core::AnyController;
use crate::error::InputError;
pub use file::{ControllerSection, LeaderSection, ScenarioFile};

/// One follower as the world sees it: hidden parameters and initial state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerSpec {
    pub params: FollowerParams,
    pub initial: State,
    /// r_i, front-to-front, m.
    pub spacing_m: f64,
}

/// How the leader moves.
#[derive(Debug, Clone, PartialEq)]
pub enum LeaderSpec {
    /// eq. Model0 with inertial delay and manoeuvres, integrated by the world.
    Virtual {
        inertial_delay_s: f64,
        pulses: Vec<Sin2Pulse>,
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
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::new(path, "(file)", format!("cannot read: {e}")))?;
        Self::parse(path, &text)
    }

    /// Validates scenario text as if read from `path`.
    pub fn parse(path: &Path, text: &str) -> Result<Self, InputError> {
        let file: ScenarioFile =
            toml::from_str(text).map_err(|e| InputError::from_toml(path, text, &e))?;
        validate::check(path, &file)?;
        Ok(Self::build(path, file))
    }

    fn build(path: &Path, file: ScenarioFile) -> Self {
        let p = &file.platoon;
        let run = &file.run;
        let state = |i: usize| {
            State::new(
                p.initial_position_m[i],
                p.initial_speed_mps[i],
                p.initial_accel_mps2[i],
            )
        };
        let params = draw_params(&file);
        let followers = (0..p.followers)
            .map(|i| FollowerSpec {
                params: params[i],
                initial: state(i + 1),
                spacing_m: spacing(p, i),
            })
            .collect();
        let leader = match &file.leader {
            LeaderSection::Virtual {
                inertial_delay_s,
                manoeuvres,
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
            LeaderSection::Sumo { vehicle_id } => LeaderSpec::Sumo {
                vehicle_id: vehicle_id.clone(),
            },
        };
        Self {
            path: path.to_path_buf(),
            control_period_s: run.control_period_s,
            plant_substeps: validate::substeps(run).expect("validated"),
            steps: (run.duration_s / run.control_period_s).round() as u64,
            leader,
            leader_initial: state(0),
            followers,
            vehicle_length_m: p.vehicle_length_m,
            file,
        }
    }

    /// The scenario's folder, against which its relative paths resolve.
    pub fn dir(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new("."))
    }

    /// One fresh controller per follower.
    pub fn controllers(&self) -> Vec<AnyController> {
        let t = self.control_period_s;
        self.followers
            .iter()
            .map(|f| {
                let desired_gap_m = f.spacing_m - self.vehicle_length_m;
                match self.file.controller {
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
                    } => AnyController::EtEsoDsc(EtEsoDsc::new(
                        EsoGains {
                            l,
                            b_hat,
                            m_threshold: trigger_threshold_n,
                            t,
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
                        },
                        desired_gap_m,
                    )),
                    ControllerSection::Linear { kp, kv, ka, kd } => AnyController::Linear(
                        Linear::new(LinearGains { kp, kv, ka, kd }, desired_gap_m),
                    ),
                }
            })
            .collect()
    }

    /// The ESO's b_hat, when the controller has one; the recorder uses it to report q.
    pub fn b_hat(&self) -> Option<f64> {
        match self.file.controller {
            ControllerSection::EtEsoDsc { b_hat, .. } => Some(b_hat),
            ControllerSection::Linear { .. } => None,
        }
    }

    /// Number of followers.
    pub fn follower_count(&self) -> usize {
        self.followers.len()
    }
}

fn spacing(p: &file::PlatoonSection, i: usize) -> f64 {
    p.spacing_per_follower_m
        .as_ref()
        .map_or(p.spacing_m, |s| s[i])
}

/// Every follower's true parameters: given, or drawn uniformly in the bounds by the seeded RNG.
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
