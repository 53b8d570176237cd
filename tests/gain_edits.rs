//! Gains changed while the platoon drives: an operator's request over Zenoh is taken at a step
//! boundary and recorded with its step, a gain outside the validator's bounds is refused naming the
//! bound, only the operator login may ask, and the recorded edits replay the run byte for byte.
//! Real Zenoh sessions; the operator and the observer are plain zenoh clients.

mod zenoh_support;

use std::sync::{Arc, Mutex};
use std::time::Duration;

use platoon::core::Gain;
use platoon::scenario::tuning::recorded_edits;
use platoon::scenario::Scenario;
use platoon::transport::local::LocalTransport;
use platoon::transport::zenoh::{self as zt, credentials, wire, ZenohArgs};
use zenoh::Wait;
use zenoh_support::{run_pure, scenario, with_tables};

fn trace(dir: &std::path::Path) -> Vec<u8> {
    std::fs::read(dir.join("trace.csv")).unwrap()
}

fn summary(dir: &std::path::Path) -> platoon::record::Summary {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// A client session to `ep` logged in as `login`.
fn client(ep: &str, login: &credentials::Login) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    for (k, v) in [
        ("mode", "\"client\"".to_string()),
        ("scouting/multicast/enabled", "false".into()),
        ("connect/endpoints", format!("[\"{ep}\"]")),
        ("transport/auth/usrpwd/user", format!("\"{}\"", login.user)),
        (
            "transport/auth/usrpwd/password",
            format!("\"{}\"", login.password),
        ),
    ] {
        c.insert_json5(k, &v).unwrap();
    }
    zenoh::open(c).wait().unwrap()
}

