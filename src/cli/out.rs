//! Checks an output path (`--out`) before anything runs: a directory we can write, or can create,
//! on a real filesystem. Leaves nothing behind: what the probe creates, it removes.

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
