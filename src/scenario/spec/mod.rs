//! A validated scenario as plain, typed descriptions: the followers, the leader, the realism, the
//! run's facts and the sections each reader takes as written. The parsed file stays private to
//! `scenario`. `scenario::load` builds it; `assemble` turns it into running parts.

pub mod realism;

use std::path::{Path, PathBuf};

use crate::core::leader::Sin2Pulse;
use crate::core::lower_level::NominalVehicle;
use crate::core::plant::{FollowerParams, State};
use crate::core::LawSpec;
use crate::core::{Gain, V2vUse};
use crate::error::InputError;
use crate::scenario::file::manoeuvre::ManoeuvreSection;
use crate::scenario::file::{
    ComparisonSection, ControllerOverride, ObjectivesSection, ScenarioFile, SumoSection,
    SweepSection, VehicleSection,
};
use crate::scenario::law::law_table;
use realism::Realism;

/// One follower as the world sees it: hidden parameters and initial state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerSpec {
    pub params: FollowerParams,
    pub initial: State,
    /// r_i, front-to-front, m.
    pub spacing_m: f64,
    /// The follower's law: the default or its override.
    pub law: LawSpec,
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
    /// The file's `name`: its run folders, Zenoh keys and reports are named after it.
    pub name: String,
    pub run: RunFacts,
    pub control_period_s: f64,
    /// Number of control periods; steps 0..=steps are recorded.
    pub steps: u64,
    pub leader: LeaderSpec,
    pub leader_initial: State,
    pub followers: Vec<FollowerSpec>,
    pub vehicles: Vehicles,
    /// Whether the leader broadcasts over V2V.
    pub leader_broadcasts: bool,
    /// The `[comparison.laws]` entry every follower runs, when one was chosen (`--law`).
    pub law_name: Option<String>,
    /// Actuators, sensors, radio and controller faults.
    pub realism: Realism,
    /// Its name in a fleet file; None for a lone platoon.
    pub platoon: Option<String>,
    /// The fleet file's name, for a platoon of one.
    pub fleet: Option<String>,
    /// The world step at which a fleet's platoon enters (`depart_s`); 0 for a lone platoon. Its
    /// own steps, times and windows count from there.
    pub depart_step: u64,
    pub sections: Sections,
    /// The file as parsed, for the fingerprint and for validating a changed copy.
    pub(in crate::scenario) source: ScenarioFile,
}

/// `[run]` beside the control clock: the seed and the plant's clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunFacts {
    /// Where every seeded draw starts: parameters, initial errors, sensors, radio.
    pub seed: u64,
    pub duration_s: f64,
    /// The plant's integration step as written, s.
    pub plant_step_s: f64,
    /// Plant integration steps per control period.
    pub plant_substeps: u32,
}

/// What every car shares, and the bounds the followers' parameters come from.
#[derive(Debug, Clone)]
pub struct Vehicles {
    /// `platoon.vehicle_length_m`, m.
    pub length_m: f64,
    /// The vehicle the lower-level force step assumes.
    pub nominal: NominalVehicle,
    /// A command's |force_n| / mass beyond which the world refuses it, m/s^2.
    pub max_accel_mps2: f64,
    /// `[vehicles]` as written: the bounds of the seeded draws (or the given cars).
    pub bounds: VehicleSection,
}

/// The file's sections that reach their one reader as written: the laws as declared (design
/// tunes `[controller]`), the summary's objectives, the SUMO world's entry, the manoeuvres and
/// the default grid of `platoon sweep`.
#[derive(Debug, Clone)]
pub struct Sections {
    /// `[controller]`: every follower's law unless overridden.
    pub controller: LawSpec,
    /// `[[controller_override]]`: followers that run another law.
    pub controller_override: Vec<ControllerOverride>,
    /// `[comparison]`: the laws `platoon compare` may name.
    pub comparison: Option<ComparisonSection>,
    pub objectives: ObjectivesSection,
    /// `[sumo]`: how the platoon enters the SUMO network; a SUMO run needs it.
    pub sumo: Option<SumoSection>,
    /// `[[manoeuvres]]`: changes of the platoon during the run (SUMO only).
    pub manoeuvres: Vec<ManoeuvreSection>,
    /// `[sweep]` [default: empty].
    pub sweep: SweepSection,
}

impl Scenario {
    /// The scenario's folder, against which its relative paths resolve.
    pub fn dir(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new("."))
    }

    /// Follower `i`'s `[[gain_edits]]` as (step, gain, value).
    pub fn scheduled_edits(&self, i: usize) -> Vec<(u64, Gain, f64)> {
        self.source
            .gain_edits
            .iter()
            .filter(|e| e.follower == i)
            .map(|e| (e.step, e.gain, e.value))
            .collect()
    }

    /// The law named `name` in `[comparison.laws]`.
    pub fn comparison_law(&self, name: &str) -> Result<LawSpec, InputError> {
        let laws = self.sections.comparison.as_ref().map(|c| &c.laws);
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
        law_table(&self.source, i)
    }

    /// Whether any follower's law reads V2V: then every vehicle broadcasts.
    pub fn radio_on(&self) -> bool {
        self.followers
            .iter()
            .any(|f| f.law.law().v2v_use() != V2vUse::None)
    }

    /// The scenario key of the first law that only SUMO can run (`sumo_cc`), if any.
    pub fn sumo_only_law(&self) -> Option<String> {
        let i = self.followers.iter().position(|f| f.law.in_world())?;
        Some(format!("{}.kind", self.law_key(i + 1)))
    }

    /// A digest of everything that shapes the controllers and the plants: the scenario file as
    /// parsed (without its description and objectives), the chosen comparison law and this
    /// program's version. 16 hex digits of SHA-256; equal on every host that runs the same run.
    pub fn fingerprint(&self) -> String {
        use sha2::Digest;
        let mut file = serde_json::to_value(&self.source).expect("a parsed scenario serialises");
        if let Some(map) = file.as_object_mut() {
            map.remove("description");
            map.remove("objectives");
            map.remove("sweep");
            if let LeaderSpec::Recorded { sha256, .. } = &self.leader {
                map.insert("recording_sha256".into(), sha256.clone().into());
            }
        }
        let mut shaping = serde_json::json!({
            "program": env!("CARGO_PKG_VERSION"),
            "law": self.law_name,
            "scenario": file,
        });
        if self.depart_step > 0 {
            shaping["depart_step"] = self.depart_step.into();
        }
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
