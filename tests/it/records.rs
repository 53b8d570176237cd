//! Records that are never silently wrong: memory flat in the run's duration, runs refused when
//! their trace would not fit, summaries bound to their trace, a summary for every failed run,
//! envelopes checked before the run. Real runs of the release binary.

use crate::common;
use crate::zenoh_support;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use common::{expect_bad_input, platoon, root, show, summary};

const PAPER: &str = "sumo_scenarios/paper_straight/eps_0_1.toml";
const ENVELOPE: &str = "sumo_scenarios/paper_straight/eps_0_1.envelope.toml";

/// A copy of the paper scenario in `dir` as `<stem>.toml`, with whole lines replaced.
/// The paper scenario's objective windows, which a copy cut shorter must bring into its run.
const WINDOWS: &str = "windows_s = [[0.0, 15.0], [4.0, 6.0], [6.0, 12.0], [12.0, 15.0]]";
const SETTLE: &str = "settle_window_s = [12.0, 15.0]";

fn paper_copy(dir: &Path, stem: &str, replace: &[(&str, &str)]) -> PathBuf {
    common::edited_copy(&root().join(PAPER), dir, stem, replace)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Set in a fresh copy of this test binary that measures one run (see `measure_one_run`).
const MEASURE: &str = "PLATOON_RECORDS_MEASURE_RUN";

/// Runs `platoon sim` on `scenario` and returns its exit code and its own peak RSS, kB.
///
/// A child's peak RSS counts the pages of the process it was spawned from, so the run is
/// spawned from a fresh, small copy of this test binary rather than from this test process.
fn sim_peak_rss_kb(scenario: &Path, out: &Path) -> (i32, i64) {
    let o = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "records::measure_one_run",
            "--nocapture",
            "--test-threads",
            "1",
        ])
        .env(MEASURE, format!("{}\n{}", s(scenario), s(out)))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    let line = text
        .lines()
        .find_map(|l| l.split_once("measured ").map(|(_, m)| m))
        .unwrap_or_else(|| panic!("no measurement: {}", show(&o)));
    let mut it = line.split(' ').map(|x| x.parse::<i64>().unwrap());
    (it.next().unwrap() as i32, it.next().unwrap())
}

/// Not a test on its own: the measuring side of `sim_peak_rss_kb`, active only when spawned by it.
#[test]
#[allow(clippy::zombie_processes)] // reaped by libc::wait4, which also reports its rusage
fn measure_one_run() {
    let Ok(job) = std::env::var(MEASURE) else {
        return;
    };
    let (scenario, out) = job.split_once('\n').unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args([
            "sim",
            scenario,
            "--out",
            out,
            "--no-plots",
            "--quiet",
            "--no-check",
        ])
        .current_dir(root())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value; wait4 fills it for our own child.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as libc::pid_t, "wait4 failed");
    assert!(libc::WIFEXITED(status), "the run did not exit: {status}");
    println!("measured {} {}", libc::WEXITSTATUS(status), usage.ru_maxrss);
}

#[test]
fn a_1000_s_run_needs_no_more_memory_than_a_100_s_run() {
    let dir = tempfile::tempdir().unwrap();
    let mut peaks = Vec::new();
    for duration in ["100.0", "1000.0"] {
        let line = format!("duration_s = {duration}");
        let sc = paper_copy(
            dir.path(),
            &format!("long_{duration}"),
            &[("duration_s = 15.0", &line)],
        );
        let out = dir.path().join(format!("out_{duration}"));
        let (code, rss_kb) = sim_peak_rss_kb(&sc, &out);
        assert_eq!(code, 0, "{duration} s run");
        let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
        let r: serde_json::Value = serde_json::from_str(&text).unwrap();
        let steps = (duration.parse::<f64>().unwrap() * 1000.0) as u64 + 1;
        assert_eq!(r["completed"], true, "{text}");
        assert_eq!(r["steps_recorded"], steps, "{text}");
        // The trace is streamed to disk, not held: it is ten times longer, memory is not.
        std::fs::remove_file(out.join("trace.csv")).unwrap();
        peaks.push(rss_kb);
    }
    assert!(
        (peaks[1] as f64) < 1.5 * peaks[0] as f64,
        "peak RSS {} kB at 1000 s vs {} kB at 100 s",
        peaks[1],
        peaks[0]
    );
}

