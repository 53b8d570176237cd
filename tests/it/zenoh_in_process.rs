//! The Zenoh transport through the library API: malformed and wrong-step messages rejected and
//! counted, never applied; late commands held and recorded; every f64 crossing the wire exactly.
//! Real Zenoh sessions on loopback, multicast scouting off, a time limit on every wait.

use crate::zenoh_support;

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use platoon::core::{Command, CommandStatus, Measurement, Missing, Mode, V2v};
use platoon::scenario::Scenario;
use platoon::transport::local::LocalTransport;
use platoon::transport::zenoh::{self as zt, wire, ControllerNode, ZenohArgs, ZenohBridge};
use platoon::transport::RunState;
use platoon::transport::Transport;
use proptest::prelude::*;
use zenoh::Wait;
use zenoh_support::{endpoint, run_pure, scenario};

fn local_trace(s: &Scenario, dir: &std::path::Path) -> String {
    let mut t = LocalTransport::new(platoon::assemble::onboard(s));
    run_pure(s, &mut t, dir).unwrap();
    std::fs::read_to_string(dir.join("trace.csv")).unwrap()
}

/// A raw client session on `ep`, no scouting: what a third party on the network could do.
fn raw_session(ep: &str) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"client\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    c.insert_json5("listen/endpoints", "[]").unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"{ep}\"]"))
        .unwrap();
    c.insert_json5("connect/timeout_ms", "5000").unwrap();
    c.insert_json5("connect/exit_on_failure", "true").unwrap();
    zenoh::open(c).wait().unwrap()
}

fn args(name: &str, ep: &str) -> ZenohArgs {
    ZenohArgs {
        listen: vec![ep.to_string()],
        platoon: Some(name.to_string()),
        startup_timeout_s: 20.0,
        ..ZenohArgs::default()
    }
}

#[test]
fn malformed_and_wrong_step_commands_are_rejected_counted_and_never_applied() {
    let tmp = tempfile::tempdir().unwrap();
    let path = scenario(tmp.path(), "eps_0_1.toml", "zt_malformed", 0.1);
    let s = Scenario::load(&path).unwrap();
    let reference = local_trace(&s, &tmp.path().join("local"));

    let ep = endpoint();
    let mut a = args("zt_malformed", &ep);
    a.wait_for_observers = 1; // the injector, so that it hears step 0
    let (mut bridge, node) = zt::spawn_in_process(std::slice::from_ref(&s), &a)
        .unwrap()
        .remove(0);
    let inj = raw_session(&ep);
    let pub_session = inj.clone();
    let _sub = inj
        .declare_subscriber("platoon/zt_malformed/1/measurement")
        .callback(move |sample| {
            let m = wire::decode_measurement(&sample.payload().to_bytes()).unwrap();
            if m.seq >= 10 {
                return;
            }
            // Without the claim's secret: rejected as foreign, or before that as malformed.
            let key = "platoon/zt_malformed/@lockstep/1/command";
            let wrong_step = format!(
                "{{\"seq\":{},\"force_n\":1e9,\"unmodelled_estimate_mps3\":null,\"triggered\":false,\"status\":\"ok\"}}",
                m.seq + 1000
            );
            let nan_force = format!(
                "{{\"seq\":{},\"force_n\":null,\"unmodelled_estimate_mps3\":null,\"triggered\":false,\"status\":\"ok\"}}",
                m.seq
            );
            // A measurement of a step that is not the next one never reaches the controller.
            let future = platoon::core::Measurement {
                seq: m.seq + 1000,
                gap_m: m.gap_m + 3.0,
                ..m
            };
            let mut forged = Vec::new();
            wire::encode(&future, &mut forged);
            pub_session
                .put("platoon/zt_malformed/@lockstep/1/measurement", forged)
                .allowed_destination(zenoh::sample::Locality::Remote)
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .wait()
                .unwrap();
            for payload in [b"{not json".to_vec(), wrong_step.into_bytes(), nan_force.into_bytes()] {
                pub_session
                    .put(key, payload)
                    .congestion_control(zenoh::qos::CongestionControl::Block)
                    .wait()
                    .unwrap();
            }
        })
        .wait()
        .unwrap();
    let _token = inj
        .liveliness()
        .declare_token("platoon/zt_malformed/observer/injector")
        .wait()
        .unwrap();
    bridge
        .wait_for_controllers(Duration::from_secs(20))
        .unwrap();
    run_pure(&s, &mut bridge, &tmp.path().join("zenoh")).unwrap();
    let stats = bridge.stats();
    drop(bridge);
    let report = node.expect("a node").join().unwrap().unwrap();
    assert_eq!(report.run_status, Some(RunState::Finished));
    assert_eq!(report.rejected_messages, 10, "{report:?}");
    assert_eq!(stats.rejected_messages, 30, "{stats:?}");
    assert_eq!(stats.late_commands, 0);
    let got = std::fs::read_to_string(tmp.path().join("zenoh/trace.csv")).unwrap();
    assert!(got == reference, "an injected command was applied");
}

