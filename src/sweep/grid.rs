//! The grid of a sweep: seeds times every `--set key=v1,v2,...`, in a fixed order, and the
//! scenario each point runs. Pure: the scenario text is given.

use std::path::Path;

use crate::error::InputError;
use crate::scenario::Scenario;

/// One varied scenario key and its values, as written (`controller.k3=100,300`).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Axis {
    pub key: String,
    pub values: Vec<String>,
}

/// Seeds times axes. Points are numbered in row-major order, seeds innermost.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Grid {
    pub seeds: Vec<u64>,
    pub axes: Vec<Axis>,
}

/// One run of the grid.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Point {
    /// Its index in the grid, from 0.
    pub run: u64,
    pub seed: u64,
    /// One value per axis, in axis order.
    pub settings: Vec<String>,
}

/// Parses `1..1000` (inclusive), `7` or `1,2,5`.
pub fn parse_seeds(text: &str) -> Result<Vec<u64>, String> {
    let number = |s: &str| {
        s.trim()
            .parse::<u64>()
            .map_err(|e| format!("`{s}` is not a seed (a whole number >= 0): {e}"))
    };
    let seeds: Vec<u64> = match text.split_once("..") {
        Some((a, b)) => {
            let (a, b) = (number(a)?, number(b.trim_start_matches('='))?);
            if a > b {
                return Err(format!("range {a}..{b} is empty"));
            }
            (a..=b).collect()
        }
        None => text.split(',').map(number).collect::<Result<_, _>>()?,
    };
    let mut sorted = seeds.clone();
    sorted.sort_unstable();
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!("seed {} is listed twice", w[0]));
    }
    Ok(seeds)
}

/// Parses `key=v1,v2,...`.
pub fn parse_axis(text: &str) -> Result<Axis, String> {
    let (key, values) = text
        .split_once('=')
        .ok_or_else(|| format!("`{text}` is not key=v1,v2,..."))?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(format!(
            "`{key}` is not a dotted scenario key such as controller.k3"
        ));
    }
    if key == "run.seed" {
        return Err("vary the seed with --seeds, not --set run.seed".into());
    }
    let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
    if values.iter().any(String::is_empty) {
        return Err(format!("`{text}` has an empty value"));
    }
    Ok(Axis {
        key: key.to_string(),
        values,
    })
}

