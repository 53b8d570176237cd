//! Every scenario under sumo_scenarios/ (and every law of its `[comparison.laws]`) has an envelope,
//! and every backend that supports it runs it, writes the trace of the references
//! (tests/it/byte_identity.rs) and holds that envelope. Adding a backend is one line
//! in `BACKENDS`. A run with manoeuvres must also take every switch without a force bump.
//! No run is made twice: the pure runs are byte_identity's, and a comparison law that repeats
//! the file's own law is judged on its run (`same_run_as_own`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

use platoon::envelope::{self, Envelope};

use crate::byte_identity::{reference, references, Reference};

/// A backend: its name in summary.json, the `platoon` verb that runs it, and which scenarios it takes.
struct Backend {
    name: &'static str,
    verb: &'static str,
    supports: fn(&Variant) -> bool,
}

/// A scenario file, under one of its comparison laws or its own.
struct Variant {
    path: PathBuf,
    law: Option<String>,
    table: toml::Table,
}

impl Variant {
    /// The kind of the law every follower runs by default.
    fn kind(&self) -> Option<&str> {
        let law = match &self.law {
            Some(name) => self.table.get("comparison")?.get("laws")?.get(name)?,
            None => self.table.get("controller")?,
        };
        law.get("kind")?.as_str()
    }
}

/// Whether any follower's law is SUMO's own CC model, which only SUMO runs.
fn uses_sumo_cc(v: &Variant) -> bool {
    let overrides = v
        .table
        .get("controller_override")
        .and_then(|o| o.as_array());
    let overridden = overrides.into_iter().flatten().any(|o| {
        v.law.is_none()
            && o.get("law")
                .and_then(|l| l.get("kind"))
                .and_then(|k| k.as_str())
                == Some("sumo_cc")
    });
    overridden || v.kind() == Some("sumo_cc")
}

/// Whether the leader is eq. Model0's (virtual or recorded), which the pure model integrates,
/// and nothing needs SUMO's road (a manoeuvre).
fn model_leader(v: &Variant) -> bool {
    let leader = v.table.get("leader").and_then(|l| l.get("kind"));
    matches!(
        leader.and_then(|k| k.as_str()),
        Some("virtual" | "recorded")
    ) && !uses_sumo_cc(v)
        && !v.table.contains_key("manoeuvres")
}

/// SUMO takes every scenario with a [sumo] section except the linear baseline, whose follower 6
/// collides at 2.6 s and would drive backwards at 3.2 s (tests/it/sumo_backend.rs checks that run).
fn runs_in_sumo(v: &Variant) -> bool {
    v.table.contains_key("sumo") && v.kind() != Some("linear")
}