/// A controller that declares liveliness for follower 8 and never answers.
fn silent_setup(
    name: &str,
    max_late: u32,
) -> (
    Scenario,
    ZenohBridge,
    ControllerNode,
    zenoh::Session,
    tempfile::TempDir,
) {
    let tmp = tempfile::tempdir().unwrap();
    // Five steps: each waits the whole deadline for the silent follower.
    let path = scenario(tmp.path(), "eps_0_1.toml", name, 0.004);
    let s = Scenario::load(&path).unwrap();
    let ep = endpoint();
    let mut a = args(name, &ep);
    // A second: the seven live controllers answer within it even on a loaded 2-core machine.
    a.deadline_ms = 1000;
    a.max_consecutive_late = max_late;
    let bridge = ZenohBridge::open(&a, &s).unwrap();
    let node_args = ZenohArgs {
        listen: vec![],
        connect: vec![ep.clone()],
        ..a.clone()
    };
    let node = ControllerNode::open(&node_args, &s, &[1, 2, 3, 4, 5, 6, 7]).unwrap();
    let silent = raw_session(&ep);
    (s, bridge, node, silent, tmp)
}

#[test]
fn a_command_that_misses_the_deadline_holds_the_previous_force_and_is_recorded() {
    let (s, mut bridge, node, silent, tmp) = silent_setup("zt_late", 0);
    let _token = silent
        .liveliness()
        .declare_token(format!(
            "platoon/zt_late/8/controller/{}/silent/d0/k0",
            s.fingerprint()
        ))
        .wait()
        .unwrap();
    let serving = std::thread::spawn(move || node.serve(Arc::new(AtomicBool::new(false))));
    bridge
        .wait_for_controllers(Duration::from_secs(20))
        .unwrap();
    run_pure(&s, &mut bridge, tmp.path()).unwrap();
    let stats = bridge.stats();
    drop(bridge);
    serving.join().unwrap().unwrap();
    assert_eq!(stats.late_commands, 5, "{stats:?}");
    let mut reader = csv::Reader::from_path(tmp.path().join("trace.csv")).unwrap();
    let rows: Vec<platoon::record::trace::TraceRow> =
        reader.deserialize().map(|r| r.unwrap()).collect();
    for r in rows.iter().filter(|r| r.vehicle == 8) {
        assert_eq!(r.command_status, Some(CommandStatus::HeldLate), "{r:?}");
        assert_eq!(
            r.force_n,
            Some(0.0),
            "the held force before any command is 0 N"
        );
    }
    assert!(rows
        .iter()
        .filter(|r| (1..8).contains(&r.vehicle))
        .all(|r| r.command_status == Some(CommandStatus::Ok)));
}