#[test]
fn an_operator_retunes_k3_live_the_bound_is_enforced_and_the_edits_replay_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    let name = "ge_live";
    let s = Scenario::load(&scenario(tmp.path(), "eps_0_1.toml", name, 1.0)).unwrap();
    let args = ZenohArgs {
        listen: vec!["tcp/127.0.0.1:0".into()],
        platoon: Some(name.into()),
        startup_timeout_s: 20.0,
        wait_for_observers: 1,
        ..ZenohArgs::default()
    };
    let (mut bridge, node) = zt::spawn_in_process(std::slice::from_ref(&s), &args)
        .unwrap()
        .remove(0);
    let ep = bridge
        .locators()
        .into_iter()
        .find(|l| l.starts_with("tcp/"))
        .unwrap();
    let logins = credentials::read(bridge.credential_file().unwrap()).unwrap();
    let operator = client(&ep, &logins.operator);
    let observer = client(&ep, &logins.observer);
    let prefix = format!("platoon/{name}");
    let replies = Arc::new(Mutex::new(Vec::<wire::GainReply>::new()));
    let got = replies.clone();
    let _replies = operator
        .declare_subscriber(format!("{prefix}/*/gain/reply"))
        .callback(move |s| {
            let r: wire::GainReply = serde_json::from_slice(&s.payload().to_bytes()).unwrap();
            got.lock().unwrap().push(r);
        })
        .wait()
        .unwrap();
    let frames = Arc::new(Mutex::new(Vec::<platoon::record::live::LiveFrame>::new()));
    let kept = frames.clone();
    let _frames = observer
        .declare_subscriber(format!("{prefix}/live"))
        .callback(move |s| {
            kept.lock()
                .unwrap()
                .push(serde_json::from_slice(&s.payload().to_bytes()).unwrap());
        })
        .wait()
        .unwrap();
    // At step 300 (0.3 s) the operator asks: follower 3's k3 to 60 (valid), follower 2's k3 to
    // 5000 (k3*T = 5 breaks the bound), and the observer tries follower 4's k3.
    let (op, obs, p) = (operator.clone(), observer.clone(), prefix.clone());
    let _ask = operator
        .declare_subscriber(format!("{prefix}/1/measurement"))
        .callback(move |s| {
            let m = wire::decode_measurement(&s.payload().to_bytes()).unwrap();
            if m.seq == 300 {
                let put = |who: &zenoh::Session, i: u32, v: f64| {
                    who.put(
                        format!("{p}/@lockstep/{i}/gain"),
                        format!("{{\"gain\":\"k3\",\"value\":{v}}}"),
                    )
                    .wait()
                    .unwrap()
                };
                put(&op, 3, 60.0);
                put(&op, 2, 5000.0);
                put(&obs, 4, 60.0);
            }
        })
        .wait()
        .unwrap();
    let _token = observer
        .liveliness()
        .declare_token(format!("{prefix}/observer/test"))
        .wait()
        .unwrap();
    bridge
        .wait_for_controllers(Duration::from_secs(20))
        .unwrap();
    let live_dir = tmp.path().join("live");
    run_pure(&s, &mut bridge, &live_dir).unwrap();
    drop(bridge);
    assert_eq!(
        node.unwrap().join().unwrap().unwrap().run_status,
        "finished"
    );
    std::thread::sleep(Duration::from_millis(200));

    let replies = replies.lock().unwrap().clone();
    let taken = replies
        .iter()
        .find(|r| r.vehicle == 3)
        .expect("follower 3 answered");
    assert!(taken.accepted, "{taken:?}");
    let step = taken.step.unwrap();
    assert!((300..400).contains(&step), "taken at step {step}");
    let refused = replies
        .iter()
        .find(|r| r.vehicle == 2)
        .expect("follower 2 answered");
    assert!(!refused.accepted);
    let reason = refused.reason.as_deref().unwrap();
    assert!(
        reason.contains("controller.k3") && reason.contains("k3*T must be < 2"),
        "{reason}"
    );
    assert!(
        !replies.iter().any(|r| r.vehicle == 4),
        "the observer's request reached a controller: {replies:?}"
    );

    // The observer saw a frame every 20 ms of the run (a frame may be dropped rather than slow
    // the run), with the new k3 from the edit's step on.
    let frames = frames.lock().unwrap().clone();
    let steps: Vec<u64> = frames.iter().map(|f| f.step).collect();
    assert!(steps.len() >= 40 && steps.len() <= 51, "{steps:?}");
    assert!(steps.windows(2).all(|w| w[0] < w[1]) && steps.iter().all(|k| k % 20 == 0));
    assert_eq!(steps.last(), Some(&1000));
    let k3 = |f: &platoon::record::live::LiveFrame| f.followers[2].gains["k3"];
    for f in &frames {
        assert_eq!(f.followers.len(), 8);
        assert_eq!(
            k3(f) == 60.0,
            f.step >= step,
            "step {}: k3 {}",
            f.step,
            k3(f)
        );
        assert!(f.followers.iter().all(|g| g.spacing_error_m.is_some()));
    }
    let triggers: usize = frames
        .iter()
        .flat_map(|f| &f.followers)
        .map(|g| g.trigger_times_s.len())
        .sum();
    assert!(triggers > 0, "no trigger instant reached the observer");

    let recorded = summary(&live_dir).gain_edits;
    assert_eq!(recorded.len(), 2, "{recorded:?}");
    let r3 = recorded.iter().find(|e| e.follower == 3).unwrap();
    assert!(r3.accepted && r3.step == step && r3.gain == Gain::K3 && r3.value == 60.0);
    let r2 = recorded.iter().find(|e| e.follower == 2).unwrap();
    assert!(!r2.accepted && r2.reason.as_deref().unwrap().contains("k3*T must be < 2"));

    // Replayed in process from the summary: the same trace, byte for byte.
    let edits = recorded_edits(&live_dir, name).unwrap();
    assert_eq!(edits.len(), 1);
    let replayed = s.with_gain_edits(&edits, &live_dir).unwrap();
    let replay_dir = tmp.path().join("replay");
    run_pure(
        &replayed,
        &mut LocalTransport::new(replayed.onboard()),
        &replay_dir,
    )
    .unwrap();
    assert!(
        trace(&replay_dir) == trace(&live_dir),
        "the replay differs from the live run"
    );
    // And the edit mattered: without it the trace differs.
    let plain_dir = tmp.path().join("plain");
    run_pure(&s, &mut LocalTransport::new(s.onboard()), &plain_dir).unwrap();
    assert!(trace(&plain_dir) != trace(&live_dir), "k3 changed nothing");
}

