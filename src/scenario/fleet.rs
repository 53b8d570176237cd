//! A fleet: several platoons in one world. A fleet file names a base scenario and lists the
//! platoons; each `[[platoons]]` entry is merged over the base (tables merge key by key, any
//! other value, and a table naming its `kind`, replaces), and the result is validated as a
//! scenario of its own.
//!
//! ```toml
//! name = "freeway_many"
//! scenario = "platoon.toml"
//! [[platoons]]
//! name = "p00"
//! run = { seed = 1 }
//! sumo = { lane = 2, position_offset_m = 3500.0 }
//! [[platoons]]
//! name = "p01"
//! depart_s = 30.0               # enters at 30 s; its own clock starts there
//! run = { duration_s = 30.0 }   # and it ends with the world
//! ```
//!
//! A scenario file without `[[platoons]]` is a fleet of one platoon, named by nothing: its SUMO
//! ids, Zenoh keys and output files are those of a lone platoon.

use std::path::{Path, PathBuf};

use super::validate::whole_periods;
use super::{LeaderSpec, Scenario};
use crate::error::InputError;

/// The platoons of one run, in the order their vehicles are added to the world.
#[derive(Debug, Clone)]
pub struct Fleet {
    pub path: PathBuf,
    pub name: String,
    /// Each platoon's scenario; `Scenario::platoon` is its name in a fleet file.
    pub platoons: Vec<Scenario>,
}

const FLEET_KEYS: [&str; 4] = ["name", "description", "scenario", "platoons"];

