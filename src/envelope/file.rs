//! The envelope file's TOML shape, read into generic rules and validated. Parsing only: no
//! trace, no run, no I/O beyond reading the file.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::rule::{self, Limit, PerFollower, Quantity, Rule};
use crate::error::InputError;
use crate::record::figures::Window;

/// `[envelope]`: what the envelope was made for. Scenario and backend are informational.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    /// The scenario name the envelope was recorded for; a different run scenario is noted, not failed.
    pub scenario: Option<String>,
    /// The backend of the recorded run ("pure", "sumo"); a different run backend is noted, not failed.
    pub backend: Option<String>,
    /// Platoon size; when given, a run with another number of followers is bad input.
    pub followers: Option<usize>,
    /// The `scenario_fingerprint` of the run it was checked against (set in a run folder's
    /// copy); when given, a run with another fingerprint is bad input.
    pub scenario_fingerprint: Option<String>,
    #[serde(default)]
    pub description: String,
}

/// `[safety]`: run-level conditions.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Safety {
    /// The run recorded every planned step (default true).
    #[serde(default = "yes")]
    pub require_complete: bool,
    /// summary.json lists no collision.
    #[serde(default)]
    pub no_collision: bool,
    /// summary.json lists no teleport.
    #[serde(default)]
    pub no_teleport: bool,
    /// At most this many commands missed the transport deadline.
    pub max_late_commands: Option<u64>,
    /// At most this many messages were rejected by the transport.
    pub max_rejected_messages: Option<u64>,
    /// Every manoeuvre of summary.json completed.
    #[serde(default)]
    pub manoeuvres_complete: bool,
}

fn yes() -> bool {
    true
}

impl Default for Safety {
    fn default() -> Self {
        Self {
            require_complete: true,
            no_collision: false,
            no_teleport: false,
            max_late_commands: None,
            max_rejected_messages: None,
            manoeuvres_complete: false,
        }
    }
}

/// `[[spacing_error]]`, `[[gap]]` and `[[control_effort]]`: one bound under the quantity's key.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SpacingErrorTable {
    window_s: Window,
    followers: Option<Vec<u32>>,
    max_abs_m: PerFollower,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GapTable {
    window_s: Window,
    followers: Option<Vec<u32>>,
    min_m: PerFollower,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ControlEffortTable {
    window_s: Window,
    followers: Option<Vec<u32>>,
    max_abs_force_n: PerFollower,
}

/// `[[triggers]]`: a trigger count, a saved share, or both.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TriggersTable {
    window_s: Window,
    followers: Option<Vec<u32>>,
    max_count: Option<PerFollower>,
    min_saved_share: Option<PerFollower>,
}

/// `[[comfort]]`: bounds on what the law asks of the car, any of them (see `rule::COMFORT`).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ComfortTable {
    window_s: Window,
    followers: Option<Vec<u32>>,
    max_rms_jerk_mps3: Option<PerFollower>,
    max_abs_jerk_1s_mps3: Option<PerFollower>,
    max_decel_2s_mps2: Option<PerFollower>,
    max_on_law_limits_share: Option<PerFollower>,
    max_on_actuator_limits_share: Option<PerFollower>,
    max_force_reversals_per_s: Option<PerFollower>,
}

impl ComfortTable {
    /// The stated bounds, in `rule::COMFORT` order.
    fn bounds(&self) -> [&Option<PerFollower>; 6] {
        [
            &self.max_rms_jerk_mps3,
            &self.max_abs_jerk_1s_mps3,
            &self.max_decel_2s_mps2,
            &self.max_on_law_limits_share,
            &self.max_on_actuator_limits_share,
            &self.max_force_reversals_per_s,
        ]
    }
}

/// `[[supervisor]]`: bounds on the safety supervisor's interventions, either or both.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SupervisorTable {
    window_s: Window,
    followers: Option<Vec<u32>>,
    max_interventions: Option<PerFollower>,
    max_intervened_s: Option<PerFollower>,
}

/// `[[string_stability]]`: each listed follower against the one listed before it.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StringStabilityTable {
    window_s: Window,
    followers: Option<Vec<u32>>,
    #[serde(default)]
    tolerance_m: f64,
    #[serde(default)]
    tolerance_ratio: f64,
}

/// The whole envelope file, exactly as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EnvelopeFile {
    #[serde(default)]
    envelope: Header,
    #[serde(default)]
    safety: Safety,
    #[serde(default)]
    spacing_error: Vec<SpacingErrorTable>,
    #[serde(default)]
    gap: Vec<GapTable>,
    #[serde(default)]
    control_effort: Vec<ControlEffortTable>,
    #[serde(default)]
    triggers: Vec<TriggersTable>,
    #[serde(default)]
    string_stability: Vec<StringStabilityTable>,
    #[serde(default)]
    comfort: Vec<ComfortTable>,
    #[serde(default)]
    supervisor: Vec<SupervisorTable>,
}

