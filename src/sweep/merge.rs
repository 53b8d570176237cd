//! Joining the shards of one sweep, run on any machines, into one sweep directory. Shards of
//! another sweep (scenario, grid, objectives, law, backend or program version), a missing or
//! repeated shard, and an unfinished shard are refused.

use std::path::{Path, PathBuf};

use super::journal::{self, Manifest, Shard};
use super::row::RunRow;
use crate::error::InputError;

/// Reads the shard directories `dirs` and returns the whole sweep's manifest and runs, in run order.
pub fn merge(dirs: &[PathBuf]) -> Result<(Manifest, Vec<RunRow>), InputError> {
    let first = dirs.first().ok_or_else(|| {
        InputError::new(Path::new("."), "(arguments)", "no shard directories given")
    })?;
    let base = Manifest::load(first)?;
    let count = base.shard.count;
    let mut seen: Vec<Option<&Path>> = vec![None; count as usize];
    let mut runs: Vec<RunRow> = Vec::new();
    for dir in dirs {
        let m = Manifest::load(dir)?;
        let manifest_path = dir.join(journal::MANIFEST);
        if let Some(field) = base.differs(&m) {
            return Err(InputError::new(
                &manifest_path,
                field,
                format!(
                    "differs from {}'s: a shard of another sweep",
                    first.display()
                ),
            ));
        }
        if m.shard.count != count {
            return Err(InputError::new(
                &manifest_path,
                "shard.count",
                format!(
                    "is {}, but {} is one of {count} shards",
                    m.shard.count,
                    first.display()
                ),
            ));
        }
        let slot = &mut seen[m.shard.index as usize - 1];
        if let Some(other) = slot {
            return Err(InputError::new(
                &manifest_path,
                "shard.index",
                format!(
                    "shard {}/{count} is also {}",
                    m.shard.index,
                    other.display()
                ),
            ));
        }
        *slot = Some(dir);
        let rows = journal::read_table(dir, &m)?;
        let want = (0..m.grid.len()).filter(|&r| m.shard.holds(r)).count();
        if rows.len() != want {
            return Err(InputError::new(
                &dir.join(journal::TABLE),
                "(runs)",
                format!(
                    "holds {} of shard {}/{count}'s {want} runs: finish it (run its command again) before merging",
                    rows.len(),
                    m.shard.index
                ),
            ));
        }
        runs.extend(rows);
    }
    if let Some(k) = seen.iter().position(Option::is_none) {
        return Err(InputError::new(
            first,
            "(shards)",
            format!("shard {}/{count} is missing", k + 1),
        ));
    }
    runs.sort_by_key(|r| r.run);
    Ok((
        Manifest {
            shard: Shard::WHOLE,
            ..base
        },
        runs,
    ))
}

/// Writes a merged sweep into `out`, which must not hold another sweep.
pub fn write(out: &Path, manifest: &Manifest, runs: &[RunRow]) -> anyhow::Result<()> {
    manifest.claim(out)?;
    std::fs::create_dir_all(out)?;
    manifest.write(out)?;
    journal::write_table(out, manifest, runs)
}
