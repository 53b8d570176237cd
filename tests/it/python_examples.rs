//! The Python side as tests: every example in python_bridge/examples runs headless with the venv's
//! python and must exit 0 (each checks what it measures and exits 1 naming what did not hold);
//! mypy (strict, configured in python_bridge/pyproject.toml) must pass over platoon_bridge and the
//! examples; the venv must import platoon_bridge from this source tree; and pyproject.toml's
//! dependencies must carry the pins of requirements.txt.
//!
//! watch_platoon.py needs a live run and is run by tests/it/zenoh_python.rs. Needs the venv
//! (`make venv`); without it these tests fail when PLATOON_REQUIRE_PYTHON is set and are skipped
//! with a note otherwise.

use crate::common;

use std::collections::BTreeSet;
use std::fs::File;
use std::path::Path;
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use common::{root, venv_python};

/// Examples run elsewhere, with the test that runs them.
const RUN_ELSEWHERE: &[(&str, &str)] = &[("watch_platoon.py", "tests/it/zenoh_python.rs")];
/// Examples run here (each also has its own #[test] below).
const RUN_HERE: &[&str] = &[
    "smoke_bridge.py",
    "verify_semantics.py",
    "city_check.py",
    "cc_reference.py",
    "cc_probe.py",
    "getters_vs_subscriptions.py",
    "read_trace.py",
];
/// A hung example fails instead of blocking the suite; no test asserts how fast one is.
const LIMIT: Duration = Duration::from_secs(300);

/// What a finished child printed.
struct Ran {
    status: ExitStatus,
    stdout: String,
    stderr: String,
    took: Duration,
}

impl Ran {
    fn show(&self, what: &str) -> String {
        format!(
            "{what}: {} after {:.1} s\n--- stdout:\n{}\n--- stderr:\n{}",
            self.status,
            self.took.as_secs_f64(),
            self.stdout,
            self.stderr
        )
    }
}

/// Runs `python args...` in `cwd` within LIMIT, its output going to files (no pipe can fill up).
fn run_python(python: &Path, args: &[&str], cwd: &Path, what: &str) -> Ran {
    let out_dir = tempfile::tempdir().expect("tempdir");
    let (out, err) = (out_dir.path().join("stdout"), out_dir.path().join("stderr"));
    let start = Instant::now();
    let mut child = Command::new(python)
        .args(args)
        .current_dir(cwd)
        .env_remove("PYTHONPATH")
        .env("PYTHONDONTWRITEBYTECODE", "1")
        // The binary under test, for examples that make a run (read_trace.py).
        .env("PLATOON_BIN", env!("CARGO_BIN_EXE_platoon"))
        .stdin(Stdio::null())
        .stdout(File::create(&out).expect("stdout file"))
        .stderr(File::create(&err).expect("stderr file"))
        .spawn()
        .unwrap_or_else(|e| panic!("start {what} with {}: {e}", python.display()));
    let mut killed = false;
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if start.elapsed() > LIMIT {
            let _ = child.kill();
            killed = true;
            break child.wait().expect("wait");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let ran = Ran {
        status,
        stdout: std::fs::read_to_string(&out).unwrap_or_default(),
        stderr: std::fs::read_to_string(&err).unwrap_or_default(),
        took: start.elapsed(),
    };
    assert!(
        !killed,
        "{}",
        ran.show(&format!("{what} killed after {LIMIT:?}"))
    );
    ran
}

/// Runs python_bridge/examples/<name> from an unrelated directory and asserts exit 0.
fn example(name: &str) {
    let Some(python) = venv_python() else { return };
    let script = root().join("python_bridge/examples").join(name);
    let cwd = tempfile::tempdir().expect("tempdir");
    let ran = run_python(&python, &[script.to_str().unwrap()], cwd.path(), name);
    assert!(ran.status.success(), "{}", ran.show(name));
    eprintln!("{name}: exit 0 in {:.1} s", ran.took.as_secs_f64());
}

#[test]
fn getters_agree_with_vehicle_subscriptions() {
    example("getters_vs_subscriptions.py");
}

#[test]
fn smoke_bridge_example_passes() {
    example("smoke_bridge.py");
}

#[test]
fn verify_semantics_example_passes() {
    example("verify_semantics.py");
}

#[test]
fn city_check_example_passes() {
    example("city_check.py");
}

#[test]
fn cc_reference_matches_sumos_cc_model() {
    example("cc_reference.py");
}

#[test]
fn cc_probe_findings_hold() {
    example("cc_probe.py");
}

#[test]
fn read_trace_reads_trace_parquet_with_pandas_and_polars() {
    example("read_trace.py");
}

#[test]
fn every_example_is_run_by_a_test() {
    let dir = root().join("python_bridge/examples");
    let found: BTreeSet<String> = std::fs::read_dir(&dir)
        .expect("python_bridge/examples")
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".py"))
        .collect();
    let covered: BTreeSet<String> = RUN_HERE
        .iter()
        .copied()
        .chain(RUN_ELSEWHERE.iter().map(|(n, _)| *n))
        .map(String::from)
        .collect();
    assert_eq!(
        found,
        covered,
        "examples in {} and those the tests run differ",
        dir.display()
    );
    for (name, test) in RUN_ELSEWHERE {
        let text = std::fs::read_to_string(root().join(test)).expect(test);
        assert!(text.contains(name), "{test} does not run {name}");
    }
}

