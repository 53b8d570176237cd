//! `platoon sweep`: grids, shards run as separate processes and merged, resume after a torn
//! write and after Ctrl-C, failed runs as rows, bad input, and SUMO worker processes.

use crate::common;

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use common::{platoon, scenario};

const PAPER: &str = "paper_straight/eps_0_1.toml";

fn sweep(scenario_rel: &str, out: &Path, extra: &[&str]) -> std::process::Output {
    let s = scenario(scenario_rel);
    let mut args = vec![
        "sweep",
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--no-plots",
    ];
    args.extend_from_slice(extra);
    platoon(&args)
}

/// Starts `platoon sweep` on the paper scenario into `out` without waiting for it.
fn spawn_sweep(out: &Path, jobs: &str, extra: &[&str]) -> std::process::Child {
    let s = scenario(PAPER);
    Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(["sweep", s.to_str().unwrap(), "--quiet", "--no-plots"])
        .args(["--jobs", jobs, "--out", out.to_str().unwrap()])
        .args(extra)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

fn ok(o: &std::process::Output) {
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn table(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("sweep.csv")).unwrap()
}

/// The sweep.csv lines (without the header), as (run, follower, status, reason).
/// The index of sweep.csv's column `name`.
fn column(dir: &Path, name: &str) -> usize {
    let mut r = csv::Reader::from_path(dir.join("sweep.csv")).unwrap();
    let header = r.headers().unwrap().clone();
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("sweep.csv has no column {name}: {header:?}"))
}

fn lines(dir: &Path) -> Vec<csv::StringRecord> {
    csv::Reader::from_path(dir.join("sweep.csv"))
        .unwrap()
        .records()
        .map(Result::unwrap)
        .collect()
}

const GRID: [&str; 4] = ["--seeds", "1..3", "--set", "controller.k3=100,300"];

#[test]
fn three_shards_in_separate_processes_merge_into_the_unsharded_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    ok(&sweep(PAPER, &whole, &GRID));
    let rows = lines(&whole);
    assert_eq!(rows.len(), 6 * 8, "6 runs of 8 followers");
    let runs: Vec<&str> = rows.iter().step_by(8).map(|r| &r[0]).collect();
    assert_eq!(runs, ["0", "1", "2", "3", "4", "5"], "in run order");
    // Seeds innermost: run 4 is k3 = 300 with seed 2.
    assert_eq!((&rows[4 * 8][1], &rows[4 * 8][2]), ("2", "300"));

    // All three at once, as three machines would run them.
    let shards: Vec<_> = (1..=3)
        .map(|i| {
            let dir = tmp.path().join(format!("shard{i}"));
            let shard = format!("{i}/3");
            let child = spawn_sweep(&dir, "1", &[&GRID[..], &["--shard", &shard]].concat());
            (dir, child)
        })
        .collect();
    let dirs: Vec<String> = shards
        .into_iter()
        .map(|(dir, out)| {
            ok(&out.wait_with_output().unwrap());
            dir.to_str().unwrap().to_string()
        })
        .collect();
    assert_eq!(
        lines(Path::new(&dirs[2])).len(),
        2 * 8,
        "shard 3/3 holds runs 2 and 5"
    );
    let merged = tmp.path().join("merged");
    let mut args = vec!["sweep", "merge"];
    args.extend(dirs.iter().map(String::as_str));
    args.extend(["--out", merged.to_str().unwrap(), "--no-plots"]);
    ok(&platoon(&args));
    assert_eq!(
        table(&merged),
        table(&whole),
        "merged table differs from the unsharded one"
    );
    assert_eq!(
        std::fs::read(merged.join("sweep.json")).unwrap(),
        std::fs::read(whole.join("sweep.json")).unwrap()
    );

    // A missing shard, a repeated shard and a shard of another grid are refused.
    let missing = platoon(&[
        "sweep",
        "merge",
        &dirs[0],
        &dirs[1],
        "--out",
        "/nonexistent/x",
    ]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("shard 3/3 is missing"));
    let twice = platoon(&[
        "sweep",
        "merge",
        &dirs[0],
        &dirs[0],
        &dirs[2],
        "--out",
        "/nonexistent/x",
    ]);
    assert_eq!(twice.status.code(), Some(2));
    let other = tmp.path().join("other");
    ok(&sweep(
        PAPER,
        &other,
        &[
            "--seeds",
            "1..3",
            "--set",
            "controller.k3=100,301",
            "--shard",
            "2/3",
        ],
    ));
    let mixed = platoon(&[
        "sweep",
        "merge",
        &dirs[0],
        other.to_str().unwrap(),
        &dirs[2],
        "--out",
        "/nonexistent/x",
    ]);
    assert_eq!(mixed.status.code(), Some(2));
    let err = String::from_utf8_lossy(&mixed.stderr);
    assert!(
        err.contains("grid") && err.contains("another sweep"),
        "{err}"
    );
    // A shard made by another build of the program is refused too.
    let manifest = Path::new(&dirs[1]).join("sweep.json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let version = format!("\"program_version\": \"{}", env!("CARGO_PKG_VERSION"));
    assert!(text.contains(&version), "{text}");
    std::fs::write(
        &manifest,
        text.replace(&version, "\"program_version\": \"0.0.0-other"),
    )
    .unwrap();
    let mut args = vec!["sweep", "merge"];
    args.extend(dirs.iter().map(String::as_str));
    args.extend(["--out", "/nonexistent/x"]);
    let built = platoon(&args);
    assert_eq!(built.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&built.stderr).contains("program_version"));
}

