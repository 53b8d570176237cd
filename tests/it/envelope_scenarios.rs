//! Every scenario under sumo_scenarios/ (and every law of its `[comparison.laws]`) has an envelope,
//! and every backend that supports it runs it, writes the trace of the references
//! (tests/it/byte_identity.rs) and holds that envelope. Adding a backend is one line
//! in `BACKENDS`. A run with manoeuvres must also take every switch without a force bump.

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

/// Runs variant `v` on `backend` into `out`: its trace must be the reference's, and its run must
/// hold its envelope.
fn run_one(
    backend: &Backend,
    v: &Variant,
    references: &[Reference],
    out: &Path,
) -> Result<(), String> {
    let (s, law) = (&v.path, v.law.as_deref());
    let stem = s.file_stem().unwrap().to_str().unwrap();
    let dir = out.join(format!("{stem}.{}", law.unwrap_or("own")));
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_platoon"));
    cmd.args([backend.verb, s.to_str().unwrap(), "--out"])
        .arg(&dir)
        .args(["--no-plots", "--quiet", "--no-check"])
        .current_dir(root());
    if let Some(law) = law {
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
    let before = reference(references, backend.verb, s, law);
    if let Some(d) = before.differs(run.status.code(), &dir) {
        return Err(format!("not the trace of before: {d}"));
    }
    if v.table.contains_key("manoeuvres") {
        crate::manoeuvres::switches_without_a_bump(&dir)?;
    }
    let path = envelope::find_envelope(s, law, Some(backend.name)).expect("checked above");
    let env = Envelope::load(&path).unwrap();
    let report = envelope::check_run(&env, &dir).map_err(|e| e.to_string())?;
    assert_eq!(report.backend, backend.name);
    if !report.passed() {
        return Err(format!(
            "{} (law {law:?}) on {} left {}:\n{}",
            s.display(),
            backend.name,
            path.display(),
            report.table()
        ));
    }
    Ok(())
}

/// Every variant `backend` supports, on every core.
fn run_and_check(backend: &Backend) {
    let out = tempfile::tempdir().unwrap();
    let references = references();
    let supported: Vec<Variant> = variants()
        .into_iter()
        .filter(|v| (backend.supports)(v))
        .collect();
    assert!(
        !supported.is_empty(),
        "backend {} supports no scenario",
        backend.name
    );
    let next = Mutex::new(supported.iter());
    let failed = Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| loop {
                let Some(v) = next.lock().unwrap().next() else {
                    break;
                };
                if let Err(e) = run_one(backend, v, &references, out.path()) {
                    failed.lock().unwrap().push(e);
                }
            });
        }
    });
    let failed = failed.into_inner().unwrap();
    assert!(
        failed.is_empty(),
        "{} of {} runs failed:\n{}",
        failed.len(),
        supported.len(),
        failed.join("\n\n")
    );
}

#[test]
fn scenarios_hold_their_envelopes_on_the_pure_backend() {
    run_and_check(&BACKENDS[0]);
}

#[test]
fn scenarios_hold_their_envelopes_in_sumo() {
    run_and_check(&BACKENDS[1]);
}
