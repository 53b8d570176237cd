//! Only the platoon may command: a bridge on a network endpoint authenticates its clients, names the
//! logins it refuses (as a router does) and enforces the access control, and controllers prove
//! which scenario and followers they hold.
//! Real Zenoh sessions; the attackers are plain zenoh clients, as a third party would write them.

use crate::zenoh_support;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use platoon::scenario::Scenario;
use platoon::transport::local::LocalTransport;
use platoon::transport::zenoh::{
    self as zt, credentials, wire, ControllerNode, ZenohArgs, ZenohBridge,
};
use platoon::transport::RunState;
use zenoh::Wait;
use zenoh_support::{endpoint, run_pure, scenario};

fn trace(dir: &std::path::Path) -> Vec<u8> {
    std::fs::read(dir.join("trace.csv")).unwrap()
}

/// A client session to `ep`, logged in as `login` when given; Err when Zenoh refuses it.
fn client(ep: &str, login: Option<&credentials::Login>) -> zenoh::Result<zenoh::Session> {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"client\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"{ep}\"]"))
        .unwrap();
    c.insert_json5("connect/timeout_ms", "3000").unwrap();
    c.insert_json5("connect/exit_on_failure", "true").unwrap();
    if let Some(l) = login {
        c.insert_json5("transport/auth/usrpwd/user", &format!("\"{}\"", l.user))
            .unwrap();
        c.insert_json5(
            "transport/auth/usrpwd/password",
            &format!("\"{}\"", l.password),
        )
        .unwrap();
    }
    zenoh::open(c).wait()
}

fn tcp_args(name: &str) -> ZenohArgs {
    ZenohArgs {
        listen: vec!["tcp/127.0.0.1:0".into()],
        platoon: Some(name.into()),
        startup_timeout_s: 20.0,
        ..ZenohArgs::default()
    }
}

fn tcp_locator(bridge: &ZenohBridge) -> String {
    bridge
        .locators()
        .into_iter()
        .find(|l| l.starts_with("tcp/"))
        .expect("the bridge listens on TCP")
}

#[test]
fn a_client_without_the_run_credentials_cannot_connect() {
    let tmp = tempfile::tempdir().unwrap();
    let s = Scenario::load(&scenario(tmp.path(), "eps_0_1.toml", "zs_noauth", 0.01)).unwrap();
    let bridge = ZenohBridge::open(&tcp_args("zs_noauth"), &s).unwrap();
    let ep = tcp_locator(&bridge);
    let file = bridge
        .credential_file()
        .expect("a credential file")
        .to_path_buf();
    let mode =
        std::os::unix::fs::PermissionsExt::mode(&std::fs::metadata(&file).unwrap().permissions());
    assert_eq!(mode & 0o077, 0, "{} is readable by others", file.display());
    assert!(
        client(&ep, None).is_err(),
        "a client without credentials connected"
    );
    let forged = credentials::Login {
        user: credentials::CONTROLLER_USER.into(),
        password: "guessed".into(),
    };
    assert!(
        client(&ep, Some(&forged)).is_err(),
        "a wrong password connected"
    );
    let real = credentials::read(&file).unwrap();
    assert!(
        client(&ep, Some(&real.observer)).is_ok(),
        "the observer login must work"
    );
    drop(bridge);
    assert!(
        !file.exists(),
        "the bridge removes its credentials when it closes"
    );
}

/// What an attacker tried and what it saw.
#[derive(Default)]
struct Attempts {
    measurements_seen: AtomicU64,
    forged: AtomicU64,
}

