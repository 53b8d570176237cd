//! One run of a sweep as sweep.csv holds it: one line per follower, with the run's settings,
//! seed, figures, objectives and status. Pure.

use serde::de::value::StrDeserializer;
use serde::de::IntoDeserializer;
use serde::Deserialize;

use crate::record::comfort::Comfort;
use crate::record::figures::{at_most, Figures};
use crate::record::Summary;

/// How a run ended.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, strum::IntoStaticStr,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case")]
pub enum Status {
    /// Ran to its end; every follower held delta and eps; no collision.
    Held,
    /// Ran to its end without a collision, but missed delta or eps.
    Violated,
    /// A collision or teleport.
    Collided,
    /// Stopped by an error (diverged plant, bad command, SUMO failure); `reason` says which.
    Failed,
}

impl Status {
    /// The status's serde name, as sweep.csv spells it.
    pub fn as_str(self) -> &'static str {
        self.into()
    }

    /// The status a serde name spells.
    fn parse(s: &str) -> Option<Self> {
        let name: StrDeserializer<'_, serde::de::value::Error> = s.into_deserializer();
        Self::deserialize(name).ok()
    }
}

/// One follower's figures in one run; None where the window held no sample.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FollowerRow {
    pub follower: u32,
    pub law: String,
    pub max_abs_error_m: Option<f64>,
    /// On each of the scenario's `objectives.windows_s`, in order.
    pub window_max_abs_error_m: Vec<Option<f64>>,
    pub settle_max_abs_error_m: Option<f64>,
    pub min_gap_m: Option<f64>,
    pub max_abs_force_n: Option<f64>,
    /// ESO triggers; None for laws without an event-triggered observer.
    pub triggers: Option<u64>,
    pub delta_held: bool,
    pub eps_held: bool,
    /// What the law asked of the car after the transient (no peak jerk).
    #[serde(default)]
    pub comfort: Comfort,
    /// What the seed drew for this follower.
    pub drawn: Drawn,
    /// Its collisions into its predecessor, and of those the ones its ideal brake avoids (the
    /// law's); None where the run left no summary.
    #[serde(default)]
    pub collisions: Option<Collisions>,
}

/// A follower's collisions as collider: all, and those an ideal brake avoids.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Collisions {
    pub all: u32,
    pub avoidable: u32,
}

impl Collisions {
    /// Follower `i`'s, from a run's summary.
    pub fn of(summary: &Summary, i: u32) -> Self {
        let mine = summary.collisions.iter().filter_map(|e| match &e.event {
            crate::world::WorldEvent::Collision {
                collider,
                avoidable_by_ideal_brake,
                ..
            } if collider.follower() == Some(i) => Some(*avoidable_by_ideal_brake == Some(true)),
            _ => None,
        });
        mine.fold(Self::default(), |c, avoidable| Self {
            all: c.all + 1,
            avoidable: c.avoidable + avoidable as u32,
        })
    }
}

/// A follower's drawn parameters and initial errors, from the run's scenario.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Drawn {
    pub mass_kg: f64,
    pub air_drag_kg_per_m: f64,
    pub rolling_resistance: f64,
    pub inertial_delay_s: f64,
    /// e_i(0) under constant spacing: predecessor's position - own - spacing.
    pub initial_spacing_error_m: f64,
    pub initial_speed_mps: f64,
    pub initial_accel_mps2: f64,
}

impl Drawn {
    /// Follower `i`'s (from 1) draws in `s`.
    pub fn of(s: &crate::scenario::Scenario, i: usize) -> Self {
        let f = &s.followers[i - 1];
        let ahead = if i == 1 {
            s.leader_initial
        } else {
            s.followers[i - 2].initial
        };
        Self {
            mass_kg: f.params.m,
            air_drag_kg_per_m: f.params.c,
            rolling_resistance: f.params.mu,
            inertial_delay_s: f.params.tau,
            initial_spacing_error_m: ahead[0] - f.initial[0] - f.spacing_m,
            initial_speed_mps: f.initial[1],
            initial_accel_mps2: f.initial[2],
        }
    }

    const COLUMNS: [&'static str; 7] = [
        "mass_kg",
        "air_drag_kg_per_m",
        "rolling_resistance",
        "inertial_delay_s",
        "initial_spacing_error_m",
        "initial_speed_mps",
        "initial_accel_mps2",
    ];

    fn values(&self) -> [f64; 7] {
        [
            self.mass_kg,
            self.air_drag_kg_per_m,
            self.rolling_resistance,
            self.inertial_delay_s,
            self.initial_spacing_error_m,
            self.initial_speed_mps,
            self.initial_accel_mps2,
        ]
    }

