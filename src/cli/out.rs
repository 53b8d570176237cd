//! Output folders (`--out`). Before anything runs, `check_out` refuses a folder we cannot write,
//! or one holding files no platoon command wrote; it leaves nothing behind. After every check,
//! `prepare` makes the folder this run's alone: it removes what an earlier run left (every file,
//! whatever command wrote it) and marks the folder with [`MARKER`].

use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use crate::InputError;

fn refuse(flag: &str, path: &Path, reason: impl std::fmt::Display) -> InputError {
    InputError::new(
        Path::new("(command line)"),
        flag,
        format!("{}: {reason}", path.display()),
    )
}

/// Filesystems that hold no files of ours, by statfs f_type (linux/magic.h).
const PSEUDO: &[(i64, &str)] = &[
    (0x9fa0, "proc"),
    (0x6265_6572, "sysfs"),
    (0x1cd1, "devpts"),
    (0x0027_e0eb, "cgroup"),
    (0x6367_7270, "cgroup2"),
    (0x6462_6720, "debugfs"),
    (0x7472_6163, "tracefs"),
    (0x7363_6673, "securityfs"),
    (0x6165_676c, "pstore"),
    (0xcafe_4a11, "bpf"),
    (0x6265_6570, "configfs"),
    (0xde5e_81e4, "efivarfs"),
    (0xf97c_ff8c, "selinuxfs"),
    (0x1980_0202, "mqueue"),
    (0x6573_5543, "fusectl"),
    (0x4249_4e4d, "binfmt_misc"),
    (0x6e73_6673, "nsfs"),
    (0x9584_58f6, "hugetlbfs"),
];

/// The pseudo-filesystem `dir` is on, if it is on one.
fn pseudo_fs(dir: &Path) -> Option<&'static str> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut st: libc::statfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statfs(c.as_ptr(), &mut st) } != 0 {
        return None;
    }
    let kind = st.f_type as i64;
    PSEUDO.iter().find(|(m, _)| *m == kind).map(|(_, n)| *n)
}

fn reason(e: &std::io::Error) -> String {
    match e.kind() {
        ErrorKind::PermissionDenied => "permission denied".into(),
        ErrorKind::ReadOnlyFilesystem => "on a read-only filesystem".into(),
        ErrorKind::StorageFull => "no space left on the device".into(),
        _ => e.to_string(),
    }
}

/// Refuses `dir` as the directory of `flag` unless it is one we can write, or can create, on a
/// real filesystem. Creates nothing that outlives the call.
pub fn check_dir(dir: &Path, flag: &str) -> Result<(), InputError> {
    let abs = std::path::absolute(dir).map_err(|e| refuse(flag, dir, reason(&e)))?;
    // The nearest ancestor that exists (following symlinks), and the directories below it to create.
    let mut missing: Vec<PathBuf> = Vec::new();
    let mut base = abs.as_path();
    loop {
        match std::fs::metadata(base) {
            Ok(m) if m.is_dir() => break,
            Ok(_) if base == abs => return Err(refuse(flag, dir, "is an existing file")),
            Ok(_) => {
                let why = format!("{} is an existing file, not a directory", base.display());
                return Err(refuse(flag, dir, why));
            }
            Err(e) if matches!(e.kind(), ErrorKind::NotFound | ErrorKind::NotADirectory) => {
                missing.push(base.to_path_buf());
                base = base.parent().unwrap_or(Path::new("/"));
            }
            Err(e) => {
                let why = format!("{}: {}", base.display(), reason(&e));
                return Err(refuse(flag, dir, why));
            }
        }
    }
    if let Some(fs) = pseudo_fs(base) {
        return Err(refuse(flag, dir, format!("on a pseudo-filesystem ({fs})")));
    }
    // Create what is missing, try a file in it, then remove all of it again.
    let mut created: Vec<&PathBuf> = Vec::new();
    let mut result = Ok(());
    for d in missing.iter().rev() {
        match std::fs::create_dir(d) {
            Ok(()) => created.push(d),
            Err(e) => {
                result = Err(refuse(flag, dir, reason(&e)));
                break;
            }
        }
    }
    if result.is_ok() {
        let probe = tempfile::Builder::new()
            .prefix(".platoon-probe-")
            .tempfile_in(&abs);
        if let Err(e) = probe {
            result = Err(refuse(flag, dir, reason(&e)));
        }
    }
    for d in created.iter().rev() {
        let _ = std::fs::remove_dir(d);
    }
    result
}