#[test]
fn an_observer_can_watch_but_its_commands_measurements_and_claims_change_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let name = "zs_observer";
    let s = Scenario::load(&scenario(tmp.path(), "linear.toml", name, 0.2)).unwrap();
    let mut local = LocalTransport::new(platoon::assemble::onboard(&s));
    run_pure(&s, &mut local, &tmp.path().join("local")).unwrap();

    let mut a = tcp_args(name);
    a.wait_for_observers = 1; // the attacker, so that it is in from step 0
    let (mut bridge, node) = zt::spawn_in_process(std::slice::from_ref(&s), &a)
        .unwrap()
        .remove(0);
    let ep = tcp_locator(&bridge);
    let login = credentials::read(bridge.credential_file().unwrap())
        .unwrap()
        .observer;
    let attacker = client(&ep, Some(&login)).unwrap();
    let seen = Arc::new(Attempts::default());
    let (session, tally) = (attacker.clone(), seen.clone());
    let prefix = format!("platoon/{name}");
    let _sub = attacker
        .declare_subscriber(format!("{prefix}/3/measurement"))
        .callback(move |sample| {
            let m = wire::decode_measurement(&sample.payload().to_bytes()).unwrap();
            tally.measurements_seen.fetch_add(1, Ordering::Relaxed);
            let p = format!("platoon/{}", sample.key_expr().as_str().split('/').nth(1).unwrap());
            // Answer the measurement with an absurd force, and forge this and the next step's gap.
            let huge = format!(
                "{{\"seq\":{},\"force_n\":1e12,\"desired_accel_mps2\":0.0,\"spacing_error_m\":0.0,\"unmodelled_estimate_mps3\":null,\"triggered\":false,\"status\":\"ok\"}}",
                m.seq
            );
            let mut forged = Vec::new();
            for seq in [m.seq, m.seq + 1] {
                let off = platoon::core::Measurement {
                    seq,
                    gap_m: m.gap_m + 3.0,
                    ..m
                };
                wire::encode(&off, &mut forged);
                // Remote only: its own subscriber would hear it and forge again.
                // The exchange's key and the observers' copy: both denied to an observer.
                for space in ["@lockstep/", ""] {
                    let _ = session
                        .put(format!("{p}/{space}3/measurement"), forged.clone())
                        .allowed_destination(zenoh::sample::Locality::Remote)
                        .wait();
                }
            }
            let secret = "0123456789abcdef0123456789abcdef";
            let _ = session
                .put(format!("{p}/@lockstep/3/command"), huge.clone())
                .attachment(secret)
                .wait();
            let _ = session.put(format!("{p}/3/command"), huge).wait();
            let v2v = format!(
                "{{\"vehicle\":2,\"seq\":{},\"speed_mps\":90.0,\"accel_mps2\":5.0,\"desired_accel_mps2\":5.0}}",
                m.seq
            );
            let _ = session.put(format!("{p}/@lockstep/2/v2v"), v2v.clone()).wait();
            let _ = session.put(format!("{p}/2/v2v"), v2v).wait();
            tally.forged.fetch_add(8, Ordering::Relaxed);
        })
        .wait()
        .unwrap();
    // A takeover attempt: a claim on follower 3 under the right fingerprint.
    let _claim = attacker
        .liveliness()
        .declare_token(format!(
            "{prefix}/3/controller/{}/attacker/d0/k0",
            s.fingerprint()
        ))
        .wait();
    let _token = attacker
        .liveliness()
        .declare_token(format!("{prefix}/observer/attacker"))
        .wait()
        .unwrap();
    bridge
        .wait_for_controllers(Duration::from_secs(20))
        .unwrap();
    run_pure(&s, &mut bridge, &tmp.path().join("zenoh")).unwrap();
    drop(bridge);
    let report = node.expect("a node").join().unwrap().unwrap();
    assert_eq!(report.run_status, Some(RunState::Finished));
    assert!(
        seen.measurements_seen.load(Ordering::Relaxed) >= 200,
        "the observer watched"
    );
    assert!(
        seen.forged.load(Ordering::Relaxed) >= 800,
        "the observer attacked"
    );
    assert!(
        trace(&tmp.path().join("zenoh")) == trace(&tmp.path().join("local")),
        "an observer's message changed the run"
    );
}