#[test]
fn a_sweep_resumes_after_a_torn_write_and_skips_what_is_done() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let grid = ["--seeds", "1..4"];
    ok(&sweep(PAPER, &dir, &grid));
    let complete = table(&dir);
    // Cut the table in the middle of run 3's fifth line, as a kill -9 mid-write would.
    let cut = complete.match_indices('\n').nth(3 * 8 + 4).unwrap().0 + 10;
    std::fs::write(dir.join("sweep.csv"), &complete[..cut]).unwrap();
    let again = sweep(PAPER, &dir, &grid);
    ok(&again);
    let said = String::from_utf8_lossy(&again.stdout);
    assert!(said.contains("4 of 4 runs done (1 now)"), "{said}");
    assert_eq!(table(&dir), complete);
    let third = sweep(PAPER, &dir, &grid);
    assert!(String::from_utf8_lossy(&third.stdout).contains("(0 now)"));
    // Another grid in the same folder replaces the sweep there (one run per folder).
    let other = sweep(PAPER, &dir, &["--seeds", "1..5"]);
    ok(&other);
    let said = String::from_utf8_lossy(&other.stdout);
    assert!(said.contains("5 of 5 runs done (5 now)"), "{said}");
}

#[test]
fn ctrl_c_leaves_a_consistent_table_that_resumes_to_the_full_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let child = spawn_sweep(&dir, "2", &["--seeds", "1..40"]);
    // Wait for some runs to land, then interrupt.
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    while std::time::Instant::now() < deadline
        && std::fs::read_to_string(dir.join("sweep.csv")).map_or(0, |t| t.lines().count())
            < 1 + 2 * 8
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    // SAFETY: kill sends a signal to our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let out = child.wait_with_output().unwrap();
    let said = String::from_utf8_lossy(&out.stdout);
    let rows = lines(&dir);
    assert!(
        rows.len().is_multiple_of(8),
        "whole runs only, got {} lines",
        rows.len()
    );
    let runs: Vec<u64> = rows
        .iter()
        .step_by(8)
        .map(|r| r[0].parse().unwrap())
        .collect();
    assert!(
        runs.windows(2).all(|w| w[0] < w[1]),
        "in run order: {runs:?}"
    );
    if runs.len() < 40 {
        assert_eq!(out.status.code(), Some(1), "{said}");
        assert!(said.contains("interrupted"), "{said}");
    }
    ok(&sweep(PAPER, &dir, &["--seeds", "1..40"]));
    let fresh = tmp.path().join("fresh");
    ok(&sweep(PAPER, &fresh, &["--seeds", "1..40"]));
    assert_eq!(
        table(&dir),
        table(&fresh),
        "resumed sweep differs from an uninterrupted one"
    );
}

