//! A sweep's directory: sweep.json says which sweep it is, sweep.csv holds every finished run.
//! Runs are appended whole as they finish, so an interrupted sweep leaves a consistent table that
//! the same command resumes; at the end the table is rewritten in run order.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::Context;

use super::grid::Grid;
use super::row::RunRow;
use crate::error::InputError;

pub const MANIFEST: &str = "sweep.json";
pub const TABLE: &str = "sweep.csv";

/// Which share of the grid a directory holds: runs with `run % count == index - 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Parses `i/n` with 1 <= i <= n.
    pub fn parse(text: &str) -> Result<Self, String> {
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| format!("`{text}` is not i/n, e.g. 2/8"))?;
        let num = |s: &str| {
            s.trim()
                .parse::<u64>()
                .map_err(|e| format!("`{s}` in `{text}`: {e}"))
        };
        let (index, count) = (num(i)?, num(n)?);
        if count == 0 || index == 0 || index > count {
            return Err(format!("`{text}` needs 1 <= i <= n"));
        }
        Ok(Self { index, count })
    }

    pub fn holds(self, run: u64) -> bool {
        run % self.count == self.index - 1
    }
}

/// What makes two sweep directories the same sweep (apart from the shard).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// The package version and the git commit it was built from.
    pub program_version: String,
    pub scenario: String,
    /// `Scenario::fingerprint` of the scenario file as given (under its law).
    pub scenario_fingerprint: String,
    /// The objectives the rows were judged by.
    pub objectives: serde_json::Value,
    pub law: Option<String>,
    pub backend: String,
    pub followers: usize,
    pub grid: Grid,
    pub shard: Shard,
}

impl Manifest {
    /// The first field in which `self` and `other` differ, ignoring the shard.
    pub fn differs(&self, other: &Manifest) -> Option<&'static str> {
        let fields: [(&str, bool); 8] = [
            (
                "program_version",
                self.program_version == other.program_version,
            ),
            ("scenario", self.scenario == other.scenario),
            (
                "scenario_fingerprint",
                self.scenario_fingerprint == other.scenario_fingerprint,
            ),
            ("objectives", self.objectives == other.objectives),
            ("law", self.law == other.law),
            ("backend", self.backend == other.backend),
            ("followers", self.followers == other.followers),
            ("grid", self.grid == other.grid),
        ];
        fields.into_iter().find(|(_, same)| !same).map(|(f, _)| f)
    }

    /// Refuses `dir` when its sweep.json is another sweep's or another shard's; says whether
    /// it holds this one.
    pub fn claim(&self, dir: &Path) -> Result<bool, InputError> {
        let path = dir.join(MANIFEST);
        if !path.is_file() {
            return Ok(false);
        }
        let old = Manifest::load(dir)?;
        match old
            .differs(self)
            .or((old.shard != self.shard).then_some("shard"))
        {
            None => Ok(true),
            Some(field) => Err(InputError::new(
                &path,
                field,
                format!(
                    "differs from this sweep's: {} holds another sweep (choose another --out, or delete it)",
                    dir.display()
                ),
            )),
        }
    }

    /// sweep.csv's header.
    pub fn header(&self) -> Vec<String> {
        let keys: Vec<String> = self.grid.axes.iter().map(|a| a.key.clone()).collect();
        super::row::header(&keys, &self.windows())
    }

    /// The objectives' windows, as the rows hold them.
    pub fn windows(&self) -> Vec<[f64; 2]> {
        serde_json::from_value(self.objectives["windows_s"].clone()).unwrap_or_default()
    }

    /// Reads `dir`/sweep.json.
    pub fn load(dir: &Path) -> Result<Self, InputError> {
        let path = dir.join(MANIFEST);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            InputError::new(
                &path,
                "(file)",
                format!("cannot read: {e} (is {} a sweep directory?)", dir.display()),
            )
        })?;
        serde_json::from_str(&text).map_err(|e| {
            InputError::new(
                &path,
                format!("line {}", e.line()),
                format!("malformed: {e}"),
            )
        })
    }

    pub fn write(&self, dir: &Path) -> anyhow::Result<()> {
        let path = dir.join(MANIFEST);
        let text = serde_json::to_string_pretty(self)? + "\n";
        write_atomically(&path, text.as_bytes())
    }
}

/// Writes `path` through a temporary file and a rename: readers see the old or the new file.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut tmp = tempfile::NamedTempFile::new_in(dir)
        .with_context(|| format!("creating a temporary file in {}", dir.display()))?;
    tmp.write_all(bytes)
        .and_then(|_| tmp.as_file().sync_all())
        .with_context(|| format!("writing {}", path.display()))?;
    tmp.persist(path)
        .with_context(|| format!("replacing {}", path.display()))?;
    Ok(())
}

