//! Hostile and broken clients of a run: stalled, slow, unread and churning observers, a dashboard
//! page that stops reading, and an impostor with the controller login, beside a bridge and two
//! `control` processes, all real processes on loopback TCP with the run's logins. Watching never
//! changes a run: the same trace bytes as without the observers, and the bridge's lock-step loop
//! never blocked serving them (its own count; the stepping times the test's observer sees are
//! printed, not judged). Only the claimed controller commands: an impostor's commands change
//! nothing, and its claim fails the run by both names. Only a vehicle's sender speaks for it on
//! the radio: forged broadcasts change nothing. Needs the venv: `bash python_bridge/setup_venv.sh`.

use crate::zenoh_support;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use platoon::transport::zenoh::credentials;
use zenoh::Wait;
use zenoh_support::{finish, listening_on, root, run, scenario, spawn};

const LIMIT: Duration = Duration::from_secs(120);

/// The runs of this file one at a time: each compares wall times.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn python() -> Option<PathBuf> {
    let p = root().join(".venv/bin/python");
    if p.exists() {
        return Some(p);
    }
    assert!(
        std::env::var_os("PLATOON_REQUIRE_PYTHON").is_none(),
        "{} missing: run `bash python_bridge/setup_venv.sh`",
        p.display()
    );
    eprintln!("skipped: {} missing", p.display());
    None
}

/// The test's own observer: when it heard the first and the last step's measurement of follower 1.
#[derive(Default)]
struct Heard {
    first: Option<Instant>,
    last: Option<(u64, Instant)>,
}

fn watch(
    ep: &str,
    cred: &Path,
    platoon: &str,
) -> (
    zenoh::Session,
    zenoh::liveliness::LivelinessToken,
    Arc<Mutex<Heard>>,
) {
    let login = wait_for_credentials(cred).observer;
    let session = zenoh_support::logged_in(ep, &login);
    let heard = Arc::new(Mutex::new(Heard::default()));
    let h = heard.clone();
    session
        .declare_subscriber(format!("platoon/{platoon}/1/measurement"))
        .callback(move |s| {
            let m = platoon::transport::zenoh::wire::decode_measurement(&s.payload().to_bytes())
                .unwrap();
            let mut h = h.lock().unwrap();
            let now = Instant::now();
            h.first.get_or_insert(now);
            h.last = Some((m.seq, now));
        })
        .background()
        .wait()
        .unwrap();
    let token = session
        .liveliness()
        .declare_token(format!("platoon/{platoon}/observer/test"))
        .wait()
        .unwrap();
    (session, token, heard)
}