fn private_args(name: &str, ep: &str) -> ZenohArgs {
    ZenohArgs {
        listen: vec![ep.into()],
        platoon: Some(name.into()),
        startup_timeout_s: 10.0,
        ..ZenohArgs::default()
    }
}

fn node_args(a: &ZenohArgs) -> ZenohArgs {
    ZenohArgs {
        listen: vec![],
        connect: a.listen.clone(),
        ..a.clone()
    }
}

#[test]
fn a_second_claim_on_a_follower_is_refused_before_step_0_naming_both() {
    let tmp = tempfile::tempdir().unwrap();
    let name = "zs_twice";
    let s = Scenario::load(&scenario(tmp.path(), "eps_0_1.toml", name, 0.01)).unwrap();
    let a = private_args(name, &endpoint());
    let mut bridge = ZenohBridge::open(&a, &s).unwrap();
    let first = ControllerNode::open(&node_args(&a), &s, &[3]).unwrap();
    let second = ControllerNode::open(&node_args(&a), &s, &[3]).unwrap();
    // The rest of the platoon last: the bridge would start once every follower is claimed.
    let _rest = ControllerNode::open(&node_args(&a), &s, &[1, 2, 4, 5, 6, 7, 8]).unwrap();
    let err = bridge
        .wait_for_controllers(Duration::from_secs(10))
        .unwrap_err();
    let msg = format!("{err:#}");
    assert!(err.downcast_ref::<platoon::InputError>().is_some(), "{msg}");
    assert!(
        msg.contains("follower 3 is claimed by two controllers before step 0"),
        "{msg}"
    );
    assert!(
        msg.contains(first.zid()) && msg.contains(second.zid()),
        "{msg}"
    );
}

#[test]
fn a_controller_running_another_scenario_is_refused_naming_both_fingerprints() {
    let tmp = tempfile::tempdir().unwrap();
    let name = "zs_other";
    let s = Scenario::load(&scenario(tmp.path(), "eps_0_1.toml", name, 0.01)).unwrap();
    let other_dir = tmp.path().join("other");
    std::fs::create_dir(&other_dir).unwrap();
    // The same platoon with other controller gains.
    let text = std::fs::read_to_string(&s.path)
        .unwrap()
        .replace("k1 = 0.8", "k1 = 0.81");
    let other_path = other_dir.join("other.toml");
    std::fs::write(&other_path, text).unwrap();
    let other = Scenario::load(&other_path).unwrap();
    assert_ne!(s.fingerprint(), other.fingerprint());
    let a = private_args(name, &endpoint());
    let mut bridge = ZenohBridge::open(&a, &s).unwrap();
    let node = ControllerNode::open(&node_args(&a), &other, &[1, 2, 3, 4, 5, 6, 7, 8]).unwrap();
    let serving = std::thread::spawn(move || node.serve(Arc::new(AtomicBool::new(false))));
    let err = bridge
        .wait_for_controllers(Duration::from_secs(10))
        .unwrap_err();
    let msg = format!("{err:#}");
    assert!(
        msg.contains(&s.fingerprint()) && msg.contains(&other.fingerprint()),
        "{msg}"
    );
    drop(bridge);
    let report = serving.join().unwrap().unwrap();
    assert_eq!(
        report.run_status,
        Some(RunState::Refused),
        "the node hears why"
    );
    assert!(report
        .reason
        .unwrap_or_default()
        .contains(&other.fingerprint()));
}