    fn from_values(v: [f64; 7]) -> Self {
        Self {
            mass_kg: v[0],
            air_drag_kg_per_m: v[1],
            rolling_resistance: v[2],
            inertial_delay_s: v[3],
            initial_spacing_error_m: v[4],
            initial_speed_mps: v[5],
            initial_accel_mps2: v[6],
        }
    }
}

/// One run of the grid.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunRow {
    pub run: u64,
    pub seed: u64,
    pub settings: Vec<String>,
    pub status: Status,
    /// Why it failed or collided; empty otherwise.
    pub reason: String,
    pub followers: Vec<FollowerRow>,
}

/// How a run ended, as its row is built from it.
pub enum Ended<'a> {
    /// It ran to a summary and figures.
    Ran(&'a Summary, &'a Figures),
    /// It left no figures, for this reason.
    Failed(String),
}

impl RunRow {
    /// The row of a run of `scenario` at `point`. A failed run's followers have every figure
    /// missing and hold nothing.
    pub fn new(point: &super::Point, scenario: &crate::scenario::Scenario, ended: Ended) -> Self {
        let (status, reason, followers) = match ended {
            Ended::Ran(summary, fig) => {
                let (status, reason) = status_of(summary);
                let mut followers = ran_followers(scenario, fig);
                for f in &mut followers {
                    f.collisions = Some(Collisions::of(summary, f.follower));
                }
                (status, reason, followers)
            }
            Ended::Failed(reason) => (Status::Failed, reason, failed_followers(scenario)),
        };
        Self {
            run: point.run,
            seed: point.seed,
            settings: point.settings.clone(),
            status,
            reason,
            followers,
        }
    }

    /// The settle-window max|e| of the worst follower (NaN or a missing window is the worst).
    pub fn worst_settle_error_m(&self) -> f64 {
        worst(self.followers.iter().map(|f| f.settle_max_abs_error_m))
    }

    /// The whole-run max|e| of the worst follower.
    pub fn worst_error_m(&self) -> f64 {
        worst(self.followers.iter().map(|f| f.max_abs_error_m))
    }

    /// Every follower held delta (and the run ended without failing or colliding).
    pub fn delta_held(&self) -> bool {
        self.ended_cleanly() && self.followers.iter().all(|f| f.delta_held)
    }

    /// Every follower held eps on the settle window (and the run ended cleanly).
    pub fn eps_held(&self) -> bool {
        self.ended_cleanly() && self.followers.iter().all(|f| f.eps_held)
    }
}

impl RunRow {
    /// Ran to its end without failing or colliding, with every follower's figures.
    fn ended_cleanly(&self) -> bool {
        !matches!(self.status, Status::Failed | Status::Collided) && !self.followers.is_empty()
    }
}

/// A finished run's status and reason, from its summary.
fn status_of(summary: &Summary) -> (Status, String) {
    let collided = !summary.collisions.is_empty() || !summary.teleports.is_empty();
    match (&summary.failure, collided) {
        (Some(e), _) => (Status::Failed, e.clone()),
        (None, true) => (
            Status::Collided,
            summary
                .collisions
                .iter()
                .chain(&summary.teleports)
                .map(|e| format!("{:?} at {} s", e.event, e.time_s))
                .next()
                .unwrap_or_default(),
        ),
        (None, false) if summary.ok => (Status::Held, String::new()),
        (None, false) => (Status::Violated, String::new()),
    }
}

/// Each follower's row from a run's figures.
fn ran_followers(scenario: &crate::scenario::Scenario, fig: &Figures) -> Vec<FollowerRow> {
    let objectives = &scenario.sections.objectives;
    let peak = |p: Option<(f64, f64)>| p.map(|(x, _)| x);
    (1..=fig.followers.len() as u32)
        .map(|i| {
            let whole = fig.whole(i);
            let settle = peak(fig.on(i, Some(objectives.settle_window_s)).peak_abs_error_m);
            let max_e = peak(whole.peak_abs_error_m);
            let f = &fig.followers[i as usize - 1];
            FollowerRow {
                follower: i,
                law: f.law.map_or("", |l| l.as_str()).to_string(),
                max_abs_error_m: max_e,
                window_max_abs_error_m: objectives
                    .windows_s
                    .iter()
                    .map(|w| peak(fig.on(i, Some(*w)).peak_abs_error_m))
                    .collect(),
                settle_max_abs_error_m: settle,
                min_gap_m: peak(whole.min_gap_m),
                max_abs_force_n: peak(whole.peak_abs_force_n),
                triggers: f.has_eso.then_some(whole.triggers),
                delta_held: at_most(max_e, objectives.delta_m),
                eps_held: at_most(settle, objectives.eps_m),
                comfort: Comfort::from_values(whole.comfort.comfort().values()),
                drawn: Drawn::of(scenario, i as usize),
                collisions: None,
            }
        })
        .collect()
}