fn fixed(
    q: &'static Quantity,
    k: usize,
    window_s: Window,
    followers: &Option<Vec<u32>>,
    bound: &PerFollower,
) -> Rule {
    Rule {
        name: format!("{}[{}]", q.table, k + 1),
        quantity: q,
        window_s,
        followers: followers.clone(),
        limit: Limit::Fixed(bound.clone()),
    }
}

impl EnvelopeFile {
    /// Every bound as a generic rule, table by table in file order.
    fn rules(&self, path: &Path) -> Result<Vec<Rule>, InputError> {
        let mut out = Vec::new();
        for (k, t) in self.spacing_error.iter().enumerate() {
            let q = &rule::SPACING_ERROR;
            out.push(fixed(q, k, t.window_s, &t.followers, &t.max_abs_m));
        }
        for (k, t) in self.gap.iter().enumerate() {
            out.push(fixed(&rule::GAP, k, t.window_s, &t.followers, &t.min_m));
        }
        for (k, t) in self.control_effort.iter().enumerate() {
            let q = &rule::CONTROL_EFFORT;
            out.push(fixed(q, k, t.window_s, &t.followers, &t.max_abs_force_n));
        }
        for (k, t) in self.triggers.iter().enumerate() {
            if t.max_count.is_none() && t.min_saved_share.is_none() {
                return Err(InputError::new(
                    path,
                    format!("triggers[{}]", k + 1),
                    "states neither max_count nor min_saved_share",
                ));
            }
            for (q, b) in [
                (&rule::TRIGGERS, &t.max_count),
                (&rule::SAVED_SHARE, &t.min_saved_share),
            ] {
                if let Some(b) = b {
                    out.push(fixed(q, k, t.window_s, &t.followers, b));
                }
            }
        }
        for (k, t) in self.comfort.iter().enumerate() {
            if t.bounds().iter().all(|b| b.is_none()) {
                return Err(InputError::new(
                    path,
                    format!("comfort[{}]", k + 1),
                    "states no bound (max_rms_jerk_mps3, max_abs_jerk_1s_mps3, max_decel_2s_mps2, max_on_law_limits_share, max_on_actuator_limits_share or max_force_reversals_per_s)",
                ));
            }
            for (q, b) in rule::COMFORT.iter().zip(t.bounds()) {
                if let Some(b) = b {
                    out.push(fixed(q, k, t.window_s, &t.followers, b));
                }
            }
        }
        for (k, t) in self.supervisor.iter().enumerate() {
            if t.max_interventions.is_none() && t.max_intervened_s.is_none() {
                return Err(InputError::new(
                    path,
                    format!("supervisor[{}]", k + 1),
                    "states neither max_interventions nor max_intervened_s",
                ));
            }
            for (q, b) in [
                (&rule::INTERVENTIONS, &t.max_interventions),
                (&rule::INTERVENED, &t.max_intervened_s),
            ] {
                if let Some(b) = b {
                    out.push(fixed(q, k, t.window_s, &t.followers, b));
                }
            }
        }
        for (k, t) in self.string_stability.iter().enumerate() {
            out.push(Rule {
                name: format!("string_stability[{}]", k + 1),
                quantity: &rule::STRING_STABILITY,
                window_s: t.window_s,
                followers: t.followers.clone(),
                limit: Limit::Preceding {
                    tolerance_m: t.tolerance_m,
                    tolerance_ratio: t.tolerance_ratio,
                },
            });
        }
        Ok(out)
    }
}

/// A validated envelope and the file it came from.
#[derive(Clone, Debug)]
pub struct Envelope {
    pub path: PathBuf,
    /// The file's text, as read (copied into a run directory it is checked against).
    pub text: String,
    pub header: Header,
    pub safety: Safety,
    /// Every bound of the `[[...]]` tables, in file order.
    pub rules: Vec<Rule>,
}

