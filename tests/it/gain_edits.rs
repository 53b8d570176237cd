//! Gains changed while the platoon drives: an operator's request over Zenoh is taken at a step
//! boundary and recorded with its step, a gain outside the validator's bounds is refused naming the
//! bound, only the operator login may ask, and the recorded edits replay the run byte for byte.
//! Real Zenoh sessions; the operator and the observer are plain zenoh clients.

use crate::zenoh_support;

use std::sync::{Arc, Mutex};
use std::time::Duration;

use platoon::core::Gain;
use platoon::scenario::tuning::recorded_edits;
use platoon::scenario::Scenario;
use platoon::transport::local::LocalTransport;
use platoon::transport::zenoh::{self as zt, credentials, wire, ZenohArgs};
use platoon::transport::RunState;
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
    zenoh_support::logged_in(ep, login)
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
        Some(RunState::Finished)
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
        &mut LocalTransport::new(platoon::assemble::onboard(&replayed)),
        &replay_dir,
    )
    .unwrap();
    assert!(
        trace(&replay_dir) == trace(&live_dir),
        "the replay differs from the live run"
    );
    // And the edit mattered: without it the trace differs.
    let plain_dir = tmp.path().join("plain");
    run_pure(
        &s,
        &mut LocalTransport::new(platoon::assemble::onboard(&s)),
        &plain_dir,
    )
    .unwrap();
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
    run_pure(
        &s,
        &mut LocalTransport::new(platoon::assemble::onboard(&s)),
        &dir,
    )
    .unwrap();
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

// Abuse: a flood, two operators at once, followers without a controller of ours. Each run is
// a `platoon` process; the operators are zenoh clients of this test holding the operator login.

const LIMIT: Duration = Duration::from_secs(120);

/// A run started by `args` that listens on loopback TCP, writes its credentials to `cred` and
/// holds step 0 until an observer appears; a `control` process too when `control` is set.
struct Held {
    run: Option<std::process::Child>,
    control: Option<std::process::Child>,
    stderr: Option<std::thread::JoinHandle<String>>,
    keys: zt::Keys,
    operator: credentials::Login,
    ep: String,
}

impl Held {
    fn start(cmd: &str, scenario: &std::path::Path, args: &[&str], control: bool) -> Self {
        let cred = scenario.with_extension("cred.json");
        let (s, c) = (scenario.to_str().unwrap(), cred.to_str().unwrap());
        let name = scenario.file_stem().unwrap().to_str().unwrap();
        let mut all = vec![cmd, s, "--listen", "tcp/127.0.0.1:0", "--credentials", c];
        all.extend_from_slice(&["--wait-for-observers", "1", "--startup-timeout-s", "60"]);
        all.extend_from_slice(args);
        let mut run = zenoh_support::spawn(&all);
        let (ep, stderr) = zenoh_support::listening_on(&mut run, "tcp");
        let control = control.then(|| {
            zenoh_support::spawn(&[
                "control",
                s,
                "--connect",
                &ep,
                "--credentials",
                c,
                "--startup-timeout-s",
                "60",
            ])
        });
        let logins = credentials::read(&cred).unwrap();
        Self {
            run: Some(run),
            control,
            stderr: Some(stderr),
            keys: zt::Keys::new(name).unwrap(),
            operator: logins.operator,
            ep,
        }
    }

