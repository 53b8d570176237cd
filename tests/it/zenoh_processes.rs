//! The Zenoh transport across processes: same trace bytes as in process, faults detected and named.
//! Real Zenoh sessions on loopback, multicast scouting off, a time limit on every wait.

use crate::zenoh_support;

use std::time::Duration;

use platoon::record::Trace;
use zenoh::Wait;
use zenoh_support::{endpoint, finish, listening_on, root, run, scenario, spawn, with_tables};

const LIMIT: Duration = Duration::from_secs(60);

fn trace_bytes(dir: &std::path::Path) -> Vec<u8> {
    std::fs::read(dir.join("trace.csv")).expect("trace.csv")
}

/// How the three-process run is joined.
#[derive(Clone, Copy, PartialEq)]
enum Link {
    /// A unix socket in a private directory.
    Private,
    /// Loopback TCP on a port the OS picked, with the bridge's per-run credentials.
    AuthenticatedTcp,
}

/// Local, in-process Zenoh, and a bridge with controllers in two other processes: one trace.
/// `tables` (TOML) are added to the scenario. Returns the three-process run's summary.
fn same_trace_everywhere(base: &str, name: &str, link: Link, tables: &str) -> String {
    let tmp = tempfile::tempdir().unwrap();
    let s = scenario(tmp.path(), base, name, 0.5);
    with_tables(&s, tables);
    let s = s.to_str().unwrap();
    let out = |d: &str| tmp.path().join(d).to_str().unwrap().to_string();
    let common = ["--no-plots", "--quiet"];

    let local = run(
        &[&["sim", s, "--out", &out("local")][..], &common].concat(),
        LIMIT,
    );
    assert!(local.status.code().is_some(), "{}", local.stderr);
    let inproc = run(
        &[
            &["sim", s, "--out", &out("inproc"), "--transport", "zenoh"][..],
            &common,
        ]
        .concat(),
        LIMIT,
    );
    assert_eq!(
        local.status.code(),
        inproc.status.code(),
        "{}",
        inproc.stderr
    );

    let o = out("procs");
    let listen = match link {
        Link::Private => endpoint(),
        Link::AuthenticatedTcp => "tcp/127.0.0.1:0".to_string(),
    };
    let ep = &listen;
    let mut bridge = spawn(
        &[
            &[
                "sim",
                s,
                "--out",
                &o,
                "--external-controllers",
                "--listen",
                ep,
            ][..],
            &["--startup-timeout-s", "20"],
            &common,
        ]
        .concat(),
    );
    let (ep, bridge_stderr) = match link {
        Link::Private => (listen.clone(), None),
        Link::AuthenticatedTcp => {
            let (ep, rest) = listening_on(&mut bridge, "tcp");
            (ep, Some(rest))
        }
    };
    let c1 = spawn(&[
        "control",
        s,
        "--connect",
        &ep,
        "--vehicles",
        "1,2,3,4",
        "--startup-timeout-s",
        "20",
    ]);
    let c2 = spawn(&[
        "control",
        s,
        "--connect",
        &ep,
        "--vehicles",
        "5,6,7,8",
        "--startup-timeout-s",
        "20",
    ]);
    let mut b = finish(bridge, LIMIT, "bridge");
    if let Some(rest) = bridge_stderr {
        b.stderr = rest.join().unwrap();
    }
    let r1 = finish(c1, LIMIT, "control 1-4");
    let r2 = finish(c2, LIMIT, "control 5-8");
    assert_eq!(local.status.code(), b.status.code(), "bridge: {}", b.stderr);
    assert!(r1.status.success(), "control 1-4: {}", r1.stderr);
    assert!(r2.status.success(), "control 5-8: {}", r2.stderr);
    assert!(r1.stdout.contains("run finished"), "{}", r1.stdout);

    let reference = trace_bytes(&tmp.path().join("local"));
    assert!(reference.len() > 1000);
    assert!(
        reference == trace_bytes(&tmp.path().join("inproc")),
        "in-process Zenoh trace differs from LocalTransport's"
    );
    assert!(
        reference == trace_bytes(&tmp.path().join("procs")),
        "three-process Zenoh trace differs from LocalTransport's"
    );
    let summary = std::fs::read_to_string(tmp.path().join("procs/summary.json")).unwrap();
    assert!(summary.contains("\"transport\": \"zenoh\""), "{summary}");
    assert!(summary.contains("\"late_commands\": 0"), "{summary}");
    assert!(summary.contains("\"rejected_messages\": 0"), "{summary}");
    let local_summary = std::fs::read_to_string(tmp.path().join("local/summary.json")).unwrap();
    // From the realism figures on, without the bridge's own timing (`lock_step`, Zenoh only).
    let realism = |s: &str| {
        let s = match s.find(",\n  \"lock_step\": {") {
            Some(i) => {
                let end = i + s[i..].find("\n  }").expect("lock_step's end") + 4;
                format!("{}{}", &s[..i], &s[end..])
            }
            None => s.to_string(),
        };
        s[s.find("\"realism\"").unwrap_or(0)..].to_string()
    };
    assert_eq!(
        realism(&local_summary),
        realism(&summary),
        "summaries differ"
    );
    summary
}