/// Each follower's row of a run that left no figures: every figure missing, nothing held.
fn failed_followers(scenario: &crate::scenario::Scenario) -> Vec<FollowerRow> {
    let windows = scenario.sections.objectives.windows_s.len();
    (1..=scenario.follower_count() as u32)
        .zip(&scenario.followers)
        .map(|(i, f)| FollowerRow {
            follower: i,
            law: f.law.name().to_string(),
            max_abs_error_m: None,
            window_max_abs_error_m: vec![None; windows],
            settle_max_abs_error_m: None,
            min_gap_m: None,
            max_abs_force_n: None,
            triggers: None,
            delta_held: false,
            eps_held: false,
            comfort: Comfort::default(),
            drawn: Drawn::of(scenario, i as usize),
            collisions: None,
        })
        .collect()
}

/// The largest value, NaN and None counting as infinitely bad, and so does no value at all.
fn worst(xs: impl Iterator<Item = Option<f64>>) -> f64 {
    xs.map(|x| match x {
        Some(x) if !x.is_nan() => x,
        _ => f64::INFINITY,
    })
    .reduce(f64::max)
    .unwrap_or(f64::INFINITY)
}

/// sweep.csv's column names, for axes `keys` and objectives windows `windows`.
pub fn header(keys: &[String], windows: &[[f64; 2]]) -> Vec<String> {
    let mut h: Vec<String> = ["run", "seed"].map(String::from).to_vec();
    h.extend(keys.iter().cloned());
    h.extend(["follower", "law", "status", "max_abs_error_m"].map(String::from));
    h.extend(
        windows
            .iter()
            .map(|w| format!("max_abs_error_m_{}_{}s", w[0], w[1])),
    );
    h.extend(
        [
            "settle_max_abs_error_m",
            "min_gap_m",
            "max_abs_force_n",
            "triggers",
            "delta_held",
            "eps_held",
        ]
        .map(String::from),
    );
    h.extend(Comfort::COLUMNS.map(|c| c.0.to_string()));
    h.extend(Drawn::COLUMNS.map(String::from));
    h.push("reason".into());
    h.extend(["collisions", "collisions_avoidable"].map(String::from));
    h
}

fn number(x: Option<f64>) -> String {
    x.map_or(String::new(), |x| x.to_string())
}

impl RunRow {
    /// The run's lines of sweep.csv, one per follower (a run without followers' figures has none).
    pub fn records(&self) -> Vec<Vec<String>> {
        self.followers
            .iter()
            .map(|f| {
                let mut r = vec![self.run.to_string(), self.seed.to_string()];
                r.extend(self.settings.iter().cloned());
                r.extend([
                    f.follower.to_string(),
                    f.law.clone(),
                    self.status.as_str().to_string(),
                    number(f.max_abs_error_m),
                ]);
                r.extend(f.window_max_abs_error_m.iter().map(|x| number(*x)));
                r.extend([
                    number(f.settle_max_abs_error_m),
                    number(f.min_gap_m),
                    number(f.max_abs_force_n),
                    f.triggers.map_or(String::new(), |n| n.to_string()),
                    f.delta_held.to_string(),
                    f.eps_held.to_string(),
                ]);
                r.extend(f.comfort.values().map(number));
                r.extend(f.drawn.values().map(|x| x.to_string()));
                r.push(self.reason.clone());
                let c = f.collisions;
                r.extend(
                    [c.map(|c| c.all), c.map(|c| c.avoidable)]
                        .map(|n| n.map_or(String::new(), |n| n.to_string())),
                );
                r
            })
            .collect()
    }

