//! The envelope file's TOML shape and its validation. Parsing only: no trace, no run, no I/O.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;

use crate::error::InputError;

/// A bound given once for every selected follower, or once per selected follower in order.
#[derive(Clone, Debug, PartialEq)]
pub enum PerFollower {
    /// The same bound for every selected follower.
    All(f64),
    /// One bound per selected follower, in the order of `followers` (or 1..=n).
    Each(Vec<f64>),
}

impl PerFollower {
    /// The bound for the `k`-th selected follower (0-based), when the lengths agree.
    pub fn get(&self, k: usize) -> f64 {
        match self {
            PerFollower::All(x) => *x,
            PerFollower::Each(xs) => xs[k],
        }
    }

    fn values(&self) -> &[f64] {
        match self {
            PerFollower::All(x) => std::slice::from_ref(x),
            PerFollower::Each(xs) => xs,
        }
    }
}

impl<'de> Deserialize<'de> for PerFollower {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = PerFollower;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number, or an array with one number per follower")
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<PerFollower, E> {
                Ok(PerFollower::All(x))
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<PerFollower, E> {
                Ok(PerFollower::All(x as f64))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<PerFollower, E> {
                Ok(PerFollower::All(x as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<PerFollower, A::Error> {
                let mut xs = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    xs.push(x);
                }
                Ok(PerFollower::Each(xs))
            }
        }
        d.deserialize_any(V)
    }
}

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
        }
    }
}

/// `[[spacing_error]]`: |e_i| <= max_abs_m on the window.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpacingErrorRule {
    pub window_s: Option<[f64; 2]>,
    pub followers: Option<Vec<u32>>,
    pub max_abs_m: PerFollower,
}

/// `[[gap]]`: bumper-to-bumper gap >= min_m on the window.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GapRule {
    pub window_s: Option<[f64; 2]>,
    pub followers: Option<Vec<u32>>,
    pub min_m: PerFollower,
}

/// `[[control_effort]]`: |u_i| <= max_abs_force_n on the window.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlEffortRule {
    pub window_s: Option<[f64; 2]>,
    pub followers: Option<Vec<u32>>,
    pub max_abs_force_n: PerFollower,
}

/// `[[triggers]]`: ESO trigger count and share of time-triggered updates saved on the window.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TriggerRule {
    pub window_s: Option<[f64; 2]>,
    pub followers: Option<Vec<u32>>,
    pub max_count: Option<PerFollower>,
    pub min_saved_share: Option<PerFollower>,
}

/// `[[string_stability]]`: peak|e_i| <= (1 + tolerance_ratio) peak|e_{i-1}| + tolerance_m on the window.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StringStabilityRule {
    pub window_s: Option<[f64; 2]>,
    /// The string, in order (default 1..=n); each is compared with the one listed before it.
    pub followers: Option<Vec<u32>>,
    #[serde(default)]
    pub tolerance_m: f64,
    #[serde(default)]
    pub tolerance_ratio: f64,
}

/// The whole envelope file, exactly as written.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvelopeFile {
    #[serde(default)]
    pub envelope: Header,
    #[serde(default)]
    pub safety: Safety,
    #[serde(default)]
    pub spacing_error: Vec<SpacingErrorRule>,
    #[serde(default)]
    pub gap: Vec<GapRule>,
    #[serde(default)]
    pub control_effort: Vec<ControlEffortRule>,
    #[serde(default)]
    pub triggers: Vec<TriggerRule>,
    #[serde(default)]
    pub string_stability: Vec<StringStabilityRule>,
}

/// A validated envelope and the file it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Envelope {
    pub path: PathBuf,
    /// The file's text, as read (copied into a run directory it is checked against).
    pub text: String,
    pub file: EnvelopeFile,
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
        validate(path, &file)?;
        Ok(Self {
            path: path.to_path_buf(),
            text: text.to_string(),
            file,
        })
    }

    /// Number of bound tables (`[[...]]` entries), not counting `[safety]`.
    pub fn rule_count(&self) -> usize {
        let f = &self.file;
        f.spacing_error.len()
            + f.gap.len()
            + f.control_effort.len()
            + f.triggers.len()
            + f.string_stability.len()
    }
}

struct V<'a> {
    path: &'a Path,
    followers: Option<usize>,
}