#[test]
fn eso_trace_is_byte_identical_local_in_process_and_across_processes() {
    same_trace_everywhere("eps_0_1.toml", "zt_procs_eso", Link::Private, "");
}

#[test]
fn linear_v2v_trace_is_byte_identical_local_in_process_and_across_processes() {
    same_trace_everywhere("linear.toml", "zt_procs_linear", Link::AuthenticatedTcp, "");
}

/// Every impairment at once: noisy, dropping and delayed sensors, a bursty radio with random
/// delays and a blackout, limited and delayed actuators, and two controller faults.
const EVERYTHING: &str = r#"
[radio]
beacon_period_s = 0.01
loss = { model = "gilbert_elliott", good_to_bad = 0.1, bad_to_good = 0.3 }
delay = { model = "uniform", min_s = 0.0, max_s = 0.03 }
blackouts_s = [[0.2, 0.25]]

[sensors.gap]
noise_std_m = 0.05
dropout_probability = 0.05

[sensors.accel]
noise_std_mps2 = 0.03
delay_s = 0.002

[actuator]
max_traction_accel_mps2 = 3.0
max_braking_accel_mps2 = 6.0
rate_limit_n_per_s = 200000.0
input_delay_s = 0.003

[[faults]]
follower = 3
crash_s = 0.1
restart_s = 0.3
fallback = "brake"
brake_decel_mps2 = 2.0

[[faults]]
follower = 6
crash_s = 0.2
fallback = "hold_force"
"#;

#[test]
fn realism_trace_is_byte_identical_local_in_process_and_across_processes() {
    let summary = same_trace_everywhere(
        "realism/v2v_loss_30.toml",
        "zt_procs_realism",
        Link::Private,
        EVERYTHING,
    );
    let s: platoon::record::Summary = serde_json::from_str(&summary).unwrap();
    let r = s.realism.expect("realism figures");
    // The radio model, not the network, decided delivery: losses, late beacons, and everything else.
    for (what, n) in [
        ("lost", r.v2v_lost),
        ("late", r.v2v_late),
        ("saturated", r.saturated_steps),
        ("missing", r.missing_sensor_samples),
    ] {
        assert!(n > 0, "no {what} in {r:?}");
    }
    assert!(r.controller_down_s > 0.4 && r.degraded_s > 0.0, "{r:?}");
}