const BACKENDS: &[Backend] = &[
    Backend {
        name: "pure",
        verb: "sim",
        supports: model_leader,
    },
    Backend {
        name: "sumo",
        verb: "run",
        supports: runs_in_sumo,
    },
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every scenario file: sumo_scenarios/*/*.toml except the envelopes.
fn scenarios() -> Vec<PathBuf> {
    let mut out = Vec::new();
    for dir in std::fs::read_dir(root().join("sumo_scenarios")).unwrap() {
        let dir = dir.unwrap().path();
        if !dir.is_dir() {
            continue;
        }
        for f in std::fs::read_dir(&dir).unwrap() {
            let p = f.unwrap().path();
            let name = p.file_name().unwrap().to_str().unwrap().to_string();
            if name.ends_with(".toml") && !name.ends_with(".envelope.toml") {
                out.push(p);
            }
        }
    }
    out.sort();
    assert!(!out.is_empty(), "no scenarios found");
    out
}

fn table(p: &Path) -> toml::Table {
    toml::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// Every scenario file under its own laws, and under each of its comparison laws.
fn variants() -> Vec<Variant> {
    let mut out = Vec::new();
    for path in scenarios() {
        let table = table(&path);
        let laws: Vec<String> = table
            .get("comparison")
            .and_then(|c| c.get("laws"))
            .and_then(|l| l.as_table())
            .map(|l| l.keys().cloned().collect())
            .unwrap_or_default();
        for law in laws {
            out.push(Variant {
                path: path.clone(),
                law: Some(law),
                table: table.clone(),
            });
        }
        out.push(Variant {
            path,
            law: None,
            table,
        });
    }
    out
}

#[test]
fn every_scenario_has_a_valid_envelope() {
    for v in variants() {
        let (s, law) = (&v.path, v.law.as_deref());
        let path = envelope::find_envelope(s, law, None)
            .or_else(|| envelope::find_envelope(s, law, Some("sumo")))
            .unwrap_or_else(|| {
                panic!(
                    "{} (law {law:?}) has no envelope: record one with `platoon envelope record <run-dir> --out {}`",
                    s.display(),
                    envelope::envelope_path_for(s, law).display()
                )
            });
        let env = Envelope::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let text = std::fs::read_to_string(&path).unwrap();
        for stated in ["# Made by:", "# Date:", "# Margin:", "# Backend:"] {
            assert!(
                text.contains(stated),
                "{}: header lacks {stated:?}",
                path.display()
            );
        }
        assert!(env.rule_count() > 0, "{} states no bounds", path.display());
    }
}

/// Whether `--law` on variant `v` makes the scenario of the file's own law but for its name: its
/// comparison law equals `[controller]` and no follower overrides it (`Scenario::with_law`). Such a
/// variant is judged on the run of the file's own law, against its own reference and envelope.
fn same_run_as_own(v: &Variant) -> bool {
    let Some(name) = &v.law else {
        return false;
    };
    let law = v
        .table
        .get("comparison")
        .and_then(|c| c.get("laws"))
        .and_then(|l| l.get(name));
    !v.table.contains_key("controller_override")
        && law.is_some()
        && law == v.table.get("controller")
}

/// The variants one run serves: each file's own law with the comparison laws that repeat it
/// (`same_run_as_own`), and every other variant alone. The run is made under the first.
fn runs(variants: &[Variant]) -> Vec<Vec<&Variant>> {
    let mut runs: Vec<Vec<&Variant>> = variants
        .iter()
        .filter(|v| v.law.is_none())
        .map(|v| vec![v])
        .collect();
    for v in variants.iter().filter(|v| v.law.is_some()) {
        match runs
            .iter_mut()
            .find(|r| same_run_as_own(v) && r[0].path == v.path)
        {
            Some(run) => run.push(v),
            None => runs.push(vec![v]),
        }
    }
    runs
}

/// Runs variant `v` on `backend` into `dir`; its exit code.
fn run(backend: &Backend, v: &Variant, dir: &Path) -> Result<Option<i32>, String> {
    let s = &v.path;
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_platoon"));
    cmd.args([backend.verb, s.to_str().unwrap(), "--out"])
        .arg(dir)
        .args(["--no-plots", "--quiet", "--no-check"])
        .current_dir(root());
    if let Some(law) = &v.law {
        cmd.args(["--law", law]);
    }
    let run = cmd.output().unwrap();
    // Exit 1 only says the scenario's own objectives failed (the linear baseline); the envelope decides.
    if !matches!(run.status.code(), Some(0 | 1)) {
        return Err(format!(
            "{} {}: {}",
            backend.verb,
            s.display(),
            String::from_utf8_lossy(&run.stderr)
        ));
    }
    Ok(run.status.code())
}

/// Checks that the run in `dir` of variant `v` on `backend` holds `v`'s envelope (and, with
/// manoeuvres, takes every switch without a force bump).
fn holds_its_envelope(backend: &Backend, v: &Variant, dir: &Path) -> Result<(), String> {
    let law = v.law.as_deref();
    if v.table.contains_key("manoeuvres") {
        crate::manoeuvres::switches_without_a_bump(dir)?;
    }
    let path = envelope::find_envelope(&v.path, law, Some(backend.name)).expect("checked above");
    let env = Envelope::load(&path).unwrap();
    let report = envelope::check_run(&env, dir).map_err(|e| e.to_string())?;
    assert_eq!(report.backend, backend.name);
    if !report.passed() {
        return Err(format!(
            "{} (law {law:?}) on {} left {}:\n{}",
            v.path.display(),
            backend.name,
            path.display(),
            report.table()
        ));
    }
    Ok(())
}

/// Makes one run for the variants `run` serves, and checks each against its reference and its
/// envelope; the run's folder is removed afterwards. The errors found.
fn run_and_judge(
    backend: &Backend,
    run: &[&Variant],
    references: &[Reference],
    out: &Path,
) -> Vec<String> {
    let head = run[0];
    let stem = head.path.file_stem().unwrap().to_str().unwrap();
    let dir = out.join(format!("{stem}.{}", head.law.as_deref().unwrap_or("own")));
    let exit = match self::run(backend, head, &dir) {
        Ok(exit) => exit,
        Err(e) => return vec![e],
    };
    let mut failed = Vec::new();
    for v in run {
        let before = reference(references, backend.verb, &v.path, v.law.as_deref());
        if let Some(d) = before.differs(exit, &dir) {
            failed.push(format!("not the trace of before: {d}"));
        } else if let Err(e) = holds_its_envelope(backend, v, &dir) {
            failed.push(e);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    failed
}

/// Every variant `backend` supports, on every core, one run for the variants that repeat one.
fn run_and_check(backend: &Backend) {
    let out = tempfile::tempdir().unwrap();
    let references = references();
    let supported = supported(backend);
    let runs = runs(&supported);
    let next = Mutex::new(runs.iter());
    let failed = Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| loop {
                let Some(run) = next.lock().unwrap().next() else {
                    break;
                };
                let errors = run_and_judge(backend, run, &references, out.path());
                failed.lock().unwrap().extend(errors);
            });
        }
    });
    let failed = failed.into_inner().unwrap();
    assert!(
        failed.is_empty(),
        "{} of {} variants failed in {} runs:\n{}",
        failed.len(),
        supported.len(),
        runs.len(),
        failed.join("\n\n")
    );
}

/// Every variant `backend` supports; there is at least one.
fn supported(backend: &Backend) -> Vec<Variant> {
    let supported: Vec<Variant> = variants()
        .into_iter()
        .filter(|v| (backend.supports)(v))
        .collect();
    assert!(
        !supported.is_empty(),
        "backend {} supports no scenario",
        backend.name
    );
    supported
}

#[test]
fn a_comparison_law_equal_to_the_own_law_shares_its_run_and_no_other_does() {
    let all = variants();
    let shared: Vec<String> = runs(&all)
        .iter()
        .flat_map(|r| r.iter().skip(1))
        .map(|v| format!("{} {}", v.path.display(), v.law.as_deref().unwrap()))
        .collect();
    // The delay scenarios name their own law among their comparison laws.
    assert!(
        shared
            .iter()
            .any(|s| s.ends_with("delay_100ms.toml et_eso_dsc_aware")),
        "{shared:?}"
    );
    // Their other comparison laws differ from it and run on their own.
    assert!(!shared
        .iter()
        .any(|s| s.contains("delay_100ms.toml ") && !s.ends_with(" et_eso_dsc_aware")));
    // A file with overrides never shares: --law drops them.
    for run in runs(&all) {
        if run.len() > 1 {
            assert!(!run[0].table.contains_key("controller_override"));
        }
    }
}

/// The pure runs are byte_identity's: it checks each one's envelope on the run it makes.
#[test]
fn scenarios_hold_their_envelopes_on_the_pure_backend() {
    let supported = supported(&BACKENDS[0]);
    let held = &crate::byte_identity::pure_runs().envelopes;
    let mut failed = Vec::new();
    for v in &supported {
        let key = (relative(&v.path), v.law.clone());
        match held.iter().find(|(k, _)| *k == key) {
            Some((_, Ok(()))) => {}
            Some((_, Err(e))) => failed.push(e.clone()),
            None => failed.push(format!("{key:?}: no pure run of it was checked")),
        }
    }
    assert!(
        failed.is_empty(),
        "{} of {} variants failed:\n{}",
        failed.len(),
        supported.len(),
        failed.join("\n\n")
    );
}

/// `p` from the repository root, as the references name it.
fn relative(p: &Path) -> String {
    p.strip_prefix(root())
        .unwrap_or(p)
        .to_str()
        .unwrap()
        .to_string()
}

/// The pure backend's check of the flagless run of `scenario` (from the root) under `law` in
/// `dir`: None when the pure backend does not take that variant.
pub fn pure_envelope(scenario: &str, law: Option<&str>, dir: &Path) -> Option<Result<(), String>> {
    let path = root().join(scenario);
    let v = Variant {
        table: table(&path),
        path,
        law: law.map(String::from),
    };
    let backend = &BACKENDS[0];
    (backend.supports)(&v).then(|| holds_its_envelope(backend, &v, dir))
}

#[test]
fn scenarios_hold_their_envelopes_in_sumo() {
    run_and_check(&BACKENDS[1]);
}