impl Grid {
    /// Number of runs.
    pub fn len(&self) -> u64 {
        self.axes
            .iter()
            .map(|a| a.values.len() as u64)
            .product::<u64>()
            * self.seeds.len() as u64
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Point `run` (< len).
    pub fn point(&self, run: u64) -> Point {
        let mut rest = run / self.seeds.len() as u64;
        let seed = self.seeds[(run % self.seeds.len() as u64) as usize];
        let mut settings = vec![String::new(); self.axes.len()];
        for (k, a) in self.axes.iter().enumerate().rev() {
            let n = a.values.len() as u64;
            settings[k] = a.values[(rest % n) as usize].clone();
            rest /= n;
        }
        Point {
            run,
            seed,
            settings,
        }
    }

    /// The settings of every distinct combination of axis values, in grid order.
    pub fn settings(&self) -> Vec<Vec<String>> {
        let seeds = self.seeds.len() as u64;
        (0..self.len() / seeds.max(1))
            .map(|k| self.point(k * seeds).settings)
            .collect()
    }

    /// The scenario of `point`: the text with every axis key and `run.seed` set.
    pub fn scenario(&self, path: &Path, text: &str, point: &Point) -> Result<Scenario, InputError> {
        let mut doc: toml_edit::DocumentMut = text
            .parse()
            .map_err(|e: toml_edit::TomlError| InputError::new(path, "(file)", e.to_string()))?;
        set(&mut doc, "run.seed", toml_edit::value(point.seed as i64));
        for (a, v) in self.axes.iter().zip(&point.settings) {
            let value = parse_value(v)
                .map_err(|reason| InputError::new(path, format!("--set {}", a.key), reason))?;
            set(&mut doc, &a.key, toml_edit::Item::Value(value));
        }
        let varied = doc.to_string();
        Scenario::parse(path, &varied).map_err(|e| {
            let at = self
                .axes
                .iter()
                .zip(&point.settings)
                .map(|(a, v)| format!("{}={v}", a.key))
                .chain(std::iter::once(format!("seed {}", point.seed)))
                .collect::<Vec<_>>()
                .join(", ");
            // The line numbers of a TOML error count in the varied text, not the file: drop them.
            let reason = match e.reason.split_once(": ") {
                Some((line, rest)) if line.starts_with("line ") => rest,
                _ => e.reason.as_str(),
            };
            InputError::new(path, e.key.clone(), format!("{reason} (with {at})"))
        })
    }
}

/// A value as TOML reads it (`300`, `0.1`, `true`, `"bernoulli"`); a bare word is a string.
fn parse_value(text: &str) -> Result<toml_edit::Value, String> {
    match text.parse::<toml_edit::Value>() {
        Ok(v) => Ok(v),
        Err(_) if text.chars().all(|c| c.is_alphanumeric() || c == '_') => Ok(text.into()),
        Err(e) => Err(format!("`{text}` is not a TOML value: {e}")),
    }
}

/// Sets dotted `key`, making the tables on its way.
fn set(doc: &mut toml_edit::DocumentMut, key: &str, value: toml_edit::Item) {
    let parts: Vec<&str> = key.split('.').collect();
    let (last, tables) = parts.split_last().expect("a non-empty key");
    let mut item = doc.as_item_mut();
    for t in tables {
        if item.get(t).is_none() {
            item[t] = toml_edit::table();
        }
        item = &mut item[t];
    }
    item[last] = value;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_parse_as_ranges_and_lists() {
        assert_eq!(parse_seeds("1..4").unwrap(), [1, 2, 3, 4]);
        assert_eq!(parse_seeds("5,2").unwrap(), [5, 2]);
        assert!(parse_seeds("4..1").unwrap_err().contains("empty"));
        assert!(parse_seeds("1,1").unwrap_err().contains("twice"));
        assert!(parse_seeds("a").is_err());
    }

    #[test]
    fn points_enumerate_the_product_seeds_innermost() {
        let g = Grid {
            seeds: vec![1, 2],
            axes: vec![
                parse_axis("a.x=1,2,3").unwrap(),
                parse_axis("b=p,q").unwrap(),
            ],
        };
        assert_eq!(g.len(), 12);
        let p = g.point(7);
        assert_eq!(
            (p.seed, p.settings.clone()),
            (2, vec!["2".into(), "q".into()])
        );
        assert_eq!(g.settings().len(), 6);
        let all: std::collections::BTreeSet<_> = (0..12)
            .map(|k| (g.point(k).seed, g.point(k).settings))
            .collect();
        assert_eq!(all.len(), 12);
    }

    #[test]
    fn axes_refuse_what_is_not_a_key_and_values() {
        assert!(parse_axis("k3").is_err());
        assert!(parse_axis("controller..k3=1").is_err());
        assert!(parse_axis("controller.k3=1,,2").is_err());
        assert!(parse_axis("run.seed=1").is_err());
    }

    #[test]
    fn values_set_nested_keys_and_keep_types() {
        let mut doc: toml_edit::DocumentMut = "[controller]\nk3 = 300.0 # gain\n".parse().unwrap();
        set(
            &mut doc,
            "controller.k3",
            toml_edit::Item::Value(parse_value("100").unwrap()),
        );
        set(
            &mut doc,
            "radio.loss.model",
            toml_edit::Item::Value(parse_value("bernoulli").unwrap()),
        );
        let t: toml::Table = doc.to_string().parse().unwrap();
        assert_eq!(t["controller"]["k3"].as_integer(), Some(100));
        assert_eq!(t["radio"]["loss"]["model"].as_str(), Some("bernoulli"));
    }
}