/// A bridge process for `s` on tcp/127.0.0.1:0 with per-run credentials in `runtime` (its
/// XDG_RUNTIME_DIR), and the endpoint it reports; the handle gives its whole stderr at exit.
fn bridge_process(
    s: &std::path::Path,
    runtime: &std::path::Path,
    out: &std::path::Path,
) -> (std::process::Child, String, std::thread::JoinHandle<String>) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(["sim", s.to_str().unwrap(), "--external-controllers"])
        .args(["--listen", "tcp/127.0.0.1:0", "--startup-timeout-s", "60"])
        .args([
            "--out",
            out.to_str().unwrap(),
            "--no-plots",
            "--quiet",
            "--no-check",
        ])
        .env("XDG_RUNTIME_DIR", runtime)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn the bridge");
    let (ep, stderr) = zenoh_support::listening_on(&mut child, "tcp");
    (child, ep, stderr)
}

/// `platoon control` for every follower of `s` against `ep`, with `credentials` if given.
fn control_process(
    s: &std::path::Path,
    ep: &str,
    runtime: &std::path::Path,
    credentials: Option<&std::path::Path>,
) -> zenoh_support::Finished {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_platoon"));
    cmd.args([
        "control",
        s.to_str().unwrap(),
        "--vehicles",
        "1,2,3,4,5,6,7,8",
    ])
    .args(["--connect", ep, "--connect-timeout-s", "2"])
    .env("XDG_RUNTIME_DIR", runtime)
    .stdin(std::process::Stdio::null())
    .stdout(std::process::Stdio::piped())
    .stderr(std::process::Stdio::piped());
    if let Some(c) = credentials {
        cmd.arg("--credentials").arg(c);
    }
    let child = cmd.spawn().expect("spawn platoon control");
    zenoh_support::finish(child, Duration::from_secs(60), "platoon control")
}

/// The credential file the bridge wrote in `runtime`, with another controller password.
fn stale_credentials(
    runtime: &std::path::Path,
    name: &str,
    dir: &std::path::Path,
) -> std::path::PathBuf {
    let real = runtime.join("platoon").join(format!("{name}.json"));
    let mut c = credentials::read(&real).expect("the bridge's credential file");
    c.controller.password = "0".repeat(c.controller.password.len());
    let path = dir.join("stale.json");
    std::fs::write(&path, serde_json::to_string(&c).unwrap()).unwrap();
    path
}

#[test]
fn a_refused_login_is_named_on_both_sides() {
    let tmp = tempfile::tempdir().unwrap();
    let name = "zs_refused";
    let s = scenario(tmp.path(), "eps_0_1.toml", name, 0.01);
    let runtime = tempfile::tempdir().unwrap();
    let (mut bridge, ep, stderr) = bridge_process(&s, runtime.path(), &tmp.path().join("out"));
    let stale = stale_credentials(runtime.path(), name, tmp.path());
    let control = control_process(&s, &ep, runtime.path(), Some(&stale));
    let _ = bridge.kill();
    let _ = bridge.wait();
    let bridge_err = stderr.join().unwrap();
    assert_ne!(control.status.code(), Some(0), "{}", control.stderr);
    assert!(
        control.stderr.contains("the login was refused"),
        "the client does not say its login was refused: {}",
        control.stderr
    );
    assert!(
        bridge_err.contains("bridge: refused a Zenoh login from tcp/127.0.0.1:")
            && bridge_err.contains(": wrong password"),
        "the bridge does not name the refused login: {bridge_err}"
    );
}

#[test]
fn a_client_of_a_bridge_that_is_down_says_nothing_listens() {
    let tmp = tempfile::tempdir().unwrap();
    let s = scenario(tmp.path(), "eps_0_1.toml", "zs_down", 0.01);
    // A port nobody listens on any more.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let creds = tmp.path().join("creds.json");
    let login = |user: &str| credentials::Login {
        user: user.into(),
        password: "x".into(),
    };
    let c = credentials::Credentials {
        platoon: "zs_down".into(),
        bridge_pid: 0,
        controller: login(credentials::CONTROLLER_USER),
        observer: login(credentials::OBSERVER_USER),
        operator: login(credentials::OPERATOR_USER),
    };
    std::fs::write(&creds, serde_json::to_string(&c).unwrap()).unwrap();
    let ep = format!("tcp/127.0.0.1:{port}");
    let control = control_process(&s, &ep, tmp.path(), Some(&creds));
    assert_ne!(control.status.code(), Some(0), "{}", control.stderr);
    assert!(
        control
            .stderr
            .contains("nothing listens there (connection refused)")
            && !control.stderr.contains("login was refused"),
        "{}",
        control.stderr
    );
}

