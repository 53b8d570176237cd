//! Embeds an rpath to the libpython that pyo3 was configured against, so the
//! binary does not pick up a different system libpython at run time; and the git commit the
//! program was built from (PLATOON_COMMIT), which sweeps record to refuse shards of another build.
use std::path::Path;
use std::process::Command;

fn main() {
    pyo3_build_config::add_libpython_rpath_link_args();
    let commit = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=PLATOON_COMMIT={commit}");
    for p in [".git/HEAD", ".git/refs", ".git/packed-refs"] {
        if Path::new(p).exists() {
            println!("cargo:rerun-if-changed={p}");
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
