//! `bandwidths = { observer_rad_per_s, surface_rad_per_s, filter_rad_per_s }` in an `et_eso_dsc`
//! law, checked on the raw TOML and replaced by the gains it gives (`core::bandwidth`), so that
//! the rest of the scenario sees the full gain set.

use std::path::Path;

use crate::core::bandwidth::{Bandwidths, DEFAULT_FILTER_RATIO};
use crate::error::InputError;

/// The full-gain keys a bandwidth set replaces.
const REPLACED: [&str; 6] = ["k1", "k2", "k3", "kappa1", "kappa2", "l"];
const KEYS: [&str; 3] = [
    "observer_rad_per_s",
    "surface_rad_per_s",
    "filter_rad_per_s",
];

/// Replaces every law's `bandwidths` by its gains; returns whether any law had one.
pub(in crate::scenario) fn resolve(path: &Path, t: &mut toml::Table) -> Result<bool, InputError> {
    let mut any = false;
    if let Some(law) = t.get_mut("controller") {
        any |= resolve_law(path, "controller", law)?;
    }
    if let Some(toml::Value::Array(overrides)) = t.get_mut("controller_override") {
        for (k, o) in overrides.iter_mut().enumerate() {
            if let Some(law) = o.get_mut("law") {
                any |= resolve_law(path, &format!("controller_override[{}].law", k + 1), law)?;
            }
        }
    }
    if let Some(toml::Value::Table(named)) = t.get_mut("comparison").and_then(|c| c.get_mut("laws"))
    {
        for (n, law) in named.iter_mut() {
            any |= resolve_law(path, &format!("comparison.laws.{n}"), law)?;
        }
    }
    Ok(any)
}

fn resolve_law(path: &Path, at: &str, law: &mut toml::Value) -> Result<bool, InputError> {
    let Some(law) = law.as_table_mut() else {
        return Ok(false);
    };
    let et_eso = law.get("kind").and_then(|k| k.as_str()) == Some("et_eso_dsc");
    if !et_eso || !law.contains_key("bandwidths") {
        return Ok(false);
    }
    let key = format!("{at}.bandwidths");
    if let Some(g) = REPLACED.iter().find(|g| law.contains_key(**g)) {
        return Err(InputError::new(
            path,
            &key,
            format!(
                "given together with {at}.{g}: give either the full gains (k1, k2, k3, kappa1, \
                 kappa2, l) or bandwidths, not both"
            ),
        ));
    }
    let bw = parse(path, &key, &law["bandwidths"])?;
    let g = bw.gains();
    law.remove("bandwidths");
    for (k, x) in REPLACED
        .iter()
        .zip([g.k1, g.k2, g.k3, g.kappa1, g.kappa2, g.l])
    {
        law.insert(k.to_string(), toml::Value::Float(x));
    }
    Ok(true)
}

fn parse(path: &Path, key: &str, v: &toml::Value) -> Result<Bandwidths, InputError> {
    let fail = |k: &str, reason: String| Err(InputError::new(path, format!("{key}{k}"), reason));
    let Some(t) = v.as_table() else {
        return fail(
            "",
            format!(
                "must be a table {{ observer_rad_per_s = .., surface_rad_per_s = .. }}, got {v}"
            ),
        );
    };
    if let Some(k) = t.keys().find(|k| !KEYS.contains(&k.as_str())) {
        return fail(
            &format!(".{k}"),
            format!("unknown key; expected one of {}", KEYS.join(", ")),
        );
    }
    let mut x = [None; 3];
    for (slot, k) in x.iter_mut().zip(KEYS) {
        let Some(v) = t.get(k) else { continue };
        let n = match v {
            toml::Value::Float(f) => *f,
            toml::Value::Integer(i) => *i as f64,
            _ => return fail(&format!(".{k}"), format!("must be a number, got {v}")),
        };
        if !(n.is_finite() && n > 0.0) {
            return fail(
                &format!(".{k}"),
                format!("must be a positive finite number of rad/s, got {n}"),
            );
        }
        *slot = Some(n);
    }
    let [Some(omega_o), Some(omega_c), omega_f] = x else {
        let missing = if x[0].is_none() { KEYS[0] } else { KEYS[1] };
        return fail(
            &format!(".{missing}"),
            "missing: the observer's and the surfaces' bandwidths are both needed".into(),
        );
    };
    Ok(Bandwidths {
        omega_o,
        omega_c,
        omega_f: omega_f.unwrap_or(DEFAULT_FILTER_RATIO * omega_c),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn resolved(law: &str) -> Result<toml::Table, InputError> {
        let mut t: toml::Table = format!("[controller]\n{law}").parse().unwrap();
        resolve(Path::new("s.toml"), &mut t)?;
        Ok(t)
    }

    #[test]
    fn bandwidths_become_the_gains() {
        let t = resolved(
            "kind = \"et_eso_dsc\"\nbandwidths = { observer_rad_per_s = 400, surface_rad_per_s = 2.0 }",
        )
        .unwrap();
        let c = t["controller"].as_table().unwrap();
        assert!(!c.contains_key("bandwidths"));
        assert_eq!(c["l"].as_float(), Some(400.0));
        assert_eq!(c["k3"].as_float(), Some(2.0));
        assert_eq!(c["kappa1"].as_float(), Some(0.1));
    }

    #[test]
    fn both_at_once_and_bad_values_are_refused_by_key() {
        let e = resolved("kind = \"et_eso_dsc\"\nk1 = 0.8\nbandwidths = { observer_rad_per_s = 400, surface_rad_per_s = 2.0 }")
            .unwrap_err();
        assert_eq!(e.key, "controller.bandwidths");
        assert!(e.reason.contains("controller.k1"), "{}", e.reason);
        let e = resolved("kind = \"et_eso_dsc\"\nbandwidths = { observer_rad_per_s = -4, surface_rad_per_s = 2.0 }")
            .unwrap_err();
        assert_eq!(e.key, "controller.bandwidths.observer_rad_per_s");
        let e =
            resolved("kind = \"et_eso_dsc\"\nbandwidths = { observer_rad_per_s = 4 }").unwrap_err();
        assert_eq!(e.key, "controller.bandwidths.surface_rad_per_s");
        let e = resolved("kind = \"et_eso_dsc\"\nbandwidths = { observer = 4 }").unwrap_err();
        assert_eq!(e.key, "controller.bandwidths.observer");
    }

    #[test]
    fn a_law_without_bandwidths_is_untouched() {
        let law = "kind = \"et_eso_dsc\"\nk1 = 0.8";
        let mut t: toml::Table = format!("[controller]\n{law}").parse().unwrap();
        assert!(!resolve(Path::new("s.toml"), &mut t).unwrap());
        assert_eq!(
            t,
            format!("[controller]\n{law}")
                .parse::<toml::Table>()
                .unwrap()
        );
    }
}