    /// An operator session, once the controllers of `claims` followers have claimed them.
    fn operator(&self, claims: usize) -> zenoh::Session {
        let op = client(&self.ep, &self.operator);
        let until = std::time::Instant::now() + LIMIT;
        loop {
            let got = op
                .liveliness()
                .get(self.keys.every_claim())
                .timeout(Duration::from_secs(5))
                .wait()
                .unwrap();
            if got.iter().count() >= claims {
                return op;
            }
            assert!(std::time::Instant::now() < until, "no controllers");
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Lets the run start (an observer token from `who`) and waits for its processes.
    fn release_and_finish(mut self, who: &zenoh::Session) {
        let observer = self.keys.observers().replace('*', "abuse");
        let _token = who.liveliness().declare_token(observer).wait().unwrap();
        let r = zenoh_support::finish(self.run.take().unwrap(), LIMIT, "the run");
        let stderr = self.stderr.take().unwrap().join().unwrap();
        assert!(matches!(r.status.code(), Some(0 | 1)), "{stderr}");
        if let Some(c) = self.control.take() {
            let c = zenoh_support::finish(c, LIMIT, "control");
            assert!(c.status.success(), "control: {}", c.stderr);
        }
    }
}

impl Drop for Held {
    /// A test that failed early leaves no process behind.
    fn drop(&mut self) {
        for c in self.run.iter_mut().chain(self.control.as_mut()) {
            if matches!(c.try_wait(), Ok(None)) {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
}

/// Replies on every follower's reply key, as they come, once the path is up: marks to follower
/// `via` until one is answered (a reply put before the controller has heard of this subscriber
/// goes nowhere, as Zenoh routes by the subscriptions it knows), then none kept.
fn replies(
    op: &zenoh::Session,
    keys: &zt::Keys,
    via: usize,
) -> (
    Arc<Mutex<Vec<wire::GainReply>>>,
    zenoh::pubsub::Subscriber<()>,
) {
    let got = Arc::new(Mutex::new(Vec::new()));
    let g = got.clone();
    let sub = op
        .declare_subscriber(keys.every_gain_reply())
        .callback(move |s| {
            let r: wire::GainReply = serde_json::from_slice(&s.payload().to_bytes()).unwrap();
            g.lock().unwrap().push(r);
        })
        .wait()
        .unwrap();
    let end = std::time::Instant::now() + LIMIT;
    while got.lock().unwrap().is_empty() {
        assert!(std::time::Instant::now() < end, "no reply to a mark");
        mark(op, keys.gain(via), 999);
        std::thread::sleep(Duration::from_millis(100));
    }
    // Stragglers of the earlier marks, then a clean slate.
    std::thread::sleep(Duration::from_millis(300));
    got.lock().unwrap().clear();
    (got, sub)
}

/// Waits until `pred` holds for the replies so far.
fn until(got: &Mutex<Vec<wire::GainReply>>, what: &str, pred: impl Fn(&[wire::GainReply]) -> bool) {
    let end = std::time::Instant::now() + LIMIT;
    while !pred(&got.lock().unwrap()) {
        assert!(
            std::time::Instant::now() < end,
            "{what}: {:?}",
            got.lock().unwrap().len()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn put(op: &zenoh::Session, key: String, payload: String) {
    op.put(key, payload)
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .wait()
        .unwrap();
}

fn request(gain: &str, value: f64) -> String {
    format!("{{\"gain\":\"{gain}\",\"value\":{value:?}}}")
}

/// Runs `platoon` to completion and asserts it ran.
fn replay(args: &[&str]) {
    let o = platoon(args);
    assert!(
        matches!(o.status.code(), Some(0 | 1)),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn trace_of(dir: &std::path::Path, run: &str) -> Vec<u8> {
    trace(&dir.join(run))
}

#[test]
fn a_burst_of_10000_requests_takes_64_one_per_step_refuses_and_counts_the_rest_and_replays_exactly()
{
    let tmp = tempfile::tempdir().unwrap();
    let s = scenario(tmp.path(), "eps_0_1.toml", "ge_burst", 1.0);
    let dir = |d: &str| tmp.path().join(d).to_str().unwrap().to_string();
    let quiet = ["--no-plots", "--quiet"];
    let (live, args) = (dir("live"), ["--external-controllers"]);
    let held = Held::start(
        "sim",
        &s,
        &[&["--out", &live][..], &args, &quiet].concat(),
        true,
    );
    let op = held.operator(8);
    let (got, _sub) = replies(&op, &held.keys, 3);
    // Before step 0, so that none is taken meanwhile: 64 wait, the rest are refused at once.
    // In bursts of 500, each followed by marks until one is answered (after every request
    // before it; replies are dropped rather than wait for a full link): unpaced, under load,
    // about a third of the requests never reached the controller.
    let value = |n: usize| 100.0 + (n % 50) as f64;
    let end = std::time::Instant::now() + LIMIT;
    for burst in 0..20 {
        for n in burst * 500..(burst + 1) * 500 {
            put(&op, held.keys.gain(3), request("k3", value(n)));
        }
        let id = format!("`mark{burst}`");
        while !got
            .lock()
            .unwrap()
            .iter()
            .any(|r| is_mark(r) && reason(r).contains(&id))
        {
            assert!(std::time::Instant::now() < end, "no mark answered");
            mark(&op, held.keys.gain(3), burst);
            std::thread::sleep(Duration::from_millis(100));
        }
    }
    held.release_and_finish(&op);
    until(&got, "64 taken", |r| {
        r.iter().filter(|r| r.step.is_some()).count() >= 64
    });
    std::thread::sleep(Duration::from_millis(200));
    let got: Vec<_> = got
        .lock()
        .unwrap()
        .iter()
        .filter(|r| !is_mark(r))
        .cloned()
        .collect();
    let (taken, refused): (Vec<_>, Vec<_>) = got.iter().partition(|r| r.step.is_some());
    let overflow = platoon::onboard::requests::overflow_reason(3);
    assert!(
        !refused.is_empty() && refused.len() <= 9936,
        "{}",
        refused.len()
    );
    for r in &refused {
        assert!(
            r.vehicle == 3 && !r.accepted && r.reason.as_deref() == Some(&overflow),
            "{r:?}"
        );
    }
    // The first 64 sent, in order, one per step from step 0.
    let taken: Vec<(u64, f64, bool)> = taken
        .iter()
        .map(|r| (r.step.unwrap(), r.value.unwrap(), r.accepted))
        .collect();
    let expected: Vec<(u64, f64, bool)> = (0..64).map(|n| (n as u64, value(n), true)).collect();
    assert_eq!(taken, expected);

    // Every refusal counted, whether or not its reply got through.
    let sum = summary(&tmp.path().join("live"));
    let recorded: Vec<(u64, f64, bool)> = sum
        .gain_edits
        .iter()
        .map(|e| (e.step, e.value, e.accepted))
        .collect();
    assert_eq!(recorded, expected);
    assert!(sum.gain_edits.iter().all(|e| e.follower == 3));
    assert_eq!(
        sum.gain_requests_overflowed,
        vec![0, 0, 9936, 0, 0, 0, 0, 0]
    );
    assert_eq!((sum.late_commands, sum.rejected_messages), (0, 0));
    assert!(sum.completed && sum.failure.is_none(), "{:?}", sum.failure);

    // The accepted edits replayed, without Zenoh: the same trace; without them, another.
    let s = s.to_str().unwrap();
    let (again, plain) = (dir("again"), dir("plain"));
    replay(
        &[
            &["sim", s, "--gain-edits", &live, "--out", &again][..],
            &quiet,
        ]
        .concat(),
    );
    replay(&[&["sim", s, "--out", &plain][..], &quiet].concat());
    assert!(
        trace_of(tmp.path(), "again") == trace_of(tmp.path(), "live"),
        "the replay differs"
    );
    assert!(
        trace_of(tmp.path(), "plain") != trace_of(tmp.path(), "live"),
        "the edits changed nothing"
    );
    let replayed = summary(&tmp.path().join("again"));
    assert_eq!(replayed.gain_edits, sum.gain_edits);
    assert!(replayed.gain_requests_overflowed.is_empty());
}

/// A request for gain `mark<id>`, which is none: answered at once, naming it, so its reply shows
/// that what `op` put on `key` before it has reached the answering side (one session's puts
/// arrive in order).
fn mark(op: &zenoh::Session, key: String, id: usize) {
    put(op, key, format!("{{\"gain\":\"mark{id}\",\"value\":0}}"));
}

fn reason(r: &wire::GainReply) -> &str {
    r.reason.as_deref().unwrap_or("")
}

fn is_mark(r: &wire::GainReply) -> bool {
    r.gain.is_none()
        && r.reason
            .as_deref()
            .is_some_and(|m| m.contains("not a gain request"))
}

#[test]
fn two_operators_setting_one_gain_at_once_are_both_taken_in_arrival_order_and_replay_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    let s = scenario(tmp.path(), "eps_0_1.toml", "ge_two_ops", 1.0);
    let dir = |d: &str| tmp.path().join(d).to_str().unwrap().to_string();
    let quiet = ["--no-plots", "--quiet"];
    let live = dir("live");
    let held = Held::start(
        "sim",
        &s,
        &[&["--out", &live, "--transport", "zenoh"][..], &quiet].concat(),
        false,
    );
    let (a, b) = (held.operator(8), held.operator(8));
    let (got, _sub) = replies(&a, &held.keys, 3);
    let frames = Arc::new(Mutex::new(Vec::<platoon::record::live::LiveFrame>::new()));
    let kept = frames.clone();
    let _frames = a
        .declare_subscriber(held.keys.live())
        .callback(move |s| {
            let f = serde_json::from_slice(&s.payload().to_bytes()).unwrap();
            kept.lock().unwrap().push(f);
        })
        .wait()
        .unwrap();
    // Both at the same instant, both waiting at the same step boundary (the run holds step 0).
    let gate = Arc::new(std::sync::Barrier::new(2));
    let both: Vec<_> = [(a.clone(), 60.0), (b.clone(), 90.0)]
        .into_iter()
        .map(|(op, v)| {
            let (gate, key) = (gate.clone(), held.keys.gain(3));
            std::thread::spawn(move || {
                gate.wait();
                put(&op, key.clone(), request("k3", v));
                mark(&op, key, 0);
            })
        })
        .collect();
    both.into_iter().for_each(|t| t.join().unwrap());
    until(&got, "both marks", |r| {
        r.iter().filter(|r| is_mark(r)).count() == 2
    });
    held.release_and_finish(&a);
    until(&got, "both replies", |r| r.len() >= 4);
    std::thread::sleep(Duration::from_millis(200));
    let got: Vec<_> = got
        .lock()
        .unwrap()
        .iter()
        .filter(|r| !is_mark(r))
        .cloned()
        .collect();
    assert_eq!(got.len(), 2, "{got:?}");
    assert!(got.iter().all(|r| r.vehicle == 3 && r.accepted), "{got:?}");
    let taken: Vec<(u64, f64)> = got
        .iter()
        .map(|r| (r.step.unwrap(), r.value.unwrap()))
        .collect();
    // The first to arrive at step 0, the other at step 1: it is in force from then on.
    assert_eq!(taken.iter().map(|t| t.0).collect::<Vec<_>>(), vec![0, 1]);
    let mut values = vec![taken[0].1, taken[1].1];
    values.sort_by(f64::total_cmp);
    assert_eq!(values, vec![60.0, 90.0]);
    let sum = summary(&tmp.path().join("live"));
    let recorded: Vec<(u64, f64)> = sum.gain_edits.iter().map(|e| (e.step, e.value)).collect();
    assert_eq!(recorded, taken);
    assert!(sum.gain_edits.iter().all(|e| e.accepted && e.follower == 3));
    let frames = frames.lock().unwrap().clone();
    let later: Vec<f64> = frames
        .iter()
        .filter(|f| f.step >= 20)
        .map(|f| f.followers[2].gains["k3"])
        .collect();
    assert!(later.len() >= 10, "{} frames", later.len());
    assert!(later.iter().all(|&k3| k3 == taken[1].1), "{later:?}");

    let s = s.to_str().unwrap();
    let again = dir("again");
    replay(
        &[
            &["sim", s, "--gain-edits", &live, "--out", &again][..],
            &quiet,
        ]
        .concat(),
    );
    assert!(
        trace_of(tmp.path(), "again") == trace_of(tmp.path(), "live"),
        "the replay differs"
    );
}

#[test]
fn in_sumo_requests_for_a_sumo_cc_follower_or_no_follower_are_refused_with_the_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let sumo = zenoh_support::root().join("sumo_scenarios/comparison");
    for entry in std::fs::read_dir(sumo).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e != "toml") {
            std::fs::copy(&p, tmp.path().join(p.file_name().unwrap())).unwrap();
        }
    }
    // Follower 5 is driven by SUMO's CC model, follower 7 by the ET-ESO law; 7 followers.
    let s = scenario(tmp.path(), "comparison/mixed.toml", "ge_cc", 1.0);
    let dir = |d: &str| tmp.path().join(d).to_str().unwrap().to_string();
    let quiet = ["--no-plots", "--quiet", "--no-check"];
    let live = dir("live");
    let held = Held::start("run", &s, &[&["--out", &live][..], &quiet].concat(), false);
    let op = held.operator(6);
    let (got, _sub) = replies(&op, &held.keys, 7);
    for (i, v) in [(5, 60.0), (7, 60.0), (0, 60.0), (8, 60.0)] {
        put(&op, held.keys.gain(i), request("k3", v));
    }
    mark(&op, held.keys.gain(5), 5);
    mark(&op, held.keys.gain(7), 7);
    // The two marks and the two followers that do not exist, before step 0.
    until(&got, "the immediate replies", |r| r.len() >= 4);
    held.release_and_finish(&op);
    until(&got, "every reply", |r| r.len() >= 6);
    std::thread::sleep(Duration::from_millis(200));
    let got = got.lock().unwrap().clone();
    assert_eq!(got.len(), 6, "{got:?}");
    let of = |i: usize| -> Vec<&wire::GainReply> {
        got.iter()
            .filter(|r| r.vehicle == i && !is_mark(r))
            .collect()
    };
    let cc = platoon::onboard::requests::in_world_reason(5);
    assert!(cc.contains("SUMO's CC model"), "{cc}");
    let five = of(5);
    assert_eq!(five.len(), 1);
    assert_eq!(
        (five[0].step, five[0].accepted, five[0].reason.as_deref()),
        (Some(0), false, Some(cc.as_str()))
    );
    let seven = of(7);
    assert_eq!(
        (seven.len(), seven[0].step, seven[0].accepted),
        (1, Some(0), true)
    );
    for i in [0, 8] {
        let r = of(i);
        assert_eq!(r.len(), 1, "{got:?}");
        let reason = r[0].reason.as_deref().unwrap();
        assert_eq!((r[0].step, r[0].accepted), (None, false));
        assert_eq!(
            reason,
            format!("there is no follower {i} in platoon 'ge_cc': followers are 1..=7")
        );
    }
    let sum = summary(&tmp.path().join("live"));
    let recorded: Vec<(u64, usize, bool, Option<String>)> = sum
        .gain_edits
        .iter()
        .map(|e| (e.step, e.follower, e.accepted, e.reason.clone()))
        .collect();
    assert_eq!(recorded, vec![(0, 5, false, Some(cc)), (0, 7, true, None)]);
    assert_eq!(sum.rejected_messages, 2, "the two requests for no follower");

    let s = s.to_str().unwrap();
    let again = dir("again");
    let args = [
        "run",
        s,
        "--gain-edits",
        &live,
        "--out",
        &again,
        "--transport",
        "local",
    ];
    replay(&[&args[..], &quiet].concat());
    assert!(
        trace_of(tmp.path(), "again") == trace_of(tmp.path(), "live"),
        "the replay differs"
    );
    let replayed = summary(&tmp.path().join("again")).gain_edits;
    assert_eq!((replayed.len(), replayed[0].follower), (1, 7));
}