#[test]
fn scheduled_edits_are_validated_naming_the_edit_and_the_bound() {
    let tmp = tempfile::tempdir().unwrap();
    let path = scenario(tmp.path(), "eps_0_1.toml", "ge_bad", 0.5);
    let cases = [
        (
            "[[gain_edits]]\nstep = 10\nfollower = 2\ngain = \"k3\"\nvalue = 5000.0\n",
            vec!["gain_edits[1].k3", "k3*T must be < 2"],
        ),
        (
            "[[gain_edits]]\nstep = 10\nfollower = 9\ngain = \"k3\"\nvalue = 5.0\n",
            vec!["gain_edits[1].follower", "not a follower"],
        ),
        (
            "[[gain_edits]]\nstep = 999999\nfollower = 1\ngain = \"k3\"\nvalue = 5.0\n",
            vec!["gain_edits[1].step", "after the run's last step"],
        ),
        (
            "[[gain_edits]]\nstep = 10\nfollower = 1\ngain = \"kp\"\nvalue = 5.0\n",
            vec!["gain_edits[1].gain", "no live gain kp"],
        ),
        (
            "[[gain_edits]]\nstep = 10\nfollower = 1\ngain = \"k3\"\nvalue = -1.0\n",
            vec!["gain_edits[1].k3", "positive"],
        ),
    ];
    for (fragment, names) in cases {
        let text = std::fs::read_to_string(&path).unwrap() + fragment;
        let bad = tmp.path().join("bad.toml");
        std::fs::write(&bad, text).unwrap();
        let err = Scenario::load(&bad).unwrap_err().to_string();
        for n in names {
            assert!(err.contains(n), "{fragment}: {err} lacks {n}");
        }
    }
    // A valid schedule: taken at its step.
    with_tables(
        &path,
        "[[gain_edits]]\nstep = 100\nfollower = 2\ngain = \"k3\"\nvalue = 40.0\n",
    );
    let s = Scenario::load(&path).unwrap();
    let dir = tmp.path().join("ok");
    run_pure(&s, &mut LocalTransport::new(s.onboard()), &dir).unwrap();
    let edits = summary(&dir).gain_edits;
    assert_eq!(edits.len(), 1);
    assert!(edits[0].accepted && edits[0].step == 100 && edits[0].follower == 2);
}

fn platoon(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn in_sumo_a_run_s_recorded_edits_replay_it_byte_for_byte_and_bad_sources_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    // The scenario's SUMO files beside the shortened copies.
    let sumo = zenoh_support::root().join("sumo_scenarios/paper_straight");
    for entry in std::fs::read_dir(sumo).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e != "toml") {
            std::fs::copy(&p, tmp.path().join(p.file_name().unwrap())).unwrap();
        }
    }
    let plain = scenario(tmp.path(), "eps_0_1.toml", "ge_sumo", 1.0);
    let scheduled = tmp.path().join("scheduled.toml");
    std::fs::copy(&plain, &scheduled).unwrap();
    with_tables(
        &scheduled,
        "[[gain_edits]]\nstep = 250\nfollower = 4\ngain = \"k3\"\nvalue = 80.0\n\n[[gain_edits]]\nstep = 600\nfollower = 4\ngain = \"k1\"\nvalue = 2.0\n",
    );
    let (first, again) = (tmp.path().join("first"), tmp.path().join("again"));
    let run = |scenario: &std::path::Path, out: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "run",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--no-plots",
            "--no-check",
            "--quiet",
        ];
        args.extend_from_slice(extra);
        let o = platoon(&args);
        assert!(
            o.status.code() == Some(0) || o.status.code() == Some(1),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    // SUMO with the controllers over Zenoh (run's default), then the plain scenario with the
    // first run's edits replayed.
    run(&scheduled, &first, &[]);
    let recorded = summary(&first).gain_edits;
    assert_eq!(
        recorded
            .iter()
            .map(|e| (e.step, e.accepted))
            .collect::<Vec<_>>(),
        vec![(250, true), (600, true)]
    );
    run(&plain, &again, &["--gain-edits", first.to_str().unwrap()]);
    assert!(
        trace(&first) == trace(&again),
        "the replayed SUMO run differs"
    );
    assert_eq!(summary(&again).gain_edits, recorded);

    // Bad sources: exit 2, naming --gain-edits and the reason, nothing written.
    let other = scenario(tmp.path(), "eps_0_1.toml", "ge_other", 1.0);
    let out = tmp.path().join("never");
    for (scenario, source, reason) in [
        (&plain, tmp.path().join("missing"), "cannot read"),
        (&other, first.clone(), "not 'ge_other'"),
    ] {
        let o = platoon(&[
            "sim",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--gain-edits",
            source.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("--gain-edits") && err.contains(reason),
            "{err}"
        );
        assert!(!out.exists());
    }
}