#[test]
fn mypy_strict_passes_on_the_package_and_examples() {
    let Some(python) = venv_python() else { return };
    let cache = tempfile::tempdir().expect("tempdir");
    // Files and flags come from [tool.mypy] in python_bridge/pyproject.toml.
    let ran = run_python(
        &python,
        &["-m", "mypy", "--cache-dir", cache.path().to_str().unwrap()],
        &root().join("python_bridge"),
        "mypy",
    );
    assert!(
        ran.status.success(),
        "{}\n(if mypy is missing: run `make venv`)",
        ran.show("mypy")
    );
    assert!(ran.stdout.contains("Success"), "{}", ran.show("mypy"));
}

#[test]
fn venv_imports_platoon_bridge_from_this_source_tree() {
    let Some(python) = venv_python() else { return };
    let cwd = tempfile::tempdir().expect("tempdir");
    let ran = run_python(
        &python,
        &[
            "-c",
            "import platoon_bridge, platoon_bridge.cc; print(platoon_bridge.__file__)",
        ],
        cwd.path(),
        "import platoon_bridge",
    );
    assert!(
        ran.status.success(),
        "{}\nrun `make venv`: it installs python_bridge editable into .venv",
        ran.show("import platoon_bridge")
    );
    let want = root().join("python_bridge/platoon_bridge/__init__.py");
    assert_eq!(
        Path::new(ran.stdout.trim()),
        want,
        "the venv imports another platoon_bridge than the one the Rust binary runs: run `make venv`"
    );
}

/// `name==version` requirements of requirements.txt (comments and blank lines dropped).
fn requirement_lines(text: &str) -> Vec<String> {
    text.lines()
        .map(|l| l.split('#').next().unwrap_or_default().trim())
        .filter(|l| !l.is_empty())
        .map(String::from)
        .collect()
}

#[test]
fn pyproject_dependencies_carry_the_requirements_pins() {
    let dir = root().join("python_bridge");
    let req = std::fs::read_to_string(dir.join("requirements.txt")).expect("requirements.txt");
    let pins = requirement_lines(&req);
    for p in &pins {
        assert!(
            p.split_once("==").is_some_and(|(n, v)| !n.is_empty()
                && !v.is_empty()
                && !v.contains([',', '*', ';'])),
            "requirements.txt: {p:?} is not pinned exactly (name==version)"
        );
    }
    let text = std::fs::read_to_string(dir.join("pyproject.toml")).expect("pyproject.toml");
    let doc: toml::Table = toml::from_str(&text).expect("pyproject.toml parses");
    let deps: Vec<&str> = doc["project"]["dependencies"]
        .as_array()
        .expect("[project] dependencies is an array")
        .iter()
        .map(|d| d.as_str().expect("a dependency is a string"))
        .collect();
    assert!(!deps.is_empty(), "pyproject.toml lists no dependencies");
    for d in deps {
        assert!(
            pins.iter().any(|p| p == d),
            "pyproject.toml dependency {d:?} is not pinned the same in requirements.txt {pins:?}"
        );
    }
}