    /// Reads one follower's line back (`keys` axes, `windows` objectives windows) as a run
    /// holding that follower only.
    pub fn parse(record: &csv::StringRecord, keys: usize, windows: usize) -> Result<Self, String> {
        let comfort = Comfort::COLUMNS.len();
        let want = 2 + keys + 4 + windows + 6 + comfort + Drawn::COLUMNS.len() + 3;
        if record.len() != want {
            return Err(format!("has {} fields, expected {want}", record.len()));
        }
        let f = |k: usize| &record[k];
        let int = |k: usize| {
            f(k).parse::<u64>()
                .map_err(|e| format!("field {} `{}`: {e}", k + 1, f(k)))
        };
        let opt = |k: usize| -> Result<Option<f64>, String> {
            if f(k).is_empty() {
                return Ok(None);
            }
            f(k).parse::<f64>()
                .map(Some)
                .map_err(|e| format!("field {} `{}`: {e}", k + 1, f(k)))
        };
        let boolean = |k: usize| {
            f(k).parse::<bool>()
                .map_err(|e| format!("field {} `{}`: {e}", k + 1, f(k)))
        };
        let s = 2 + keys;
        let w = s + 4;
        let after = w + windows;
        let drawn = after + 6 + comfort;
        let follower = FollowerRow {
            follower: int(s)? as u32,
            law: f(s + 1).to_string(),
            max_abs_error_m: opt(s + 3)?,
            window_max_abs_error_m: (w..after).map(opt).collect::<Result<_, _>>()?,
            settle_max_abs_error_m: opt(after)?,
            min_gap_m: opt(after + 1)?,
            max_abs_force_n: opt(after + 2)?,
            triggers: if f(after + 3).is_empty() {
                None
            } else {
                Some(int(after + 3)?)
            },
            delta_held: boolean(after + 4)?,
            eps_held: boolean(after + 5)?,
            comfort: {
                let mut v = [None; 7];
                for (k, x) in v.iter_mut().enumerate() {
                    *x = opt(after + 6 + k)?;
                }
                Comfort::from_values(v)
            },
            drawn: {
                let mut v = [0.0; 7];
                for (k, x) in v.iter_mut().enumerate() {
                    *x = opt(drawn + k)?
                        .ok_or_else(|| format!("field {} is empty", drawn + 1 + k))?;
                }
                Drawn::from_values(v)
            },
            collisions: {
                let k = drawn + Drawn::COLUMNS.len() + 1;
                if f(k).is_empty() {
                    None
                } else {
                    Some(Collisions {
                        all: int(k)? as u32,
                        avoidable: int(k + 1)? as u32,
                    })
                }
            },
        };
        Ok(Self {
            run: int(0)?,
            seed: int(1)?,
            settings: (2..s).map(|k| f(k).to_string()).collect(),
            status: Status::parse(f(s + 2))
                .ok_or_else(|| format!("field {} `{}` is not a status", s + 3, f(s + 2)))?,
            reason: f(drawn + Drawn::COLUMNS.len()).to_string(),
            followers: vec![follower],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_status_is_spelled_as_serde_spells_it_and_read_back() {
        for s in [
            Status::Held,
            Status::Violated,
            Status::Collided,
            Status::Failed,
        ] {
            let json = serde_json::to_string(&s).unwrap();
            assert_eq!(json, format!("\"{}\"", s.as_str()));
            assert_eq!(Status::parse(s.as_str()), Some(s));
        }
        assert_eq!(Status::parse("Held"), None);
    }

    fn row() -> RunRow {
        RunRow {
            run: 3,
            seed: 9,
            settings: vec!["300".into()],
            status: Status::Failed,
            reason: "follower 2's plant diverged, \"badly\"".into(),
            followers: vec![FollowerRow {
                follower: 1,
                law: "et_eso_dsc".into(),
                max_abs_error_m: Some(1.25),
                window_max_abs_error_m: vec![None, Some(0.1)],
                settle_max_abs_error_m: Some(f64::NAN),
                min_gap_m: Some(3.0),
                max_abs_force_n: Some(1e6),
                triggers: Some(12),
                delta_held: true,
                eps_held: false,
                comfort: Comfort {
                    rms_jerk_mps3: Some(1.5),
                    ..Comfort::default()
                },
                drawn: Drawn::default(),
                collisions: Some(Collisions {
                    all: 3,
                    avoidable: 2,
                }),
            }],
        }
    }

    #[test]
    fn a_line_reads_back_as_written() {
        let r = row();
        let mut w = csv::Writer::from_writer(vec![]);
        for rec in r.records() {
            w.write_record(&rec).unwrap();
        }
        let bytes = w.into_inner().unwrap();
        let mut rd = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(&bytes[..]);
        let rec = rd.records().next().unwrap().unwrap();
        let back = RunRow::parse(&rec, 1, 2).unwrap();
        assert_eq!(back.reason, r.reason);
        assert!(back.followers[0].settle_max_abs_error_m.unwrap().is_nan());
        assert_eq!(back.followers[0].window_max_abs_error_m, [None, Some(0.1)]);
        assert_eq!(back.followers[0].comfort, r.followers[0].comfort);
        assert_eq!(back.followers[0].collisions, r.followers[0].collisions);
        assert_eq!(
            header(&["k".into()], &[[0.0, 1.0], [1.0, 2.5]]).len(),
            rec.len()
        );
    }

    #[test]
    fn nan_and_missing_figures_are_the_worst() {
        let mut r = row();
        assert_eq!(r.worst_settle_error_m(), f64::INFINITY);
        r.followers[0].settle_max_abs_error_m = None;
        assert_eq!(r.worst_settle_error_m(), f64::INFINITY);
        assert!(!r.delta_held(), "a failed run holds nothing");
    }
}
