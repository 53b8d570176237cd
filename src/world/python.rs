//! The embedded Python side of the SUMO world: python_bridge/platoon_bridge imported with the
//! project venv's packages, and its errors turned into bad input or failures.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use pyo3::prelude::*;

use crate::error::InputError;

/// Where the Python side lives: PLATOON_HOME, or the source tree this binary was built from.
pub fn project_root() -> PathBuf {
    std::env::var_os("PLATOON_HOME")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")))
}

const FIX: &str = "run `make venv` in the repository (it creates .venv with the pinned libsumo)";

fn venv_site_packages(root: &Path) -> anyhow::Result<PathBuf> {
    let lib = root.join(".venv").join("lib");
    let entries = std::fs::read_dir(&lib).map_err(|_| {
        anyhow!(
            "the project venv {} is missing: {FIX}",
            root.join(".venv").display()
        )
    })?;
    entries
        .filter_map(Result::ok)
        .map(|e| e.path().join("site-packages"))
        .find(|p| p.is_dir())
        .ok_or_else(|| anyhow!("no site-packages under {}: {FIX}", lib.display()))
}

/// Imports platoon_bridge into the embedded interpreter, with the venv's packages on its path.
pub fn import_bridge(py: Python<'_>) -> anyhow::Result<Bound<'_, PyModule>> {
    let root = project_root();
    let site_packages = venv_site_packages(&root)?;
    let path = py.import("sys")?.getattr("path")?;
    path.call_method1(
        "insert",
        (0, root.join("python_bridge").display().to_string()),
    )?;
    py.import("site")?
        .call_method1("addsitedir", (site_packages.display().to_string(),))?;
    py.import("libsumo")
        .map_err(|e| anyhow!("cannot import libsumo ({e}): {FIX}"))?;
    Ok(py.import("platoon_bridge")?)
}

/// A ValueError from the bridge is bad input (exit 2); anything else is a failure.
pub fn bridge_error(py: Python<'_>, e: PyErr, file: &Path, key: &str) -> anyhow::Error {
    if e.is_instance_of::<pyo3::exceptions::PyValueError>(py) {
        let msg = e.value(py).to_string();
        InputError::new(file, key, msg).into()
    } else {
        anyhow!("SUMO bridge: {e}")
    }
}