impl Envelope {
    /// Reads and validates an envelope file.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::new(path, "(file)", format!("cannot read: {e}")))?;
        Self::parse(path, &text)
    }

    /// Validates envelope text as if read from `path`.
    pub fn parse(path: &Path, text: &str) -> Result<Self, InputError> {
        let file: EnvelopeFile =
            toml::from_str(text).map_err(|e| InputError::from_toml(path, text, &e))?;
        let env = Self {
            path: path.to_path_buf(),
            text: text.to_string(),
            rules: file.rules(path)?,
            header: file.envelope,
            safety: file.safety,
        };
        env.validate()?;
        Ok(env)
    }

    /// Number of bounds of the `[[...]]` tables, not counting `[safety]`.
    pub fn rule_count(&self) -> usize {
        self.rules.len()
    }

    fn fail<T>(&self, key: &str, reason: impl Into<String>) -> Result<T, InputError> {
        Err(InputError::new(&self.path, key, reason))
    }

    /// Checks every key; the first problem is reported with its key.
    fn validate(&self) -> Result<(), InputError> {
        if self.header.followers == Some(0) {
            return self.fail("envelope.followers", "must be at least 1");
        }
        let s = &self.safety;
        let any_safety = s.no_collision
            || s.no_teleport
            || s.manoeuvres_complete
            || s.max_late_commands.is_some()
            || s.max_rejected_messages.is_some();
        if self.rules.is_empty() && !any_safety {
            return self.fail(
                "(document)",
                "states no bound: add [[spacing_error]], [[gap]], [[control_effort]], [[triggers]], [[string_stability]] or [safety] keys",
            );
        }
        self.sized(self.header.followers, "envelope.followers")?;
        for r in &self.rules {
            self.window(r)?;
            self.followers(r)?;
            match &r.limit {
                Limit::Fixed(b) => self.bound(r, b)?,
                Limit::Preceding {
                    tolerance_m,
                    tolerance_ratio,
                } => self.tolerances(r, *tolerance_m, *tolerance_ratio)?,
            }
        }
        Ok(())
    }

    /// Checks the rules against a platoon of `n` followers (when known; `source` says where `n`
    /// comes from): the followers they list exist, and a per-follower array has one entry per
    /// follower it covers.
    pub fn sized(&self, n: Option<usize>, source: &str) -> Result<(), InputError> {
        for r in &self.rules {
            let listed = r.followers.as_deref();
            if let (Some(n), Some(f)) = (n, listed) {
                if let Some(i) = f.iter().find(|&&i| i as usize > n) {
                    let reason = format!(
                        "follower {i} does not exist: the platoon has {n} followers ({source})"
                    );
                    return self.fail(&format!("{}.followers", r.name), reason);
                }
            }
            let want = listed.map(<[u32]>::len).or(n);
            if let (Limit::Fixed(PerFollower::Each(xs)), Some(want)) = (&r.limit, want) {
                if xs.len() != want {
                    let covered = match listed {
                        Some(_) => "listed in `followers`".to_string(),
                        None => format!("of the platoon ({source})"),
                    };
                    let reason = format!(
                        "has {} entries, expected {want}, one per follower {covered}",
                        xs.len()
                    );
                    return self.fail(&r.key(), reason);
                }
            }
        }
        Ok(())
    }

    fn window(&self, r: &Rule) -> Result<(), InputError> {
        let Some(w) = r.window_s else { return Ok(()) };
        let key = format!("{}.window_s", r.name);
        if w.iter().any(|x| !x.is_finite()) {
            return self.fail(&key, format!("must be two finite numbers, got {w:?}"));
        }
        if w[0] > w[1] {
            return self.fail(
                &key,
                format!("window start {} is after its end {}", w[0], w[1]),
            );
        }
        Ok(())
    }

    fn followers(&self, r: &Rule) -> Result<(), InputError> {
        let Some(f) = &r.followers else { return Ok(()) };
        let key = format!("{}.followers", r.name);
        if f.is_empty() {
            return self.fail(&key, "is empty: omit it to mean every follower");
        }
        for (k, &i) in f.iter().enumerate() {
            if i == 0 {
                return self.fail(&key, "followers are numbered from 1 (0 is the leader)");
            }
            if f[..k].contains(&i) {
                return self.fail(&key, format!("follower {i} is listed twice"));
            }
        }
        if matches!(r.limit, Limit::Preceding { .. }) && f.len() < 2 {
            return self.fail(&key, "needs at least two followers to compare");
        }
        Ok(())
    }

    fn bound(&self, r: &Rule, b: &PerFollower) -> Result<(), InputError> {
        let key = r.key();
        if b.values().is_empty() {
            return self.fail(&key, "is an empty array");
        }
        let [lo, hi] = r.quantity.range;
        for &x in b.values() {
            if !x.is_finite() {
                return self.fail(&key, format!("must be finite, got {x}"));
            }
            if x < lo || x > hi {
                let range = if hi.is_finite() {
                    format!("in [{lo}, {hi}]")
                } else {
                    format!("at least {lo}")
                };
                return self.fail(&key, format!("must be {range}, got {x}"));
            }
        }
        Ok(())
    }

    fn tolerances(&self, r: &Rule, m: f64, ratio: f64) -> Result<(), InputError> {
        for (name, x) in [("tolerance_m", m), ("tolerance_ratio", ratio)] {
            if !x.is_finite() || x < 0.0 {
                return self.fail(
                    &format!("{}.{name}", r.name),
                    format!("must be a finite non-negative number, got {x}"),
                );
            }
        }
        Ok(())
    }
}