#[test]
fn a_run_whose_trace_would_not_fit_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    // The validator accepts 1e5 s; its trace (hundreds of GB) does not fit the default 20 GB.
    let huge = paper_copy(
        dir.path(),
        "huge",
        &[("duration_s = 15.0", "duration_s = 100000.0")],
    );
    let out = dir.path().join("huge_out");
    let o = platoon(&["sim", s(&huge), "--out", s(&out), "--quiet"]);
    expect_bad_input(
        &o,
        &["huge.toml", "run.duration_s", "20 GB", "--trace-every"],
    );
    assert!(!out.exists(), "nothing may be written");

    let small = dir.path().join("small_out");
    let o = platoon(&[
        "sim",
        PAPER,
        "--out",
        s(&small),
        "--quiet",
        "--max-trace-gb",
        "0.001",
    ]);
    expect_bad_input(
        &o,
        &[
            "eps_0_1.toml",
            "run.duration_s",
            "0.001 GB",
            "--trace-every 80",
        ],
    );
    assert!(!small.exists(), "nothing may be written");
}

#[test]
fn a_decimated_trace_keeps_every_steps_figures_and_check_says_what_it_checked() {
    let dir = tempfile::tempdir().unwrap();
    let (full, every) = (dir.path().join("full"), dir.path().join("every"));
    let o = platoon(&[
        "sim",
        PAPER,
        "--out",
        s(&full),
        "--quiet",
        "--no-plots",
        "--no-check",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    let o = platoon(&[
        "sim",
        PAPER,
        "--out",
        s(&every),
        "--quiet",
        "--no-plots",
        "--no-check",
        "--max-trace-gb",
        "0.001",
        "--trace-every",
        "100",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    let (a, b) = (summary(&full), summary(&every));
    assert_eq!((a.trace_every, b.trace_every), (1, 100));
    assert_eq!(a.followers, b.followers, "figures come from every step");
    assert_eq!(a.steps_recorded, b.steps_recorded);

    // Steps 0, 100, ..., 15000, each with the leader and 8 followers.
    let text = std::fs::read_to_string(every.join("trace.csv")).unwrap();
    assert_eq!(text.lines().count(), 1 + 151 * 9);
    let full_text = std::fs::read_to_string(full.join("trace.csv")).unwrap();
    let kept: Vec<&str> = full_text
        .lines()
        .enumerate()
        .filter(|(i, _)| *i == 0 || ((i - 1) / 9) % 100 == 0)
        .map(|(_, l)| l)
        .collect();
    assert_eq!(
        text.lines().collect::<Vec<_>>(),
        kept,
        "the same rows, byte for byte"
    );

    let o = platoon(&["check", s(&every), "--envelope", ENVELOPE]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", show(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("trace_every = 100"),
        "{}",
        show(&o)
    );
}

#[test]
fn a_summary_beside_another_runs_trace_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let two_s = [
        ("duration_s = 15.0", "duration_s = 2.0"),
        (SETTLE, "settle_window_s = [1.0, 2.0]"),
        (WINDOWS, "windows_s = []"),
    ];
    let a = paper_copy(dir.path(), "a", &two_s);
    let b = paper_copy(
        dir.path(),
        "b",
        &[two_s.as_slice(), &[("seed = 2024", "seed = 7")]].concat(),
    );
    let (ra, rb) = (dir.path().join("ra"), dir.path().join("rb"));
    for (sc, out) in [(&a, &ra), (&b, &rb)] {
        let o = platoon(&["sim", s(sc), "--out", s(out), "--quiet", "--no-plots"]);
        assert!(o.status.code().is_some(), "{}", show(&o));
    }
    let (sa, sb) = (summary(&ra), summary(&rb));
    assert_eq!(
        (sa.followers.len(), sa.steps_recorded),
        (sb.followers.len(), sb.steps_recorded),
        "the same shape: only the digest tells them apart"
    );
    assert_ne!(sa.trace_sha256, sb.trace_sha256);
    let ok = platoon(&["check", s(&ra), "--envelope", ENVELOPE]);
    assert!(matches!(ok.status.code(), Some(0 | 1)), "{}", show(&ok));

    std::fs::copy(rb.join("summary.json"), ra.join("summary.json")).unwrap();
    let o = platoon(&["check", s(&ra), "--envelope", ENVELOPE]);
    let (da, db) = (sa.trace_sha256.unwrap(), sb.trace_sha256.unwrap());
    expect_bad_input(&o, &["summary.json", "trace_sha256", &da, &db]);

    // With the scenario named, the fingerprint must match too.
    let o = platoon(&["check", s(&rb), "--envelope", ENVELOPE, "--scenario", s(&a)]);
    expect_bad_input(&o, &["summary.json", "scenario_fingerprint", "a.toml"]);
    let o = platoon(&["check", s(&rb), "--envelope", ENVELOPE, "--scenario", s(&b)]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", show(&o));
}

#[test]
fn a_failed_run_leaves_a_summary_that_says_why_and_check_fails_it() {
    use zenoh_support::{endpoint, finish, spawn};
    let limit = Duration::from_secs(60);
    let tmp = tempfile::tempdir().unwrap();
    let sc = zenoh_support::scenario(tmp.path(), "eps_0_1.toml", "rec_kill", 15.0);
    let o = tmp.path().join("run");
    let ep = endpoint();
    let bridge = spawn(&[
        "sim",
        s(&sc),
        "--out",
        s(&o),
        "--no-plots",
        "--quiet",
        "--external-controllers",
        "--listen",
        &ep,
        "--startup-timeout-s",
        "20",
    ]);
    let keep = spawn(&[
        "control",
        s(&sc),
        "--connect",
        &ep,
        "--vehicles",
        "1,2,3,4,5,6",
    ]);
    let mut victim = spawn(&["control", s(&sc), "--connect", &ep, "--vehicles", "7,8"]);
    let started = std::time::Instant::now();
    while std::fs::metadata(o.join("trace.csv")).map_or(0, |m| m.len()) == 0 {
        assert!(started.elapsed() < limit, "the run never started");
        std::thread::sleep(Duration::from_millis(5));
    }
    victim.kill().expect("kill -9 the controller");
    let _ = victim.wait();
    let b = finish(bridge, limit, "bridge");
    let _ = finish(keep, limit, "surviving controller");
    assert_eq!(b.status.code(), Some(1), "bridge stderr: {}", b.stderr);

    let r = summary(&o);
    let why = r.failure.clone().expect("failure is set");
    assert!(why.contains("disappeared"), "{why}");
    assert!(!r.completed && !r.ok && r.steps_recorded > 0, "{r:?}");
    let out = platoon(&["check", s(&o), "--envelope", ENVELOPE]);
    assert_eq!(out.status.code(), Some(1), "{}", show(&out));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("run.failure") && table.contains("disappeared"),
        "{table}"
    );
}

#[test]
fn an_envelope_that_cannot_fit_the_run_is_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    // The envelope bounds [12, 15] s; this copy of its scenario lasts 10 s.
    let sc = paper_copy(
        dir.path(),
        "short",
        &[
            ("duration_s = 15.0", "duration_s = 10.0"),
            (SETTLE, "settle_window_s = [8.0, 10.0]"),
            (WINDOWS, "windows_s = [[0.0, 10.0]]"),
        ],
    );
    let env = dir.path().join("short.envelope.toml");
    std::fs::copy(root().join(ENVELOPE), &env).unwrap();
    let out = dir.path().join("out");
    let o = platoon(&["sim", s(&sc), "--out", s(&out), "--quiet"]);
    expect_bad_input(&o, &["short.envelope.toml", "window_s", "outside the run"]);
    assert!(!out.exists(), "nothing may be written");

    // A platoon size the envelope does not allow.
    let text = std::fs::read_to_string(root().join(ENVELOPE)).unwrap();
    let sized = dir.path().join("sized.envelope.toml");
    let rules: String = text
        .lines()
        .take_while(|l| !l.starts_with("[[spacing_error]]"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&sized, rules.replace("followers = 8", "followers = 7")).unwrap();
    let sc = paper_copy(dir.path(), "sized", &[]);
    let o = platoon(&["sim", s(&sc), "--out", s(&out), "--quiet"]);
    expect_bad_input(
        &o,
        &["sized.envelope.toml", "envelope.followers", "8 followers"],
    );
    assert!(!out.exists(), "nothing may be written");

    // --no-check skips it.
    let o = platoon(&[
        "sim",
        s(&sc),
        "--out",
        s(&out),
        "--quiet",
        "--no-plots",
        "--no-check",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
}

/// One follower's figures computed from the whole of trace.csv at once, independently of the
/// streaming computation: max|e| over the run and on each window, min gap, max|u|, triggers and
/// the smallest inter-event time after `transient_s`.
#[derive(Debug, Default, PartialEq)]
struct WholeTrace {
    max_abs_error_m: f64,
    windows: Vec<f64>,
    min_gap_m: f64,
    max_abs_force_n: f64,
    triggers: u64,
    min_inter_event_s: Option<f64>,
    samples: u64,
}

fn whole_trace(dir: &Path, windows: &[[f64; 2]], transient_s: f64) -> Vec<WholeTrace> {
    let mut rd = csv::Reader::from_path(dir.join("trace.csv")).unwrap();
    let h = rd.headers().unwrap().clone();
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let (t, v, e, gap, u, trig) = (
        col("time_s"),
        col("vehicle"),
        col("spacing_error_m"),
        col("gap_m"),
        col("force_n"),
        col("triggered"),
    );
    let rows: Vec<csv::StringRecord> = rd.records().map(Result::unwrap).collect();
    let n = rows
        .iter()
        .map(|r| r[v].parse::<usize>().unwrap())
        .max()
        .unwrap();
    (1..=n)
        .map(|i| {
            let mine: Vec<&csv::StringRecord> = rows
                .iter()
                .filter(|r| r[v].parse::<usize>().unwrap() == i)
                .collect();
            let num = |r: &csv::StringRecord, k: usize| r[k].parse::<f64>().unwrap();
            let peak = |w: Option<[f64; 2]>| {
                mine.iter()
                    .filter(|r| {
                        w.is_none_or(|w| num(r, t) >= w[0] - 1e-9 && num(r, t) <= w[1] + 1e-9)
                    })
                    .map(|r| num(r, e).abs())
                    .fold(0.0, f64::max)
            };
            let fired: Vec<f64> = mine
                .iter()
                .filter(|r| &r[trig] == "true")
                .map(|r| num(r, t))
                .collect();
            let after: Vec<f64> = fired
                .iter()
                .copied()
                .filter(|&x| x >= transient_s)
                .collect();
            WholeTrace {
                max_abs_error_m: peak(None),
                windows: windows.iter().map(|w| peak(Some(*w))).collect(),
                min_gap_m: mine
                    .iter()
                    .map(|r| num(r, gap))
                    .fold(f64::INFINITY, f64::min),
                max_abs_force_n: mine.iter().map(|r| num(r, u).abs()).fold(0.0, f64::max),
                triggers: fired.len() as u64,
                min_inter_event_s: after.windows(2).map(|p| p[1] - p[0]).reduce(f64::min),
                samples: mine.len() as u64,
            }
        })
        .collect()
}

#[test]
fn the_paper_figures_are_those_of_the_whole_trace_computation() {
    let dir = tempfile::tempdir().unwrap();
    let o = platoon(&[
        "sim",
        PAPER,
        "--out",
        s(dir.path()),
        "--quiet",
        "--no-plots",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    let r = summary(dir.path());
    let windows: Vec<[f64; 2]> = r.followers[0]
        .windows
        .iter()
        .map(|w| [w.from_s, w.to_s])
        .collect();
    let whole = whole_trace(dir.path(), &windows, 1.0);
    assert_eq!(whole.len(), 8);
    for (f, w) in r.followers.iter().zip(&whole) {
        let streamed = WholeTrace {
            max_abs_error_m: f.max_abs_error_m,
            windows: f
                .windows
                .iter()
                .map(|w| w.max_abs_error_m.unwrap())
                .collect(),
            min_gap_m: f.min_gap_m,
            max_abs_force_n: f.max_abs_force_n,
            triggers: f.triggers.unwrap(),
            min_inter_event_s: f.min_inter_event_s_after_transient,
            samples: 15_001,
        };
        assert_eq!(&streamed, w, "follower {}", f.vehicle.expect("a follower"));
        assert_eq!(f.commands_by_status.get("ok"), Some(&15_001));
    }
    let saved: f64 = whole
        .iter()
        .map(|w| 1.0 - w.triggers as f64 / w.samples as f64)
        .sum::<f64>()
        / 8.0;
    assert_eq!(r.overall.updates_saved_share, Some(saved));
    assert_eq!(
        r.overall.commands_by_status.values().sum::<u64>(),
        8 * 15_001
    );
    let digest = r.trace_sha256.expect("a digest");
    let bytes = std::fs::read(dir.path().join("trace.csv")).unwrap();
    use sha2::Digest;
    assert_eq!(digest, hex::encode(sha2::Sha256::digest(&bytes)));
    assert_eq!(r.failure, None);
}