fn wait_for_credentials(file: &Path) -> credentials::Credentials {
    let until = Instant::now() + Duration::from_secs(30);
    loop {
        if let Ok(c) = credentials::read(file) {
            return c;
        }
        assert!(
            Instant::now() < until,
            "no credentials in {}",
            file.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// One of tests/it/zenoh_support/observer.py's misbehaviours, logged in as the run's observer.
fn misbehave(python: &Path, ep: &str, cred: &Path, platoon: &str, how: &[&str]) -> Child {
    let mut child = Command::new(python)
        .arg(root().join("tests/it/zenoh_support/observer.py"))
        .args(["--platoon", platoon, "--connect", ep])
        .arg("--credentials")
        .arg(cred)
        .args(how)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start observer.py");
    // Subscribed before the run can start: the bridge waits for its token.
    let mut line = String::new();
    use std::io::BufRead;
    let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
    out.read_line(&mut line).unwrap();
    assert_eq!(line.trim(), "observer: ready", "observer.py {how:?}");
    std::thread::spawn(move || std::io::copy(&mut out, &mut std::io::sink()));
    child
}

/// What a split run left: its trace, how long the test's observer saw it step, the bridge's own
/// account of its lock-step loop (summary.json's `lock_step`), its processes.
struct Split {
    trace: Vec<u8>,
    stepping: Duration,
    lock_step: serde_json::Value,
    bridge: zenoh_support::Finished,
    controls: Vec<zenoh_support::Finished>,
}

impl Split {
    /// Asserts that every process of the run exited 0.
    fn ok(self) -> Self {
        eprintln!("lock_step {}", self.lock_step);
        for (c, what) in self.controls.iter().zip(["control 1-4", "control 5-8"]) {
            assert!(
                c.status.success(),
                "{what}: {}\nbridge: {}",
                c.stderr,
                self.bridge.stderr
            );
        }
        assert!(
            self.bridge.status.success(),
            "bridge: {}",
            self.bridge.stderr
        );
        self
    }
}

/// A bridge and two `control` processes on loopback TCP (all under `law`'s comparison law when
/// given), the test's observer, and whatever `attach` starts (it gets the endpoint and credential
/// file; the bridge waits for `extra` more observers). `during` runs once the run steps, with the
/// bridge's pid.
#[allow(clippy::too_many_arguments)]
fn split_run(
    s: &Path,
    out: &Path,
    platoon: &str,
    law: Option<&str>,
    extra: usize,
    flags: &[&str],
    attach: &mut dyn FnMut(&str, &Path) -> Vec<Child>,
    during: &mut dyn FnMut(u32, &str),
) -> Split {
    let (s, o) = (s.to_str().unwrap(), out.to_str().unwrap());
    let cred = out.with_extension("credentials.json");
    let wanted = (extra + 1).to_string();
    let law: Vec<&str> = law.map(|l| vec!["--law", l]).unwrap_or_default();
    let mut bridge = spawn(
        &[
            &[
                "sim",
                s,
                "--out",
                o,
                "--external-controllers",
                "--listen",
                "tcp/127.0.0.1:0",
                "--credentials",
                cred.to_str().unwrap(),
                "--wait-for-observers",
                &wanted,
                "--startup-timeout-s",
                "60",
                "--no-plots",
                "--quiet",
            ][..],
            &law,
            flags,
        ]
        .concat(),
    );
    let pid = bridge.id();
    let (ep, stderr) = listening_on(&mut bridge, "tcp");
    let control = |vehicles: &str| {
        spawn(
            &[
                &[
                    "control",
                    s,
                    "--connect",
                    &ep,
                    "--credentials",
                    cred.to_str().unwrap(),
                    "--vehicles",
                    vehicles,
                    "--startup-timeout-s",
                    "60",
                ][..],
                &law,
            ]
            .concat(),
        )
    };
    let (c1, c2) = (control("1,2,3,4"), control("5,6,7,8"));
    let (_session, _token, heard) = watch(&ep, &cred, platoon);
    let mut others = attach(&ep, &cred);
    let until = Instant::now() + LIMIT;
    while heard.lock().unwrap().first.is_none() && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(5));
    }
    during(pid, &ep);
    let mut b = finish(bridge, LIMIT, "bridge");
    b.stderr = stderr.join().unwrap();
    let controls: Vec<zenoh_support::Finished> = [(c1, "control 1-4"), (c2, "control 5-8")]
        .map(|(c, what)| finish(c, LIMIT, what))
        .into();
    // Observers that stop by themselves get a moment to; the rest are killed.
    let until = Instant::now() + Duration::from_secs(5);
    for o in &mut others {
        while o.try_wait().unwrap().is_none() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = o.kill();
        let _ = o.wait();
    }
    let h = heard.lock().unwrap();
    let (Some(first), Some((_, last))) = (h.first, h.last) else {
        panic!(
            "the test's observer heard no measurement of follower 1; bridge: exit {:?}\n{}\ncontrols:\n{}",
            b.status.code(),
            b.stderr,
            controls.iter().map(|c| c.stderr.clone()).collect::<Vec<_>>().join("\n")
        )
    };
    let summary: serde_json::Value = std::fs::read(out.join("summary.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or_default();
    Split {
        trace: std::fs::read(out.join("trace.csv")).unwrap_or_default(),
        stepping: last - first,
        lock_step: summary["lock_step"].clone(),
        bridge: b,
        controls,
    }
}

/// The paper scenario, copied under `name`, `duration_s` long; the initial errors (up to 1.5 m)
/// count on its whole-run settle window, so eps is widened to a bound it meets: every run exits 0.
fn paper(dir: &Path, name: &str, duration_s: f64) -> PathBuf {
    let path = scenario(dir, "eps_0_1.toml", name, duration_s);
    zenoh_support::widen_eps(&path);
    path
}

/// The trace bytes of `s` on the local transport, run into `out`.
fn local_trace(s: &Path, out: &Path) -> Vec<u8> {
    let (s, o) = (s.to_str().unwrap(), out.to_str().unwrap());
    let local = run(&["sim", s, "--out", o, "--no-plots", "--quiet"], LIMIT);
    assert!(local.status.success(), "{}", local.stderr);
    std::fs::read(out.join("trace.csv")).unwrap()
}

/// Runs `s` without and with the misbehaving observers, and again without; the trace bytes agree,
/// and with them the bridge's lock-step loop never blocked serving an observer (its own count of
/// voluntary context switches in those sections, which CPU contention does not move). The
/// wall times are printed as a report, not judged: on 2 cores they move with the load.
fn unaffected(
    name: &str,
    extra: usize,
    flags: &[&str],
    attach: &mut dyn FnMut(&str, &Path) -> Vec<Child>,
) {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let s = paper(tmp.path(), name, 15.0);
    let reference = local_trace(&s, &tmp.path().join("local"));
    let plain = |tag: &str| {
        split_run(
            &s,
            &tmp.path().join(tag),
            name,
            None,
            0,
            flags,
            &mut |_, _| vec![],
            &mut |_, _| {},
        )
        .ok()
    };
    let before = plain("before");
    let with = split_run(
        &s,
        &tmp.path().join("with"),
        name,
        None,
        extra,
        flags,
        attach,
        &mut |_, _| {},
    )
    .ok();
    let after = plain("after");
    for (run, tag) in [(&before, "before"), (&with, "with"), (&after, "after")] {
        assert!(
            run.trace == reference,
            "{tag}: the trace differs from the local run's"
        );
    }
    eprintln!(
        "{name}: stepping {:.3} s with the observers, {:.3} s and {:.3} s without",
        with.stepping.as_secs_f64(),
        before.stepping.as_secs_f64(),
        after.stepping.as_secs_f64()
    );
    for (run, tag) in [(&before, "before"), (&with, "with"), (&after, "after")] {
        eprintln!("{name}: {tag}: lock_step {}", run.lock_step);
    }
    never_blocked_on_observers(&with.lock_step, name);
}

/// The bridge's loop blocked in none of its observer sections (copies, matching, live frames), and
/// it counted every step of the run.
fn never_blocked_on_observers(lock_step: &serde_json::Value, name: &str) {
    let figure = |k: &str| {
        lock_step[k]
            .as_f64()
            .unwrap_or_else(|| panic!("{name}: no lock_step.{k} in summary.json: {lock_step}"))
    };
    assert_eq!(figure("steps"), 15_001.0, "{name}: {lock_step}");
    // Every step served the observers at least once: the figure covers the whole run.
    assert!(
        figure("observer_sections") >= 15_001.0,
        "{name}: {lock_step}"
    );
    // Blocking in a copy's put is only ever lock contention with Zenoh's own threads, rare
    // whatever the machine's speed: a wait on an observer's link would block a section per
    // step (a congested link) or for seconds (a Block put), as before issue 22.
    assert!(
        figure("observer_blocked_sections") * 1000.0 <= figure("observer_sections"),
        "{name}: the lock-step loop blocked serving observers in more than 1 section in 1000: {lock_step}"
    );
    assert_eq!(
        figure("wait_before_drop_us"),
        0.0,
        "{name}: Zenoh waits before it drops a copy: {lock_step}"
    );
}

#[test]
fn an_observer_whose_callback_blocks_longer_than_the_run_changes_nothing() {
    let Some(py) = python() else { return };
    let name = "zo_stalled";
    unaffected(name, 1, &[], &mut |ep, cred| {
        vec![misbehave(&py, ep, cred, name, &["--stall-s", "600"])]
    });
}

#[test]
fn a_reader_at_a_tenth_of_the_rate_and_one_whose_socket_is_not_read_change_nothing() {
    let Some(py) = python() else { return };
    let name = "zo_slow";
    // Paced, the 15 s run outlasts the SIGSTOPped observer's 10 s Zenoh lease: the bridge
    // closes its link mid-run. (Zenoh's TCP linger made that close block its one worker for
    // 10 s, and the run missed its deadlines; .cargo/config.toml sets it to 0.)
    unaffected(name, 2, &["--real-time"], &mut |ep, cred| {
        let slow = misbehave(&py, ep, cred, name, &["--slow"]);
        // Its token must reach the bridge before SIGSTOP, or the run waits for it in vain.
        let frozen = misbehave(&py, ep, cred, name, &["--settle-s", "1"]);
        // SIGSTOP: the process, its callbacks and its socket stop; the kernel buffers fill.
        // SAFETY: kill(2) on a child's pid.
        assert_eq!(unsafe { libc::kill(frozen.id() as i32, libc::SIGSTOP) }, 0);
        vec![slow, frozen]
    });
}

/// Resident memory of process `pid`, kB.
fn rss_kb(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

/// Established TCP connections whose local port is `ep`'s: the bridge's sessions.
fn sessions(ep: &str) -> usize {
    let port = ep.rsplit(':').next().unwrap().parse::<u16>().unwrap();
    let table = std::fs::read_to_string("/proc/net/tcp").unwrap();
    table
        .lines()
        .skip(1)
        .filter(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            f.len() > 3
                && f[3] == "01"
                && f[1]
                    .rsplit(':')
                    .next()
                    .and_then(|p| u16::from_str_radix(p, 16).ok())
                    == Some(port)
        })
        .count()
}

#[test]
fn observers_that_come_and_go_every_few_hundred_steps_leave_no_trace_in_the_bridge() {
    let Some(py) = python() else { return };
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let name = "zo_churn";
    let tmp = tempfile::tempdir().unwrap();
    let s = paper(tmp.path(), name, 20.0);
    let reference = local_trace(&s, &tmp.path().join("local"));
    let cycles = 20;
    let mut figures = (0, 0, 0, 0, Vec::new());
    let churned = split_run(
        &s,
        &tmp.path().join("churn"),
        name,
        None,
        0,
        // Paced: the churn is spread over the first half of the run's 20 s.
        &["--real-time"],
        &mut |_, _| vec![],
        &mut |pid, ep| {
            std::thread::sleep(Duration::from_millis(500));
            let (rss0, n0) = (rss_kb(pid), sessions(ep));
            let cred = tmp.path().join("churn.credentials.json");
            let mut churn = misbehave(
                &py,
                ep,
                &cred,
                name,
                &["--churn-steps", "300", "--cycles", &cycles.to_string()],
            );
            let mut during = Vec::new();
            while churn.try_wait().unwrap().is_none() {
                during.push(sessions(ep));
                std::thread::sleep(Duration::from_millis(20));
            }
            let mut out = String::new();
            use std::io::Read;
            churn
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut out)
                .unwrap();
            assert!(churn.wait().unwrap().success(), "observer.py: {out}");
            std::thread::sleep(Duration::from_millis(500));
            figures = (rss0, n0, rss_kb(pid), sessions(ep), during);
        },
    )
    .ok();
    let (rss0, n0, rss1, n1, during) = figures;
    assert!(
        churned.trace == reference,
        "churning observers changed the trace"
    );
    eprintln!(
        "churn: bridge RSS {rss0} kB before, {rss1} kB after {cycles} cycles; sessions {n0} before, {n1} after, up to {} during",
        during.iter().max().unwrap_or(&0)
    );
    // Two controllers and the test's observer, before and after; a churning one came and went.
    assert_eq!(n0, 3, "sessions before the churn");
    assert_eq!(n1, n0, "sessions after the churn");
    assert!(
        during.contains(&(n0 + 1)),
        "the churning observer was seen: {during:?}"
    );
    assert!(
        rss1 <= rss0 + 2048,
        "the bridge's memory grew from {rss0} kB to {rss1} kB over {cycles} observer sessions"
    );
}

#[test]
fn a_dashboard_page_that_stops_reading_its_event_stream_changes_nothing() {
    if python().is_none() {
        return;
    }
    let name = "zo_dashboard";
    let mut page = None;
    unaffected(name, 1, &[], &mut |ep, cred| {
        let mut dashboard = spawn(&[
            "dashboard",
            "--connect",
            ep,
            "--platoon",
            name,
            "--credentials",
            cred.to_str().unwrap(),
            "--http",
            "127.0.0.1:0",
        ]);
        let mut line = String::new();
        use std::io::{BufRead, Write};
        let mut out = std::io::BufReader::new(dashboard.stdout.take().unwrap());
        out.read_line(&mut line).unwrap();
        let addr = line
            .strip_prefix("dashboard: http://")
            .and_then(|r| r.split('/').next())
            .unwrap_or_else(|| panic!("not the URL line: {line}"))
            .to_string();
        std::thread::spawn(move || std::io::copy(&mut out, &mut std::io::sink()));
        // A page that asks for the event stream and never reads it: a 4 kB receive buffer fills.
        let mut stream = std::net::TcpStream::connect(&addr).unwrap();
        let small: libc::c_int = 4096;
        use std::os::fd::AsRawFd;
        // SAFETY: setsockopt(2) on an open socket, with an int of the size given.
        let set = unsafe {
            libc::setsockopt(
                stream.as_raw_fd(),
                libc::SOL_SOCKET,
                libc::SO_RCVBUF,
                (&small as *const libc::c_int).cast(),
                std::mem::size_of::<libc::c_int>() as libc::socklen_t,
            )
        };
        assert_eq!(set, 0);
        write!(
            stream,
            "GET /events HTTP/1.1\r\nHost: {addr}\r\nAccept: text/event-stream\r\n\r\n"
        )
        .unwrap();
        page = Some(stream);
        vec![dashboard]
    });
    drop(page);
}

/// tests/it/zenoh_support/impostor.py with the run's controller login; its stdout lines come back.
fn impostor(
    python: &Path,
    ep: &str,
    cred: &Path,
    platoon: &str,
    how: &[&str],
) -> (Child, Arc<Mutex<String>>) {
    let mut child = Command::new(python)
        .arg(root().join("tests/it/zenoh_support/impostor.py"))
        .args(["--platoon", platoon, "--connect", ep])
        .arg("--credentials")
        .arg(cred)
        .args(how)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start impostor.py");
    use std::io::BufRead;
    let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    assert!(line.starts_with("impostor: zid="), "impostor.py: {line}");
    let lines = Arc::new(Mutex::new(line));
    let kept = lines.clone();
    std::thread::spawn(move || {
        for l in out.lines().map_while(Result::ok) {
            let mut k = kept.lock().unwrap();
            k.push_str(&l);
            k.push('\n');
        }
    });
    (child, lines)
}

#[test]
fn an_impostor_with_the_controller_login_changes_nothing_and_its_claim_fails_the_run_by_name() {
    let Some(py) = python() else { return };
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let name = "zo_impostor";
    let tmp = tempfile::tempdir().unwrap();
    let s = paper(tmp.path(), name, 5.0);
    let reference = local_trace(&s, &tmp.path().join("local"));

    // Forged commands on every key it can try: rejected and counted, the trace unchanged.
    let mut said = None;
    let forged = split_run(
        &s,
        &tmp.path().join("forged"),
        name,
        None,
        0,
        &[],
        &mut |ep, cred| {
            let (child, lines) = impostor(&py, ep, cred, name, &[]);
            said = Some(lines);
            vec![child]
        },
        &mut |_, _| {},
    )
    .ok();
    let said = said.unwrap().lock().unwrap().clone();
    assert!(
        forged.trace == reference,
        "the impostor's commands changed the trace"
    );
    let answered = said_count(&said, "answered");
    assert!(
        answered > 1000,
        "the impostor answered {answered} measurements"
    );
    assert!(
        said.contains("heard_commands=0"),
        "the impostor learnt a command key: {said}"
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("forged/summary.json")).unwrap())
            .unwrap();
    // The forgeries on the command key, with a made-up secret and with none, reach the bridge
    // and are counted; the access control stops the copies at the hub (a controller may not
    // publish them).
    let foreign = summary["foreign_commands"].as_u64().unwrap();
    assert!(
        foreign > 2000 && foreign <= 2 * answered,
        "foreign_commands {foreign} for {answered} answered"
    );
    assert_eq!(summary["rejected_messages"].as_u64(), Some(foreign));
    assert!(
        forged.bridge.stderr.contains("without its claim's secret"),
        "{}",
        forged.bridge.stderr
    );

    // Its claim on follower 3 during the run: the run fails, naming both sessions.
    let mut zid = String::new();
    let claimed = split_run(
        &s,
        &tmp.path().join("claimed"),
        name,
        None,
        0,
        &[],
        &mut |ep, cred| {
            let (child, lines) = impostor(&py, ep, cred, name, &["--claim-at-step", "2000"]);
            zid = lines
                .lock()
                .unwrap()
                .trim()
                .trim_start_matches("impostor: zid=")
                .to_string();
            vec![child]
        },
        &mut |_, _| {},
    );
    assert_eq!(
        claimed.bridge.status.code(),
        Some(1),
        "{}",
        claimed.bridge.stderr
    );
    let err = &claimed.bridge.stderr;
    let real = claimed.controls[0]
        .stderr
        .split("as Zenoh session ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .unwrap_or_else(|| panic!("control 1-4: {}", claimed.controls[0].stderr));
    assert!(
        err.contains("follower 3 is claimed by two controllers during the run")
            && err.contains(&zid)
            && err.contains(real),
        "not both of {real} and {zid}: {err}"
    );
}

/// The count impostor.py printed as `<what>=N`.
fn said_count(said: &str, what: &str) -> u64 {
    said.split(&format!("{what}="))
        .nth(1)
        .and_then(|r| r.split_whitespace().next()?.parse().ok())
        .unwrap_or_else(|| panic!("impostor.py said no {what}: {said}"))
}

/// The controls' forged-broadcast counts of a split run, from their last lines.
fn forged_counts(split: &Split) -> Vec<u64> {
    split
        .controls
        .iter()
        .map(|c| {
            c.stdout
                .split('(')
                .nth(1)
                .and_then(|r| r.split_whitespace().next()?.parse().ok())
                .unwrap_or_else(|| panic!("not a control's last line: {}", c.stdout))
        })
        .collect()
}

#[test]
fn a_forged_broadcast_changes_nothing_even_when_another_process_hears_it_first_and_last() {
    let Some(py) = python() else { return };
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    // Ploeg reads its predecessor: follower 5 (in control 5-8) hears follower 4 (in control
    // 1-4) through Zenoh. PATH CACC reads the leader too: every follower hears the bridge's.
    for (law, forged, readers) in [("ploeg", 4, [0, 1]), ("path_cacc", 0, [4, 4])] {
        let name = format!("zo_v2v_{law}");
        let s = scenario(tmp.path(), "comparison/paper.toml", &name, 5.0);
        let reference = {
            let o = tmp.path().join(format!("{law}_local"));
            let (s, o) = (s.to_str().unwrap(), o.to_str().unwrap());
            let local = run(
                &["sim", s, "--law", law, "--out", o, "--no-plots", "--quiet"],
                LIMIT,
            );
            (
                local.status.code(),
                std::fs::read(tmp.path().join(format!("{law}_local/trace.csv"))).unwrap(),
            )
        };
        let mut said = None;
        let split = split_run(
            &s,
            &tmp.path().join(law),
            &name,
            Some(law),
            0,
            &[],
            &mut |ep, cred| {
                let (child, lines) = impostor(
                    &py,
                    ep,
                    cred,
                    &name,
                    &["--forge-v2v-of", &forged.to_string()],
                );
                said = Some(lines);
                vec![child]
            },
            &mut |_, _| {},
        );
        let said = said.unwrap().lock().unwrap().clone();
        let sent = said_count(&said, "forged_v2v");
        assert!(
            split.trace == reference.1,
            "{law}: vehicle {forged}'s forged broadcasts changed the trace"
        );
        assert_eq!(
            split.bridge.status.code(),
            reference.0,
            "{law}: {}",
            split.bridge.stderr
        );
        for c in &split.controls {
            assert!(c.status.success(), "{law}: {}", c.stderr);
        }
        // Each follower that hears vehicle `forged` through Zenoh drops every forgery that
        // reached it: about two a step, for steps 0 to 5000.
        let counts = forged_counts(&split);
        for (count, readers) in counts.iter().zip(readers) {
            assert!(
                *count <= readers * sent && *count + readers * 20 >= readers * sent,
                "{law}: {count} forgeries dropped by {readers} follower(s), {sent} sent: {counts:?}"
            );
        }
        assert!(sent > 9000, "{law}: the impostor forged {sent} broadcasts");
    }
}
