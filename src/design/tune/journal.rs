//! The tune's journal, `<out>/journal.jsonl`: a header line naming what the evaluations depend
//! on (scenario, objectives, seed, draws, ranges), then one line per evaluated candidate, its
//! ln-space point and its evaluation. `--resume` reads it back into a cache keyed by the point's
//! bits; a line cut short by an interruption is dropped.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::Path;

use anyhow::Context;
use serde::{Deserialize, Serialize};

use super::Evaluation;
use crate::error::InputError;

/// The journal's file name in the output directory.
pub const FILE: &str = "journal.jsonl";

/// What every journalled evaluation depends on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub scenario_fingerprint: String,
    pub objectives: serde_json::Value,
    pub seed: u64,
    pub mc_draws: u64,
    pub corner_disturbance: super::CornerDisturbance,
    pub ranges: Vec<(String, f64, f64)>,
    pub program_version: String,
}

#[derive(Serialize, Deserialize)]
struct Line {
    x: Vec<f64>,
    evaluation: Evaluation,
}

/// Evaluations by the bits of their ln-space point.
pub type Cache = BTreeMap<Vec<u64>, Evaluation>;

/// The cache key of `x`.
pub fn key(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// Appends evaluations to the journal.
pub struct Writer {
    file: File,
}

impl Writer {
    /// Appends one evaluation and flushes it to the file.
    pub fn append(&mut self, x: &[f64], e: &Evaluation) -> anyhow::Result<()> {
        let mut line = serde_json::to_string(&Line {
            x: x.to_vec(),
            evaluation: e.clone(),
        })?;
        line.push('\n');
        self.file
            .write_all(line.as_bytes())
            .and_then(|_| self.file.sync_data())
            .context("writing the tune journal")
    }
}

/// Opens `<dir>/journal.jsonl`: a new one (replacing an old one) or, with `resume`, the old one
/// read back; its header must match `header`.
pub fn open(dir: &Path, header: &Header, resume: bool) -> anyhow::Result<(Writer, Cache)> {
    let path = dir.join(FILE);
    let mut cache = Cache::new();
    if resume {
        let f = File::open(&path).map_err(|e| {
            InputError::new(&path, "--resume", format!("no journal to resume: {e}"))
        })?;
        let mut lines = BufReader::new(f).lines();
        let first = lines.next().transpose()?.unwrap_or_default();
        let old: Header = serde_json::from_str(&first)
            .map_err(|e| InputError::new(&path, "--resume", format!("bad header: {e}")))?;
        if old != *header {
            return Err(InputError::new(
                &path,
                "--resume",
                "the journal is of another scenario, objectives, seed, draw count, ranges or \
                 program version: rerun without --resume",
            )
            .into());
        }
        let mut valid = 0;
        for line in lines {
            let Ok(line) = line else { break };
            let Ok(l) = serde_json::from_str::<Line>(&line) else {
                break;
            };
            cache.insert(key(&l.x), l.evaluation);
            valid += 1;
        }
        // Rewrite without a cut line, then append.
        let mut text = serde_json::to_string(header)? + "\n";
        let entries: Vec<String> = std::fs::read_to_string(&path)?
            .lines()
            .skip(1)
            .take(valid)
            .map(|l| l.to_string() + "\n")
            .collect();
        text.extend(entries);
        crate::design::tune::write_atomic(&path, text.as_bytes())?;
    } else {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let text = serde_json::to_string(header)? + "\n";
        crate::design::tune::write_atomic(&path, text.as_bytes())?;
    }
    let file = OpenOptions::new()
        .append(true)
        .open(&path)
        .with_context(|| format!("opening {}", path.display()))?;
    Ok((Writer { file }, cache))
}
