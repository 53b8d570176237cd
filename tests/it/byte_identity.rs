//! Traces byte for byte against references written by the binary of a commit before issue 23's
//! restructuring (tests/it/references/traces.txt, by make.sh there). This test runs the pure
//! lines, locally and over Zenoh, once for this test and envelope_scenarios' pure one, whose
//! envelopes it checks on the same runs; envelope_scenarios checks the SUMO lines on the runs it makes.
//! Split processes are checked against local runs by zenoh_processes.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use sha2::{Digest, Sha256};

use crate::common::{platoon, root, show};

/// One reference line: the trace digest, the exit code and the run's arguments.
pub struct Reference {
    pub digest: String,
    pub exit: i32,
    /// `sim` or `run`, the scenario (from the repository root), the law (`-`: its own), flags.
    pub mode: String,
    pub scenario: String,
    pub law: Option<String>,
    pub flags: Vec<String>,
}

impl Reference {
    fn args(&self) -> Vec<String> {
        let mut args = vec![self.mode.clone(), self.scenario.clone()];
        if let Some(law) = &self.law {
            args.extend(["--law".to_string(), law.clone()]);
        }
        args.extend(self.flags.iter().cloned());
        args
    }

    /// Empty when run `dir`, which exited `exit`, matches; else what differs.
    pub fn differs(&self, exit: Option<i32>, dir: &Path) -> Option<String> {
        let got = (exit.unwrap_or(-1), digest(dir));
        (got != (self.exit, self.digest.clone())).then(|| {
            format!(
                "{}: exit {} trace {} (reference: exit {} trace {})",
                self.args().join(" "),
                got.0,
                got.1,
                self.exit,
                self.digest
            )
        })
    }
}

pub fn references() -> Vec<Reference> {
    let text = std::fs::read_to_string(root().join("tests/it/references/traces.txt")).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let mut w = l.split_whitespace().map(String::from);
            let mut next = || {
                w.next()
                    .unwrap_or_else(|| panic!("short reference line {l:?}"))
            };
            let (digest, exit, mode, scenario, law) = (next(), next(), next(), next(), next());
            Reference {
                digest,
                exit: exit.parse().unwrap(),
                mode,
                scenario,
                law: (law != "-").then_some(law),
                flags: w.collect(),
            }
        })
        .collect()
}

/// The reference of `mode` on `scenario` (absolute or from the root) under `law`, without flags.
pub fn reference<'r>(
    all: &'r [Reference],
    mode: &str,
    scenario: &Path,
    law: Option<&str>,
) -> &'r Reference {
    let rel = scenario.strip_prefix(root()).unwrap_or(scenario);
    let rel = rel.to_str().unwrap();
    all.iter()
        .find(|r| {
            r.mode == mode && r.scenario == rel && r.law.as_deref() == law && r.flags.is_empty()
        })
        .unwrap_or_else(|| {
            panic!("no reference for {mode} {rel} {law:?}: run tests/it/references/make.sh")
        })
}

fn trace_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).into_iter().flatten() {
        let p = e.unwrap().path();
        if p.is_dir() {
            trace_files(&p, out);
        } else if p.file_name().is_some_and(|n| n == "trace.csv") {
            out.push(p);
        }
    }
}

/// make.sh's digest: the SHA-256 of the run's trace.csv files one after the other, in path order.
fn digest(dir: &Path) -> String {
    let mut files = Vec::new();
    trace_files(dir, &mut files);
    files.sort_by_key(|f| f.to_str().unwrap().to_string());
    if files.is_empty() {
        return "none".into();
    }
    let mut h = Sha256::new();
    for f in files {
        h.update(std::fs::read(f).unwrap());
    }
    hex::encode(h.finalize())
}

/// A run's scenario (from the root) and law, and whether it held its envelope.
pub type EnvelopeVerdict = ((String, Option<String>), Result<(), String>);

/// Every pure reference line run once: the traces that differ, and for each flagless run that the
/// pure backend's envelope test takes, its scenario (from the root), law and envelope verdict.
pub struct PureRuns {
    differ: Vec<String>,
    runs: usize,
    pub envelopes: Vec<EnvelopeVerdict>,
}

/// The pure runs, made once for this test and envelope_scenarios' pure one.
pub fn pure_runs() -> &'static PureRuns {
    static RUNS: OnceLock<PureRuns> = OnceLock::new();
    RUNS.get_or_init(run_pure)
}

fn run_pure() -> PureRuns {
    let all = references();
    let pure: Vec<&Reference> = all.iter().filter(|r| r.mode == "sim").collect();
    let tmp = tempfile::tempdir().unwrap();
    let next = Mutex::new(pure.iter());
    let (differ, envelopes) = (Mutex::new(Vec::new()), Mutex::new(Vec::new()));
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let Some(r) = next.lock().unwrap().next() else {
                    break;
                };
                let (wrong, envelope) = check(r, tmp.path());
                differ.lock().unwrap().extend(wrong);
                envelopes.lock().unwrap().extend(envelope);
            });
        }
    });
    PureRuns {
        differ: differ.into_inner().unwrap(),
        runs: pure.len(),
        envelopes: envelopes.into_inner().unwrap(),
    }
}

/// Runs reference `r` under `tmp`: how its trace differs, and its envelope's verdict when it is
/// a flagless run of a variant the pure backend's envelope test takes. Its folder is removed.
fn check(r: &Reference, tmp: &Path) -> (Option<String>, Option<EnvelopeVerdict>) {
    let out = tmp.join(r.args().join("_").replace(['/', ' '], "_"));
    let mut args = r.args();
    args.extend(
        [
            "--out",
            out.to_str().unwrap(),
            "--no-plots",
            "--no-check",
            "--quiet",
        ]
        .map(String::from),
    );
    let o = platoon(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let wrong = r.differs(o.status.code(), &out).map(|d| {
        format!(
            "{d}\n{}",
            show(&o).lines().take(12).collect::<Vec<_>>().join("\n")
        )
    });
    let envelope = (r.flags.is_empty())
        .then(|| crate::envelope_scenarios::pure_envelope(&r.scenario, r.law.as_deref(), &out))
        .flatten()
        .map(|verdict| ((r.scenario.clone(), r.law.clone()), verdict));
    let _ = std::fs::remove_dir_all(&out);
    (wrong, envelope)
}

#[test]
fn every_pure_run_traces_as_before_locally_and_over_zenoh() {
    let all = references();
    let pure: Vec<&Reference> = all.iter().filter(|r| r.mode == "sim").collect();
    assert!(pure.len() > 100, "only {} pure references", pure.len());
    assert!(pure.iter().any(|r| r.flags == ["--transport", "zenoh"]));
    let runs = pure_runs();
    assert!(
        runs.differ.is_empty(),
        "{} of {} runs differ:\n{}",
        runs.differ.len(),
        runs.runs,
        runs.differ.join("\n\n")
    );
}