impl Fleet {
    /// Reads a fleet file, or a scenario file as a fleet of one.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::new(path, "(file)", format!("cannot read: {e}")))?;
        let table: toml::Table = match text.parse() {
            Ok(t) => t,
            Err(e) => return Err(InputError::from_toml(path, &text, &e)),
        };
        if !table.contains_key("platoons") {
            let s = Scenario::parse(path, &text)?;
            return Ok(Self::lone(s));
        }
        Self::from_table(path, table)
    }

    /// A lone platoon.
    pub fn lone(scenario: Scenario) -> Self {
        Self {
            path: scenario.path.clone(),
            name: scenario.name.clone(),
            platoons: vec![scenario],
        }
    }

    /// Whether this is a fleet file's fleet (its platoons are named), not a lone scenario.
    pub fn is_named(&self) -> bool {
        self.platoons.iter().any(|p| p.platoon.is_some())
    }

    /// Every platoon under the `[comparison.laws]` entry `name`.
    pub fn with_comparison_law(self, name: &str) -> Result<Self, InputError> {
        let platoons = self
            .platoons
            .iter()
            .map(|p| {
                let mut s = p.with_comparison_law(name)?;
                s.platoon = p.platoon.clone();
                s.fleet = p.fleet.clone();
                s.depart_step = p.depart_step;
                Ok(s)
            })
            .collect::<Result<_, InputError>>()?;
        Ok(Self { platoons, ..self })
    }

    /// Every platoon under the safety supervisor: its `[supervisor]`, or the defaults.
    pub fn supervised(self) -> Result<Self, InputError> {
        let platoons = self
            .platoons
            .iter()
            .map(Scenario::supervised)
            .collect::<Result<_, InputError>>()?;
        Ok(Self { platoons, ..self })
    }

    /// The platoon scenario a fleet's run options and checks are taken from: the first.
    pub fn first(&self) -> &Scenario {
        &self.platoons[0]
    }

    /// Followers over every platoon.
    pub fn follower_count(&self) -> usize {
        self.platoons.iter().map(Scenario::follower_count).sum()
    }

    fn from_table(path: &Path, mut table: toml::Table) -> Result<Self, InputError> {
        let err = |key: &str, reason: String| InputError::new(path, key, reason);
        if let Some(k) = table.keys().find(|k| !FLEET_KEYS.contains(&k.as_str())) {
            return Err(err(
                k,
                format!(
                    "unknown key in a fleet file (it has {}; the platoons' tables go in [[platoons]] or the base scenario)",
                    FLEET_KEYS.join(", ")
                ),
            ));
        }
        let name = match table.get("name") {
            Some(toml::Value::String(s)) if valid_name(s) => s.clone(),
            _ => return Err(err("name", NAME_RULE.into())),
        };
        let (base_path, base) = base_table(path, &table)?;
        let entries = match table.remove("platoons") {
            Some(toml::Value::Array(a)) if !a.is_empty() => a,
            _ => {
                return Err(err(
                    "platoons",
                    "must be a non-empty array of tables ([[platoons]])".into(),
                ))
            }
        };
        let mut platoons: Vec<Scenario> = Vec::with_capacity(entries.len());
        for (i, entry) in entries.into_iter().enumerate() {
            let at = format!("platoons[{}]", i + 1);
            let toml::Value::Table(entry) = entry else {
                return Err(err(&at, "must be a table".into()));
            };
            let mut s = platoon(path, &at, entry, (&base_path, &base), &platoons)?;
            s.fleet = Some(name.clone());
            platoons.push(s);
        }
        let fleet = Self {
            path: path.to_path_buf(),
            name,
            platoons,
        };
        fleet.check_shared()?;
        Ok(fleet)
    }

    /// What every platoon of one world must share: the clock and the SUMO network.
    fn check_shared(&self) -> Result<(), InputError> {
        let first = self.first();
        if first.depart_step > 0 {
            return Err(InputError::new(
                &self.path,
                "platoons[1].depart_s",
                "the first platoon's clock is the world's, so it departs at 0 s: list a platoon that departs at 0 s first",
            ));
        }
        for (i, s) in self.platoons.iter().enumerate().skip(1) {
            let at = |key: &str| format!("platoons[{}] ({}): {key}", i + 1, s.name);
            let fail = |key: &str, what: String| {
                Err(InputError::new(
                    &self.path,
                    at(key),
                    format!("{what}: every platoon of a fleet shares one world and its clock"),
                ))
            };
            let (a, b) = (&first.run, &s.run);
            if first.control_period_s != s.control_period_s || a.plant_step_s != b.plant_step_s {
                return fail(
                    "run.control_period_s",
                    format!(
                        "{} s with plant step {} s differs from the first platoon's {} s and {} s",
                        s.control_period_s, b.plant_step_s, first.control_period_s, a.plant_step_s
                    ),
                );
            }
            if s.depart_step + s.steps != first.steps {
                let depart_s = s.depart_step as f64 * s.control_period_s;
                let what = if s.depart_step == 0 {
                    format!(
                        "{} s differs from the first platoon's {} s",
                        b.duration_s, a.duration_s
                    )
                } else {
                    format!(
                        "departing at {depart_s} s for {} s, it would end at {} s, and the world ends with the first platoon at {} s (set its run.duration_s to {} s)",
                        b.duration_s,
                        depart_s + b.duration_s,
                        a.duration_s,
                        a.duration_s - depart_s
                    )
                };
                return fail("run.duration_s", what);
            }
            let config = |s: &Scenario| s.sections.sumo.as_ref().map(|x| s.dir().join(&x.config));
            if config(s) != config(first) {
                return fail(
                    "sumo.config",
                    "differs from the first platoon's SUMO configuration".into(),
                );
            }
            if let LeaderSpec::Sumo { vehicle_id } = &s.leader {
                let taken = self.platoons[..i].iter().any(
                    |o| matches!(&o.leader, LeaderSpec::Sumo { vehicle_id: v } if v == vehicle_id),
                );
                if taken {
                    return Err(InputError::new(
                        &self.path,
                        at("leader.vehicle_id"),
                        format!("{vehicle_id:?} already leads another platoon"),
                    ));
                }
            }
        }
        Ok(())
    }
}

const DEPART_RULE: &str = "must be a number of seconds >= 0: when the platoon enters the world (its own steps and times count from there)";

const NAME_RULE: &str = "must be a non-empty name of letters, digits, '_' and '-' (it names the platoon's SUMO vehicles, Zenoh keys and output folder)";

fn valid_name(s: &str) -> bool {
    !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// Merges `over` into `base`: tables key by key, anything else replaced; a table that names its
/// `kind` (a law, a leader) replaces the base's whole, since another kind has other keys.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) if !o.contains_key("kind") => {
                merge(b, o)
            }
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// The fleet's base scenario: its path and table, read and parsed, and not a fleet itself.
fn base_table(path: &Path, table: &toml::Table) -> Result<(PathBuf, toml::Table), InputError> {
    let err = |key: &str, reason: String| InputError::new(path, key, reason);
    let base_rel =
        match table.get("scenario") {
            Some(toml::Value::String(s)) => s.clone(),
            _ => return Err(err(
                "scenario",
                "missing: the base scenario file every platoon starts from, relative to this file"
                    .into(),
            )),
        };
    let base_path = path.parent().unwrap_or(Path::new(".")).join(&base_rel);
    let base_text = std::fs::read_to_string(&base_path).map_err(|e| {
        err(
            "scenario",
            format!("cannot read {}: {e}", base_path.display()),
        )
    })?;
    let base: toml::Table = base_text
        .parse()
        .map_err(|e| InputError::from_toml(&base_path, &base_text, &e))?;
    if base.contains_key("platoons") {
        return Err(err(
            "scenario",
            format!("{base_rel} is a fleet file itself"),
        ));
    }
    Ok((base_path, base))
}