#[test]
fn a_flood_of_refused_logins_prints_a_bounded_number_of_lines_and_the_total() {
    let tmp = tempfile::tempdir().unwrap();
    let name = "zs_flood";
    let s = scenario(tmp.path(), "eps_0_1.toml", name, 0.01);
    let runtime = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let (bridge, ep, stderr) = bridge_process(&s, runtime.path(), &out);
    let forged = credentials::Login {
        user: credentials::CONTROLLER_USER.into(),
        password: "guessed".into(),
    };
    let attempts = zt::refusals::PRINTED as usize + 5;
    let clients: Vec<_> = (0..attempts)
        .map(|_| {
            let (ep, forged) = (ep.clone(), forged.clone());
            std::thread::spawn(move || client(&ep, Some(&forged)).is_err())
        })
        .collect();
    for c in clients {
        assert!(c.join().unwrap(), "a forged login connected");
    }
    // The real controller lets the run finish, so the bridge reports its total.
    let control = control_process(&s, &ep, runtime.path(), None);
    assert_eq!(control.status.code(), Some(0), "{}", control.stderr);
    let bridge = zenoh_support::finish(bridge, Duration::from_secs(60), "the bridge");
    let err = stderr.join().unwrap();
    // The run ends on its own (exit 1: a 0.01 s run misses the paper's settling objective).
    assert!(
        bridge.stdout.contains("steps: 11/11"),
        "{}\n{err}",
        bridge.stdout
    );
    let lines = err.matches("bridge: refused a Zenoh login from").count();
    assert_eq!(lines as u64, zt::refusals::PRINTED, "{err}");
    let total: u64 = err
        .lines()
        .find_map(|l| l.strip_prefix("bridge: ")?.strip_suffix(" printed)"))
        .and_then(|l| l.split(' ').next()?.parse().ok())
        .unwrap_or_else(|| panic!("no total of refused logins: {err}"));
    assert!(total >= attempts as u64, "{total} < {attempts}: {err}");
}

#[test]
fn a_router_names_the_logins_it_refuses() {
    let tmp = tempfile::tempdir().unwrap();
    let users = tmp.path().join("users");
    std::fs::write(&users, "controller:right\n").unwrap();
    let config = zenoh_support::write_config(
        &tmp.path().join("router.json"),
        serde_json::json!({
            "mode": "router",
            "listen": { "endpoints": ["tcp/127.0.0.1:0"] },
            "scouting": { "multicast": { "enabled": false } },
            "transport": { "auth": { "usrpwd": { "dictionary_file": users } } },
            "access_control": {
                "enabled": true, "default_permission": "deny",
                "rules": [], "subjects": [], "policies": [],
            },
        }),
    );
    let mut router = zenoh_support::spawn(&["router", "--zenoh-config", config.to_str().unwrap()]);
    let (ep, stderr) = zenoh_support::listening_on(&mut router, "tcp");
    let forged = credentials::Login {
        user: "controller".into(),
        password: "wrong".into(),
    };
    assert!(
        client(&ep, Some(&forged)).is_err(),
        "a wrong password connected"
    );
    unsafe { libc::kill(router.id() as libc::pid_t, libc::SIGINT) };
    let router = zenoh_support::finish(router, Duration::from_secs(30), "the router");
    let err = stderr.join().unwrap();
    assert_eq!(router.status.code(), Some(0), "{err}");
    assert!(
        err.contains("router: refused a Zenoh login from tcp/127.0.0.1:")
            && err.contains(": wrong password"),
        "{err}"
    );
}