impl V<'_> {
    fn fail<T>(&self, key: &str, reason: impl Into<String>) -> Result<T, InputError> {
        Err(InputError::new(self.path, key, reason))
    }

    fn window(&self, key: &str, w: Option<[f64; 2]>) -> Result<(), InputError> {
        let Some(w) = w else { return Ok(()) };
        let key = format!("{key}.window_s");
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

    fn followers(&self, key: &str, f: &Option<Vec<u32>>) -> Result<(), InputError> {
        let Some(f) = f else { return Ok(()) };
        let key = format!("{key}.followers");
        if f.is_empty() {
            return self.fail(&key, "is empty: omit it to mean every follower");
        }
        for (k, &i) in f.iter().enumerate() {
            if i == 0 {
                return self.fail(&key, "followers are numbered from 1 (0 is the leader)");
            }
            if let Some(n) = self.followers.filter(|&n| i as usize > n) {
                return self.fail(
                    &key,
                    format!("follower {i} does not exist: envelope.followers = {n}"),
                );
            }
            if f[..k].contains(&i) {
                return self.fail(&key, format!("follower {i} is listed twice"));
            }
        }
        Ok(())
    }

    fn bound(
        &self,
        key: &str,
        followers: &Option<Vec<u32>>,
        b: &PerFollower,
        non_negative: bool,
    ) -> Result<(), InputError> {
        if let PerFollower::Each(xs) = b {
            let want = followers.as_ref().map(Vec::len).or(self.followers);
            if xs.is_empty() {
                return self.fail(key, "is an empty array");
            }
            if let Some(want) = want.filter(|&w| w != xs.len()) {
                return self.fail(
                    key,
                    format!(
                        "has {} entries, expected {want} (one per follower{})",
                        xs.len(),
                        if followers.is_some() {
                            " listed in `followers`"
                        } else {
                            " of envelope.followers"
                        }
                    ),
                );
            }
        }
        for &x in b.values() {
            if !x.is_finite() {
                return self.fail(key, format!("must be finite, got {x}"));
            }
            if non_negative && x < 0.0 {
                return self.fail(key, format!("must not be negative, got {x}"));
            }
        }
        Ok(())
    }
}

/// Checks every key; the first problem is reported with its key (rules numbered from 1).
fn validate(path: &Path, f: &EnvelopeFile) -> Result<(), InputError> {
    let v = V {
        path,
        followers: f.envelope.followers,
    };
    if f.envelope.followers == Some(0) {
        return v.fail("envelope.followers", "must be at least 1");
    }
    let s = &f.safety;
    let any_safety = s.no_collision
        || s.no_teleport
        || s.max_late_commands.is_some()
        || s.max_rejected_messages.is_some();
    let rules = f.spacing_error.len()
        + f.gap.len()
        + f.control_effort.len()
        + f.triggers.len()
        + f.string_stability.len();
    if rules == 0 && !any_safety {
        return v.fail(
            "(document)",
            "states no bound: add [[spacing_error]], [[gap]], [[control_effort]], [[triggers]], [[string_stability]] or [safety] keys",
        );
    }
    for (k, r) in f.spacing_error.iter().enumerate() {
        let key = format!("spacing_error[{}]", k + 1);
        v.window(&key, r.window_s)?;
        v.followers(&key, &r.followers)?;
        v.bound(
            &format!("{key}.max_abs_m"),
            &r.followers,
            &r.max_abs_m,
            true,
        )?;
    }
    for (k, r) in f.gap.iter().enumerate() {
        let key = format!("gap[{}]", k + 1);
        v.window(&key, r.window_s)?;
        v.followers(&key, &r.followers)?;
        v.bound(&format!("{key}.min_m"), &r.followers, &r.min_m, false)?;
    }
    for (k, r) in f.control_effort.iter().enumerate() {
        let key = format!("control_effort[{}]", k + 1);
        v.window(&key, r.window_s)?;
        v.followers(&key, &r.followers)?;
        v.bound(
            &format!("{key}.max_abs_force_n"),
            &r.followers,
            &r.max_abs_force_n,
            true,
        )?;
    }
    for (k, r) in f.triggers.iter().enumerate() {
        let key = format!("triggers[{}]", k + 1);
        v.window(&key, r.window_s)?;
        v.followers(&key, &r.followers)?;
        if r.max_count.is_none() && r.min_saved_share.is_none() {
            return v.fail(&key, "states neither max_count nor min_saved_share");
        }
        if let Some(b) = &r.max_count {
            v.bound(&format!("{key}.max_count"), &r.followers, b, true)?;
        }
        if let Some(b) = &r.min_saved_share {
            let key = format!("{key}.min_saved_share");
            v.bound(&key, &r.followers, b, true)?;
            if let Some(x) = b.values().iter().find(|x| **x > 1.0) {
                return v.fail(&key, format!("is a share in [0, 1], got {x}"));
            }
        }
    }
    for (k, r) in f.string_stability.iter().enumerate() {
        let key = format!("string_stability[{}]", k + 1);
        v.window(&key, r.window_s)?;
        v.followers(&key, &r.followers)?;
        if r.followers.as_ref().is_some_and(|f| f.len() < 2) {
            return v.fail(
                &format!("{key}.followers"),
                "needs at least two followers to compare",
            );
        }
        for (name, x) in [
            ("tolerance_m", r.tolerance_m),
            ("tolerance_ratio", r.tolerance_ratio),
        ] {
            if !x.is_finite() || x < 0.0 {
                return v.fail(
                    &format!("{key}.{name}"),
                    format!("must be a finite non-negative number, got {x}"),
                );
            }
        }
    }
    Ok(())
}