/// Platoon entry `at` of the fleet file at `path`: the base scenario with the entry's tables
/// merged in, named and given its departure; its name must differ from every one of `before`.
fn platoon(
    path: &Path,
    at: &str,
    mut entry: toml::Table,
    (base_path, base): (&Path, &toml::Table),
    before: &[Scenario],
) -> Result<Scenario, InputError> {
    let err = |key: &str, reason: String| InputError::new(path, key, reason);
    let p = match entry.remove("name") {
        Some(toml::Value::String(s)) if valid_name(&s) => s,
        _ => return Err(err(&format!("{at}.name"), NAME_RULE.into())),
    };
    if let Some(other) = before.iter().find(|s| s.platoon.as_deref() == Some(&p)) {
        return Err(err(
            &format!("{at}.name"),
            format!("{p:?} is also {}'s name", other.name),
        ));
    }
    let depart_s = match entry.remove("depart_s") {
        None => 0.0,
        Some(v) => match v.as_float().or(v.as_integer().map(|i| i as f64)) {
            Some(x) if x.is_finite() && x >= 0.0 => x,
            _ => return Err(err(&format!("{at}.depart_s"), DEPART_RULE.into())),
        },
    };
    let mut merged = base.clone();
    merge(&mut merged, entry);
    merged.insert("name".into(), toml::Value::String(p.clone()));
    let text = toml::to_string(&merged).expect("a TOML table serialises");
    let mut s = Scenario::parse(base_path, &text).map_err(|e| {
        let reason = match e.reason.split_once(": ") {
            Some((line, rest)) if line.starts_with("line ") => rest.to_string(),
            _ => e.reason.clone(),
        };
        err(&format!("{at} ({p}): {}", e.key), reason)
    })?;
    s.depart_step = whole_periods(depart_s, s.control_period_s).ok_or_else(|| {
        err(
            &format!("{at}.depart_s"),
            format!(
                "{depart_s} s is not a whole number of control periods ({} s)",
                s.control_period_s
            ),
        )
    })?;
    if s.depart_step > 0 && matches!(s.leader, LeaderSpec::Sumo { .. }) {
        return Err(err(
            &format!("{at}.depart_s"),
            "a platoon led by a SUMO vehicle enters when its leader departs in the route file: depart_s is for a virtual or recorded leader".into(),
        ));
    }
    s.platoon = Some(p);
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_replaces_values_and_merges_tables() {
        let mut base: toml::Table = "a = 1\n[t]\nx = 1\ny = [1, 2]\n".parse().unwrap();
        let over: toml::Table = "[t]\ny = [3]\nz = 4\n".parse().unwrap();
        merge(&mut base, over);
        assert_eq!(base["a"].as_integer(), Some(1));
        assert_eq!(base["t"]["x"].as_integer(), Some(1));
        assert_eq!(base["t"]["y"].as_array().unwrap().len(), 1);
        assert_eq!(base["t"]["z"].as_integer(), Some(4));
        let law: toml::Table = "[t]\nkind = \"acc\"\n".parse().unwrap();
        merge(&mut base, law);
        assert_eq!(
            base["t"].as_table().unwrap().len(),
            1,
            "a kind replaces: {base}"
        );
    }

    #[test]
    fn a_departure_is_a_whole_number_of_control_periods() {
        assert_eq!(whole_periods(0.0, 0.001), Some(0));
        assert_eq!(whole_periods(2.5, 0.001), Some(2500));
        assert_eq!(
            whole_periods(0.3, 0.1),
            Some(3),
            "0.3 / 0.1 is 2.9999999999999996"
        );
        assert_eq!(whole_periods(0.0005, 0.001), None);
        assert_eq!(whole_periods(1.0001, 0.01), None);
    }

    #[test]
    fn names_are_key_chunks_and_sumo_ids() {
        assert!(valid_name("p00"));
        assert!(valid_name("lane-2_a"));
        for bad in ["", "a/b", "a.b", "a b", "p*"] {
            assert!(!valid_name(bad), "{bad}");
        }
    }
}