/// The file that marks a folder as a platoon command's output; it holds the command line.
pub const MARKER: &str = ".platoon-out";

/// What `dir` holds besides [`MARKER`]; nothing when it is missing; and whether it is marked.
fn contents(dir: &Path) -> std::io::Result<(Vec<PathBuf>, bool)> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok((Vec::new(), false)),
        Err(e) => return Err(e),
    };
    let mut held = Vec::new();
    let mut marked = false;
    for e in entries {
        let e = e?;
        if e.file_name() == MARKER {
            marked = true;
        } else {
            held.push(e.path());
        }
    }
    held.sort();
    Ok((held, marked))
}

/// Why `dir` cannot be replaced: it holds files and no [`MARKER`].
fn foreign(dir: &Path, held: &[PathBuf]) -> String {
    let names: Vec<String> = held
        .iter()
        .take(3)
        .filter_map(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .collect();
    let more = if held.len() > 3 { ", ..." } else { "" };
    format!(
        "holds files no platoon command wrote ({}{more}; no {MARKER}): pass a new or empty folder, or empty {} yourself",
        names.join(", "),
        dir.display()
    )
}

/// Refuses `dir` as the output folder of `flag` unless [`check_dir`] passes and it is missing,
/// empty or an earlier platoon output (marked), which [`prepare`] will replace.
pub fn check_out(dir: &Path, flag: &str) -> Result<(), InputError> {
    check_dir(dir, flag)?;
    let (held, marked) = contents(dir).map_err(|e| refuse(flag, dir, reason(&e)))?;
    if marked || held.is_empty() {
        return Ok(());
    }
    Err(refuse(flag, dir, foreign(dir, &held)))
}

/// Makes `dir` this run's folder: removes everything an earlier run left in it (a folder
/// [`check_out`] passed), creates it and writes [`MARKER`]. Call after the last check, before
/// the first write.
pub fn prepare(dir: &Path) -> anyhow::Result<()> {
    use anyhow::Context;
    let (held, marked) = contents(dir).with_context(|| format!("reading {}", dir.display()))?;
    anyhow::ensure!(marked || held.is_empty(), "{}", foreign(dir, &held));
    for p in &held {
        let is_dir = std::fs::symlink_metadata(p).is_ok_and(|m| m.is_dir());
        let removed = if is_dir {
            std::fs::remove_dir_all(p)
        } else {
            std::fs::remove_file(p)
        };
        removed.with_context(|| format!("removing {} of an earlier run", p.display()))?;
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let marker = dir.join(MARKER);
    std::fs::write(&marker, super::command_line() + "\n")
        .with_context(|| format!("writing {}", marker.display()))
}

/// Refuses `file` as the output file of `flag` unless its directory passes [`check_dir`] and
/// the file itself is not a directory.
pub fn check_file(file: &Path, flag: &str) -> Result<(), InputError> {
    if file.is_dir() {
        return Err(refuse(flag, file, "is an existing directory, not a file"));
    }
    let parent = match file.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    check_dir(parent, flag)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_directory_passes_and_is_not_left_behind() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("a/b/c");
        check_dir(&out, "--out").unwrap();
        assert!(!tmp.path().join("a").exists());
    }

    #[test]
    fn an_earlier_run_is_replaced_and_foreign_files_are_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        prepare(&out).unwrap();
        std::fs::write(out.join("check.json"), "{}").unwrap();
        std::fs::create_dir(out.join("sub")).unwrap();
        check_out(&out, "--out").unwrap();
        prepare(&out).unwrap();
        let (held, marked) = contents(&out).unwrap();
        assert!(marked && held.is_empty(), "{held:?}");
        let mine = tmp.path().join("mine");
        std::fs::create_dir(&mine).unwrap();
        std::fs::write(mine.join("notes.txt"), "x").unwrap();
        let e = check_out(&mine, "--out").unwrap_err();
        assert!(
            e.reason.contains("notes.txt") && e.reason.contains(MARKER),
            "{e}"
        );
        assert!(prepare(&mine).is_err());
        assert!(mine.join("notes.txt").exists());
    }

    #[test]
    fn a_file_below_a_file_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        std::fs::write(tmp.path().join("f"), "x").unwrap();
        let e = check_dir(&tmp.path().join("f/sub"), "--out").unwrap_err();
        assert!(
            e.reason.contains("is an existing file, not a directory"),
            "{e}"
        );
    }
}