#[test]
fn killed_controller_fails_the_run_naming_its_vehicles_and_keeps_the_trace() {
    let tmp = tempfile::tempdir().unwrap();
    let s = scenario(tmp.path(), "eps_0_1.toml", "zt_kill", 15.0);
    let s = s.to_str().unwrap();
    let o = tmp.path().join("run");
    let ep = endpoint();
    let bridge = spawn(&[
        "sim",
        s,
        "--out",
        o.to_str().unwrap(),
        "--no-plots",
        "--quiet",
        "--external-controllers",
        "--listen",
        &ep,
        "--startup-timeout-s",
        "20",
    ]);
    let keep = spawn(&["control", s, "--connect", &ep, "--vehicles", "1,2,3,4,5,6"]);
    let mut victim = spawn(&["control", s, "--connect", &ep, "--vehicles", "7,8"]);
    // Kill -9 once the run is under way: the trace's first 1 MB buffer reached the disk
    // (about a thousand steps of the 15 001, which take over a second in all).
    let started = std::time::Instant::now();
    while std::fs::metadata(o.join("trace.csv")).map_or(0, |m| m.len()) == 0 {
        assert!(started.elapsed() < LIMIT, "the run never started");
        std::thread::sleep(Duration::from_millis(5));
    }
    victim.kill().expect("kill -9 the controller"); // SIGKILL on Unix
    let _ = victim.wait();
    let b = finish(bridge, LIMIT, "bridge");
    let _ = finish(keep, LIMIT, "surviving controller");
    assert_eq!(b.status.code(), Some(1), "bridge stderr: {}", b.stderr);
    assert!(
        b.stderr.contains("follower(s) 7, 8") && b.stderr.contains("disappeared"),
        "the error must name the vehicles: {}",
        b.stderr
    );
    let trace = Trace::from_csv(&o.join("trace.csv")).expect("a whole number of steps");
    assert!(
        trace.steps > 0 && trace.steps < 15_001,
        "{} steps",
        trace.steps
    );
    let step_in_msg = format!("the {} step(s) before it are in the trace", trace.steps);
    assert!(
        b.stderr.contains(&step_in_msg),
        "{} vs {}",
        b.stderr,
        step_in_msg
    );
}

#[test]
fn no_controller_fails_within_the_startup_timeout_with_a_message() {
    let tmp = tempfile::tempdir().unwrap();
    let s = scenario(tmp.path(), "eps_0_1.toml", "zt_nobody", 0.1);
    let o = tmp.path().join("run");
    let ep = endpoint();
    let r = run(
        &[
            "sim",
            s.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
            "--no-plots",
            "--quiet",
            "--external-controllers",
            "--listen",
            &ep,
            "--startup-timeout-s",
            "1",
        ],
        Duration::from_secs(20),
    );
    assert_eq!(r.status.code(), Some(1), "{}", r.stderr);
    assert!(
        r.stderr
            .contains("no controller for follower(s) 1, 2, 3, 4, 5, 6, 7, 8"),
        "{}",
        r.stderr
    );
    // A run that never started is a failed run, with a summary that says why.
    let summary = std::fs::read_to_string(o.join("summary.json")).expect("a summary");
    assert!(
        summary.contains("\"failure\": \"no controller for follower(s)"),
        "{summary}"
    );
    let envelope = root().join("sumo_scenarios/paper_straight/eps_0_1.envelope.toml");
    let c = run(
        &[
            "check",
            o.to_str().unwrap(),
            "--envelope",
            envelope.to_str().unwrap(),
        ],
        Duration::from_secs(20),
    );
    assert_eq!(c.status.code(), Some(1), "{}", c.stderr);
}

#[test]
fn unreachable_connect_endpoint_is_a_clear_error_in_bounded_time() {
    let tmp = tempfile::tempdir().unwrap();
    let s = scenario(tmp.path(), "eps_0_1.toml", "zt_unreachable", 0.1);
    let ep = endpoint(); // nobody listens there
    let r = run(
        &[
            "control",
            s.to_str().unwrap(),
            "--connect",
            &ep,
            "--connect-timeout-s",
            "1",
        ],
        Duration::from_secs(20),
    );
    assert_eq!(r.status.code(), Some(1), "{}", r.stderr);
    assert!(
        r.stderr.contains("cannot open the Zenoh session") && r.stderr.contains(&ep),
        "{}",
        r.stderr
    );
}

