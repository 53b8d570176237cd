//! The Python subscriber (python_bridge/examples/watch_platoon.py) follows a live run and receives
//! every step's measurements and commands. Needs the venv: `bash python_bridge/setup_venv.sh`.

use crate::zenoh_support;

use std::process::{Command, Stdio};
use std::time::Duration;

use zenoh_support::{finish, listening_on, root, scenario, spawn};

#[test]
fn python_watcher_receives_every_step_of_a_live_run() {
    let python = root().join(".venv/bin/python");
    if !python.exists() {
        assert!(
            std::env::var_os("PLATOON_REQUIRE_PYTHON").is_none(),
            "{} missing: run `bash python_bridge/setup_venv.sh`",
            python.display()
        );
        eprintln!(
            "skipped: {} missing (bash python_bridge/setup_venv.sh)",
            python.display()
        );
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let s = scenario(tmp.path(), "linear.toml", "zt_python", 0.3);
    let s = s.to_str().unwrap();
    // The run first, on an OS-picked TCP port, authenticated: it waits for the watcher, which
    // logs in as the run's observer with the credentials the bridge wrote.
    let o = tmp.path().join("run");
    let mut run = spawn(&[
        "sim",
        s,
        "--out",
        o.to_str().unwrap(),
        "--no-plots",
        "--quiet",
        "--transport",
        "zenoh",
        "--listen",
        "tcp/127.0.0.1:0",
        "--wait-for-observers",
        "1",
        "--startup-timeout-s",
        "30",
    ]);
    let (ep, run_stderr) = listening_on(&mut run, "tcp");
    let watcher = Command::new(&python)
        .arg(root().join("python_bridge/examples/watch_platoon.py"))
        .args([
            "--scenario",
            s,
            "--connect",
            &ep,
            "--every",
            "100",
            "--timeout-s",
            "40",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start watch_platoon.py");
    let mut r = finish(run, Duration::from_secs(60), "platoon sim");
    r.stderr = run_stderr.join().unwrap();
    let w = finish(watcher, Duration::from_secs(60), "watch_platoon.py");
    assert!(r.status.code().is_some_and(|c| c <= 1), "run: {}", r.stderr);
    assert!(w.status.success(), "watcher: {}\n{}", w.stdout, w.stderr);
    let last = w.stdout.lines().last().unwrap_or_default();
    // 301 steps of 8 followers: measurements, commands and (linear law) V2V, all of them.
    assert!(
        last.contains(
            "status=finished steps=301 first=0 last=300 complete=301 incomplete=0 measurements=2408 commands=2408 v2v=2408"
        ),
        "watcher summary: {last}\nstdout:\n{}",
        w.stdout
    );
    assert!(last.ends_with("missed=0 gaps=0"), "watcher summary: {last}");
    assert!(
        w.stdout.contains("step    100 t=   0.100 s e 1:"),
        "{}",
        w.stdout
    );
}