#[test]
fn a_controller_that_keeps_missing_the_deadline_fails_the_run_by_name() {
    let (s, mut bridge, node, silent, tmp) = silent_setup("zt_stuck", 3);
    let _token = silent
        .liveliness()
        .declare_token(format!(
            "platoon/zt_stuck/8/controller/{}/silent/d0/k0",
            s.fingerprint()
        ))
        .wait()
        .unwrap();
    let serving = std::thread::spawn(move || node.serve(Arc::new(AtomicBool::new(false))));
    bridge
        .wait_for_controllers(Duration::from_secs(20))
        .unwrap();
    let err = run_pure(&s, &mut bridge, tmp.path()).unwrap_err();
    let msg = format!("{err:#}");
    assert!(
        msg.contains("follower 8 missed the 1000 ms deadline 3 steps in a row"),
        "{msg}"
    );
    drop(bridge);
    assert_eq!(
        serving.join().unwrap().unwrap().run_status,
        Some(RunState::Failed)
    );
    let trace = platoon::record::Trace::from_csv(&tmp.path().join("trace.csv")).unwrap();
    assert_eq!(
        trace.steps, 2,
        "steps 0 and 1 ran (held late), step 2 failed"
    );
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<u64>()
            .prop_map(f64::from_bits)
            .prop_filter("finite", |x| x.is_finite()),
        -1e7..1e7f64,
        Just(0.0),
        Just(-0.0),
        Just(f64::MIN_POSITIVE),
        Just(f64::MAX),
        Just(5e-324),
    ]
}

proptest! {
    #[test]
    fn every_finite_f64_crosses_the_wire_bit_for_bit(
        seq in any::<u64>(), t in any_f64(), v in any_f64(), a in any_f64(), vp in any_f64(),
        gap in any_f64(), u in any_f64(), q in proptest::option::of(any_f64()), trig in any::<bool>(),
        gone in any::<[bool; 4]>(), held in proptest::option::of(any::<u64>())
    ) {
        let mut buf = Vec::new();
        let missing = Missing { gap: gone[0], preceding_speed: gone[1], speed: gone[2], accel: gone[3] };
        let m = Measurement { seq, time_s: t, speed_mps: v, accel_mps2: a, preceding_speed_mps: vp, gap_m: gap, missing };
        wire::encode(&m, &mut buf);
        let back = wire::decode_measurement(&buf).unwrap();
        prop_assert_eq!((back.seq, back.missing), (m.seq, missing));
        for (x, y) in [(back.time_s, t), (back.speed_mps, v), (back.accel_mps2, a), (back.preceding_speed_mps, vp), (back.gap_m, gap)] {
            prop_assert_eq!(x.to_bits(), y.to_bits());
        }
        let c = Command { seq, force_n: u, desired_accel_mps2: a, spacing_error_m: gap, unmodelled_estimate_mps3: q, triggered: trig, status: CommandStatus::Ok, mode: Some(Mode::Degraded), predecessor_v2v_seq: held, gain_edit: Some(platoon::core::GainEdit { gain: platoon::core::Gain::K3, value: u, accepted: trig }), gain_requests_overflowed: seq as u32, supervised_from_n: q };
        wire::encode(&c, &mut buf);
        let back = wire::decode_command(&buf).unwrap();
        prop_assert_eq!(back.force_n.to_bits(), u.to_bits());
        prop_assert_eq!(back.desired_accel_mps2.to_bits(), a.to_bits());
        prop_assert_eq!(back.spacing_error_m.to_bits(), gap.to_bits());
        prop_assert_eq!(back.unmodelled_estimate_mps3.map(f64::to_bits), q.map(f64::to_bits));
        prop_assert_eq!((back.seq, back.triggered, back.status), (seq, trig, CommandStatus::Ok));
        prop_assert_eq!((back.mode, back.predecessor_v2v_seq), (Some(Mode::Degraded), held));
        prop_assert_eq!(back.supervised_from_n.map(f64::to_bits), q.map(f64::to_bits));
        prop_assert_eq!(back.gain_edit.map(|e| (e.gain, e.value.to_bits(), e.accepted)), Some((platoon::core::Gain::K3, u.to_bits(), trig)));
        prop_assert_eq!(back.gain_requests_overflowed, seq as u32);
        let w = V2v { vehicle: 3, seq, speed_mps: v, accel_mps2: a, desired_accel_mps2: u };
        wire::encode(&w, &mut buf);
        let back = wire::decode_v2v(&buf).unwrap();
        prop_assert_eq!(back.vehicle, 3);
        for (x, y) in [(back.speed_mps, v), (back.accel_mps2, a), (back.desired_accel_mps2, u)] {
            prop_assert_eq!(x.to_bits(), y.to_bits());
        }
    }
}
