//! Per-run credentials: what lets `platoon control` and observers on the same host join a bridge
//! that listens on a network endpoint, and nobody else.
//!
//! The bridge writes `<runtime dir>/<platoon>.json` (the logins, its pid) and `<platoon>.users`
//! (Zenoh's user:password dictionary), both mode 0600 in a directory only the user can enter, and
//! removes them when it closes. The runtime dir is `$XDG_RUNTIME_DIR/platoon`, else `/tmp/platoon-<uid>`.

use std::fs::{DirBuilder, OpenOptions};
use std::io::Write;
use std::os::unix::fs::{DirBuilderExt, MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

use anyhow::Context;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// One Zenoh user/password login.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Login {
    pub user: String,
    pub password: String,
}

/// The credential file's content.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Credentials {
    pub platoon: String,
    /// The bridge that wrote the file (a second bridge for the same platoon refuses while it lives).
    pub bridge_pid: u32,
    /// May publish commands, V2V and controller claims.
    pub controller: Login,
    /// May only subscribe (and declare an observer token).
    pub observer: Login,
    /// An observer that may also request gain changes.
    pub operator: Login,
}

/// The Zenoh user name of each role.
pub const CONTROLLER_USER: &str = "controller";
pub const OBSERVER_USER: &str = "observer";
pub const OPERATOR_USER: &str = "operator";

/// The per-user directory for sockets and credentials, created 0700 and checked to be ours and private.
pub fn runtime_dir() -> anyhow::Result<PathBuf> {
    let uid = unsafe { libc::getuid() };
    let dir = match std::env::var_os("XDG_RUNTIME_DIR").filter(|v| !v.is_empty()) {
        Some(base) => PathBuf::from(base).join("platoon"),
        None => std::env::temp_dir().join(format!("platoon-{uid}")),
    };
    DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(&dir)
        .with_context(|| format!("creating the private directory {}", dir.display()))?;
    let meta =
        std::fs::symlink_metadata(&dir).with_context(|| format!("reading {}", dir.display()))?;
    anyhow::ensure!(
        meta.is_dir() && meta.uid() == uid && meta.permissions().mode() & 0o077 == 0,
        "{} must be a directory owned by uid {uid} with mode 0700 (it is uid {}, mode {:o}); remove it or set XDG_RUNTIME_DIR",
        dir.display(),
        meta.uid(),
        meta.permissions().mode() & 0o7777
    );
    Ok(dir)
}

/// Where the credential file of `platoon` lives by default.
pub fn default_path(platoon: &str) -> anyhow::Result<PathBuf> {
    Ok(runtime_dir()?.join(format!("{platoon}.json")))
}

/// The credentials a bridge wrote, and the files it removes when dropped.
#[derive(Debug)]
pub struct Issued {
    pub credentials: Credentials,
    pub file: PathBuf,
    pub dictionary: PathBuf,
}

fn password() -> String {
    let bytes: [u8; 24] = rand::rng().random();
    hex::encode(bytes)
}

fn pid_alive(pid: u32) -> bool {
    pid != 0 && unsafe { libc::kill(pid as libc::pid_t, 0) } == 0
}

/// Writes `path` with mode 0600 through a temporary file renamed into place (never half-written).
fn write_private(path: &Path, text: &str) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp");
    let _ = std::fs::remove_file(&tmp);
    let mut f = OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(&tmp)
        .with_context(|| format!("creating {}", tmp.display()))?;
    f.write_all(text.as_bytes())
        .and_then(|_| f.sync_all())
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))
}

impl Issued {
    /// Fresh logins for `platoon`, written to `file` (default: the runtime dir) and its `.users` dictionary.
    ///
    /// Refuses while another live bridge holds the file: two bridges would hand out each other's logins.
    pub fn create(platoon: &str, file: Option<&Path>) -> anyhow::Result<Self> {
        let file = match file {
            Some(f) => f.to_path_buf(),
            None => default_path(platoon)?,
        };
        if let Ok(old) = read(&file) {
            anyhow::ensure!(
                old.bridge_pid == std::process::id() || !pid_alive(old.bridge_pid),
                "another bridge (pid {}) is serving platoon '{platoon}' with the credentials in {}; stop it or choose another --platoon",
                old.bridge_pid,
                file.display()
            );
        }
        let credentials = Credentials {
            platoon: platoon.to_string(),
            bridge_pid: std::process::id(),
            controller: Login {
                user: CONTROLLER_USER.into(),
                password: password(),
            },
            observer: Login {
                user: OBSERVER_USER.into(),
                password: password(),
            },
            operator: Login {
                user: OPERATOR_USER.into(),
                password: password(),
            },
        };
        let dictionary = file.with_extension("users");
        let users: String = [
            &credentials.controller,
            &credentials.observer,
            &credentials.operator,
        ]
        .iter()
        .map(|l| format!("{}:{}\n", l.user, l.password))
        .collect();
        write_private(&dictionary, &users)?;
        write_private(&file, &(serde_json::to_string_pretty(&credentials)? + "\n"))?;
        Ok(Self {
            credentials,
            file,
            dictionary,
        })
    }
}

impl Drop for Issued {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.file);
        let _ = std::fs::remove_file(&self.dictionary);
    }
}

/// Reads a credential file.
pub fn read(file: &Path) -> anyhow::Result<Credentials> {
    let text = std::fs::read_to_string(file)?;
    Ok(serde_json::from_str(&text)?)
}

/// The credentials of `platoon` for a controller, observer or operator: `file`, or the default path.
pub fn find(platoon: &str, file: Option<&Path>) -> anyhow::Result<Credentials> {
    let path = match file {
        Some(f) => f.to_path_buf(),
        None => default_path(platoon)?,
    };
    let c = read(&path).map_err(|e| {
        crate::InputError::new(
            &path,
            "--credentials",
            format!(
                "no usable credentials for platoon '{platoon}' ({e}): a bridge listening on a network endpoint writes them on its host; copy the file and pass --credentials, or run both sides with --insecure"
            ),
        )
    })?;
    if c.platoon != platoon {
        return Err(crate::InputError::new(
            &path,
            "platoon",
            format!(
                "the credentials are for platoon '{}', not '{platoon}'",
                c.platoon
            ),
        )
        .into());
    }
    Ok(c)
}