#[test]
fn controller_without_a_bridge_gives_up_after_the_startup_timeout() {
    let tmp = tempfile::tempdir().unwrap();
    let s = scenario(tmp.path(), "eps_0_1.toml", "zt_nobridge", 0.1);
    // A router that is no bridge of this platoon.
    let ep = endpoint();
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"router\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    c.insert_json5("listen/endpoints", &format!("[\"{ep}\"]"))
        .unwrap();
    let _router = zenoh::open(c).wait().unwrap();
    let r = run(
        &[
            "control",
            s.to_str().unwrap(),
            "--connect",
            &ep,
            "--startup-timeout-s",
            "1",
        ],
        Duration::from_secs(20),
    );
    assert_eq!(r.status.code(), Some(1), "{}", r.stderr);
    assert!(
        r.stderr.contains("no bridge for platoon 'zt_nobridge'"),
        "{}",
        r.stderr
    );
}

#[test]
fn usage_errors_of_control_and_bridge_exit_2_naming_the_flag() {
    let tmp = tempfile::tempdir().unwrap();
    let s = scenario(tmp.path(), "eps_0_1.toml", "zt_usage", 0.1);
    let s = s.to_str().unwrap();
    let cases: [(&[&str], &str); 4] = [
        (&["control", s, "--vehicles", "1,1"], "--vehicles"),
        (&["control", s, "--listen", "tcp/127.0.0.1:0"], "--listen"),
        (
            &["control", s, "--connect", "tcp/no-such-host.invalid:7447"],
            "--connect",
        ),
        (
            &[
                "sim",
                s,
                "--external-controllers",
                "--listen",
                "tcp/no-such-host.invalid:7447",
            ],
            "--listen",
        ),
    ];
    for (args, flag) in cases {
        let r = run(args, Duration::from_secs(20));
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains(flag), "{args:?}: {}", r.stderr);
    }
}

#[test]
fn control_rejects_a_vehicle_that_is_not_a_follower() {
    let tmp = tempfile::tempdir().unwrap();
    let s = scenario(tmp.path(), "eps_0_1.toml", "zt_badvehicle", 0.1);
    let r = run(
        &["control", s.to_str().unwrap(), "--vehicles", "0,9"],
        Duration::from_secs(20),
    );
    assert_eq!(r.status.code(), Some(2), "{}", r.stderr);
    assert!(r.stderr.contains("--vehicles"), "{}", r.stderr);
}

#[test]
fn sumo_bridge_and_a_controller_process_give_the_local_trace() {
    let tmp = tempfile::tempdir().unwrap();
    let s = root().join("sumo_scenarios/paper_straight/eps_0_1.toml");
    let s = s.to_str().unwrap();
    let out = |d: &str| tmp.path().join(d).to_str().unwrap().to_string();
    let common = ["--no-plots", "--quiet", "--no-check"];
    let local = run(
        &[
            &["run", s, "--out", &out("local"), "--transport", "local"][..],
            &common,
        ]
        .concat(),
        LIMIT,
    );
    assert_eq!(local.status.code(), Some(0), "{}", local.stderr);

    let ep = endpoint();
    let prefix = ["--platoon", "sumo_two_process"];
    let bridge = spawn(
        &[
            &["bridge", s, "--out", &out("procs"), "--listen", &ep][..],
            &prefix,
            &["--startup-timeout-s", "20"],
            &common,
        ]
        .concat(),
    );
    let control = spawn(
        &[
            &["control", s, "--connect", &ep, "--startup-timeout-s", "20"][..],
            &prefix,
        ]
        .concat(),
    );
    let b = finish(bridge, LIMIT, "bridge");
    let c = finish(control, LIMIT, "control");
    assert_eq!(b.status.code(), Some(0), "bridge: {}", b.stderr);
    assert!(c.status.success(), "control: {}", c.stderr);
    assert!(
        trace_bytes(&tmp.path().join("local")) == trace_bytes(&tmp.path().join("procs")),
        "SUMO trace over Zenoh across processes differs from the local one"
    );
}