#[test]
fn a_failing_run_is_a_row_with_its_reason_and_the_sweep_goes_on() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    // With a 1 ms input delay the paper's law diverges (README, Realism); without, it holds.
    ok(&sweep(
        "realism/delay_1ms.toml",
        &dir,
        &["--seeds", "1,2", "--set", "actuator.input_delay_s=0.001,0"],
    ));
    let rows = lines(&dir);
    assert_eq!(rows.len(), 4 * 8);
    let (status_at, reason_at) = (column(&dir, "status"), column(&dir, "reason"));
    let status = |run: usize| (&rows[run * 8][status_at], &rows[run * 8][reason_at]);
    for run in [0, 1] {
        let (s, reason) = status(run);
        assert_eq!(s, "failed");
        assert!(reason.contains("diverged"), "{reason}");
    }
    for run in [2, 3] {
        assert_ne!(status(run).0, "failed");
    }
}

#[test]
fn the_row_of_a_run_matches_platoon_sim_of_the_same_seed_and_traces_are_kept_on_request() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    ok(&sweep(
        PAPER,
        &dir,
        &["--seeds", "2024", "--trace-every", "100"],
    ));
    let sim = tmp.path().join("sim");
    ok(&common::run_to("sim", &scenario(PAPER), &sim));
    let summary = common::summary(&sim);
    let rows = lines(&dir);
    for (row, f) in rows.iter().zip(&summary.followers) {
        assert_eq!(row[5].parse::<f64>().unwrap(), f.max_abs_error_m);
        assert_eq!(row[11].parse::<f64>().unwrap(), f.min_gap_m);
        assert_eq!(row[13].parse::<u64>().unwrap(), f.triggers.unwrap());
    }
    let kept = common::summary(&dir.join("runs/0"));
    assert_eq!(kept.trace_every, 100);
    assert_eq!(kept.followers, summary.followers);
}

#[test]
fn bad_input_names_the_key_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    for (args, says) in [
        (
            vec!["--set", "controller.k3=100,-1"],
            "controller.k3: must be positive",
        ),
        (vec!["--set", "controller.k9=1"], "unknown field `k9`"),
        (vec!["--seeds", "5..1"], "--seeds: range 5..1 is empty"),
        (vec!["--shard", "4/3"], "--shard"),
        (vec!["--set", "run.seed=1"], "--seeds"),
    ] {
        let out = sweep(PAPER, &dir, &args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!dir.exists(), "{args:?} wrote {}", dir.display());
    }
}

#[test]
fn sumo_sweeps_run_in_worker_processes() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    ok(&sweep(
        PAPER,
        &dir,
        &["--seeds", "2024,7", "--backend", "sumo", "--jobs", "2"],
    ));
    let rows = lines(&dir);
    assert_eq!(rows.len(), 2 * 8);
    assert!(rows.iter().all(|r| &r[4] == "held"), "{rows:?}");
    let json = std::fs::read_to_string(dir.join("sweep.json")).unwrap();
    assert!(json.contains("\"backend\": \"sumo\""));
    // Seed 2024 is the scenario's own: its row is `platoon run`'s figures.
    let run = tmp.path().join("run");
    let s = scenario(PAPER);
    ok(&platoon(&[
        "run",
        s.to_str().unwrap(),
        "--transport",
        "local",
        "--out",
        run.to_str().unwrap(),
        "--no-plots",
        "--quiet",
        "--no-check",
    ]));
    for (row, f) in rows.iter().zip(&common::summary(&run).followers) {
        assert_eq!(row[5].parse::<f64>().unwrap(), f.max_abs_error_m);
    }
}