/// Reads sweep.csv: the runs whose every follower's line is there, in file order. A torn last
/// line (a sweep killed mid-write) is dropped; anything else malformed is an input error.
pub fn read_table(dir: &Path, m: &Manifest) -> Result<Vec<RunRow>, InputError> {
    let path = dir.join(TABLE);
    let bytes = std::fs::read(&path)
        .map_err(|e| InputError::new(&path, "(file)", format!("cannot read: {e}")))?;
    let torn = !bytes.is_empty() && !bytes.ends_with(b"\n");
    let mut reader = csv::ReaderBuilder::new()
        .flexible(true)
        .from_reader(&bytes[..]);
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| InputError::new(&path, "line 1", e.to_string()))?
        .iter()
        .map(String::from)
        .collect();
    if header != m.header() {
        return Err(InputError::new(
            &path,
            "line 1",
            format!(
                "header `{}` is not this sweep's `{}`",
                header.join(","),
                m.header().join(",")
            ),
        ));
    }
    let (keys, windows) = (m.grid.axes.len(), m.windows().len());
    let records: Vec<_> = reader.records().collect();
    let last = records.len();
    let mut runs: Vec<RunRow> = Vec::new();
    for (k, rec) in records.into_iter().enumerate() {
        let line = format!("line {}", k + 2);
        let parsed = rec
            .map_err(|e| e.to_string())
            .and_then(|r| RunRow::parse(&r, keys, windows));
        let row = match parsed {
            Ok(r) => r,
            Err(_) if torn && k + 1 == last => break,
            Err(e) => return Err(InputError::new(&path, line, e)),
        };
        match runs.last_mut() {
            Some(r) if r.run == row.run => r.followers.extend(row.followers),
            _ => runs.push(row),
        }
    }
    runs.retain(|r| r.followers.len() == m.followers);
    Ok(runs)
}

/// sweep.csv, open for appending whole runs.
pub struct Journal {
    dir: PathBuf,
    manifest: Manifest,
    file: Mutex<File>,
}

impl Journal {
    /// Opens the sweep in `dir`, creating it, or resuming it when sweep.json says it is the same
    /// sweep; returns the runs already done. Another sweep's directory is an input error.
    pub fn open(dir: &Path, manifest: Manifest) -> anyhow::Result<(Self, Vec<RunRow>)> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let done = if manifest.claim(dir)? {
            if dir.join(TABLE).is_file() {
                read_table(dir, &manifest)?
            } else {
                Vec::new()
            }
        } else if dir.join(TABLE).is_file() {
            // A table without its manifest cannot be told apart from another sweep's: keep it.
            return Err(InputError::new(
                &dir.join(TABLE),
                "(file)",
                format!(
                    "exists without {MANIFEST}: {} may hold another sweep (choose another --out, or delete it)",
                    dir.display()
                ),
            )
            .into());
        } else {
            Vec::new()
        };
        manifest.write(dir)?;
        // Rewritten without any torn line or partial run, so that appends start clean.
        write_table(dir, &manifest, &done)?;
        let file = OpenOptions::new()
            .append(true)
            .open(dir.join(TABLE))
            .with_context(|| format!("opening {}", dir.join(TABLE).display()))?;
        let journal = Self {
            dir: dir.to_path_buf(),
            manifest,
            file: Mutex::new(file),
        };
        Ok((journal, done))
    }

    /// Appends a finished run's lines and flushes them to disk.
    pub fn append(&self, row: &RunRow) -> anyhow::Result<()> {
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        for r in row.records() {
            w.write_record(&r)?;
        }
        let bytes = w.into_inner().context("formatting a sweep row")?;
        let mut file = self
            .file
            .lock()
            .expect("no writer panicked holding the table");
        file.write_all(&bytes)
            .and_then(|_| file.sync_data())
            .with_context(|| format!("writing {}", self.dir.join(TABLE).display()))
    }

    /// Rewrites sweep.csv in run order and returns its runs.
    pub fn finish(self) -> anyhow::Result<Vec<RunRow>> {
        drop(self.file);
        let mut runs = read_table(&self.dir, &self.manifest)?;
        runs.sort_by_key(|r| r.run);
        write_table(&self.dir, &self.manifest, &runs)?;
        Ok(runs)
    }
}

/// Writes sweep.csv with `runs` in the given order.
pub fn write_table(dir: &Path, m: &Manifest, runs: &[RunRow]) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(m.header())?;
    for run in runs {
        for r in run.records() {
            w.write_record(&r)?;
        }
    }
    let bytes = w.into_inner().context("formatting sweep.csv")?;
    write_atomically(&dir.join(TABLE), &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_split_the_grid_exactly_once() {
        let shards: Vec<Shard> = (1..=3)
            .map(|i| Shard::parse(&format!("{i}/3")).unwrap())
            .collect();
        for run in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.holds(run)).count(), 1);
        }
        assert!(Shard::parse("0/3").is_err());
        assert!(Shard::parse("4/3").is_err());
        assert!(Shard::parse("3").is_err());
    }
}
