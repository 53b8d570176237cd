//! A multi-host deployment: mutual TLS links and Zenoh access control by certificate name, as the
//! README sets it up. The controller of followers 1-4 holds a valid certificate, yet can neither
//! command nor claim follower 5: the bridge (the router) drops what its certificate is not granted.

use crate::zenoh_support;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use platoon::scenario::Scenario;
use platoon::transport::local::LocalTransport;
use platoon::transport::zenoh::acl::{self, Grant, Identity};
use platoon::transport::zenoh::{wire, ControllerNode, Keys, ZenohArgs, ZenohBridge};
use platoon::transport::RunState;
use serde_json::json;
use zenoh::Wait;
use zenoh_support::{certificates, run_pure, scenario, tls, write_config};

#[test]
fn over_mtls_a_controller_cannot_command_or_claim_a_follower_it_does_not_hold() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let name = "zs_mtls";
    let s = Scenario::load(&scenario(dir, "eps_0_1.toml", name, 0.2)).unwrap();
    let mut local = LocalTransport::new(platoon::assemble::onboard(&s));
    run_pure(&s, &mut local, &dir.join("local")).unwrap();

    certificates(dir, &["bridge", "node-a", "node-b"], &["localhost"]);
    let keys = Keys::new(name).unwrap();
    let access = acl::access_control(
        &keys,
        &[
            (
                Identity::CertCommonName("node-a".into()),
                Grant::Controller(Some(vec![1, 2, 3, 4])),
            ),
            (
                Identity::CertCommonName("node-b".into()),
                Grant::Controller(Some(vec![5, 6, 7, 8])),
            ),
        ],
    );
    let bridge_config = write_config(
        &dir.join("bridge.json5"),
        json!({
            "mode": "router",
            "listen": {"endpoints": ["tls/localhost:0"]},
            "scouting": {"multicast": {"enabled": false}},
            "transport": {"link": {"tls": tls(dir, "bridge")}},
            "access_control": access,
        }),
    );
    let bridge_args = ZenohArgs {
        zenoh_config: Some(bridge_config),
        platoon: Some(name.into()),
        startup_timeout_s: 20.0,
        ..ZenohArgs::default()
    };
    let mut bridge = ZenohBridge::open(&bridge_args, &s).unwrap();
    let port = bridge
        .locators()
        .into_iter()
        .find_map(|l| {
            l.strip_prefix("tls/")
                .map(|a| a.rsplit(':').next().unwrap().to_string())
        })
        .expect("a TLS locator");
    let ep = format!("tls/localhost:{port}");
    let node_config = |cn: &str| {
        write_config(
            &dir.join(format!("{cn}.json5")),
            json!({
                "mode": "client",
                "scouting": {"multicast": {"enabled": false}},
                "transport": {"link": {"tls": tls(dir, cn)}},
            }),
        )
    };
    let node_args = |cn: &str| ZenohArgs {
        zenoh_config: Some(node_config(cn)),
        connect: vec![ep.clone()],
        ..bridge_args.clone()
    };
    let a = ControllerNode::open(&node_args("node-a"), &s, &[1, 2, 3, 4]).unwrap();
    let b = ControllerNode::open(&node_args("node-b"), &s, &[5, 6, 7, 8]).unwrap();

    // node-a's certificate, in another session: answers follower 5's measurements with 1e12 N.
    let rogue_args = node_args("node-a");
    let rogue = zenoh::open(
        zenoh::Config::from_file(rogue_args.zenoh_config.as_ref().unwrap())
            .and_then(|mut c| {
                c.insert_json5("connect/endpoints", &format!("[\"{ep}\"]"))?;
                Ok(c)
            })
            .unwrap(),
    )
    .wait()
    .unwrap();
    let heard = Arc::new(AtomicU64::new(0));
    let (session, count, keys_5) = (rogue.clone(), heard.clone(), keys.clone());
    let _sub = rogue
        .declare_subscriber(keys.vehicle(5, platoon::transport::zenoh::keys::Topic::Measurement))
        .callback(move |sample| {
            let m = wire::decode_measurement(&sample.payload().to_bytes()).unwrap();
            count.fetch_add(1, Ordering::Relaxed);
            let huge = format!(
                "{{\"seq\":{},\"force_n\":1e12,\"desired_accel_mps2\":0.0,\"spacing_error_m\":0.0,\"unmodelled_estimate_mps3\":null,\"triggered\":false,\"status\":\"ok\"}}",
                m.seq
            );
            let _ = session.put(keys_5.lockstep(5, platoon::transport::zenoh::keys::Topic::Command), huge).wait();
        })
        .wait()
        .unwrap();
    // And a takeover: a claim on follower 5, under the right fingerprint.
    let _claim = rogue
        .liveliness()
        .declare_token(keys.claim(
            5,
            &platoon::transport::zenoh::keys::Claim {
                fingerprint: s.fingerprint(),
                zid: "rogue".into(),
                digest: "d0".into(),
                broadcast_key: "k0".into(),
            },
        ))
        .wait();
    let _observer = rogue
        .liveliness()
        .declare_token(keys.observers().replace('*', "rogue"))
        .wait();
    let serve_a = std::thread::spawn(move || a.serve(Arc::new(AtomicBool::new(false))));
    let serve_b = std::thread::spawn(move || b.serve(Arc::new(AtomicBool::new(false))));
    bridge
        .wait_for_controllers(Duration::from_secs(20))
        .unwrap();
    run_pure(&s, &mut bridge, &dir.join("mtls")).unwrap();
    // Granted, the rogue's commands would reach the bridge (and lose the race or be refused as
    // second commands); denied, none arrives.
    let stats = platoon::transport::Transport::stats(&bridge);
    assert_eq!(stats.rejected_messages, 0, "{stats:?}");
    drop(bridge);
    assert_eq!(
        serve_a.join().unwrap().unwrap().run_status,
        Some(RunState::Finished)
    );
    assert_eq!(
        serve_b.join().unwrap().unwrap().run_status,
        Some(RunState::Finished)
    );
    assert!(
        heard.load(Ordering::Relaxed) >= 200,
        "the rogue heard follower 5's measurements"
    );
    let trace = |d: &str| std::fs::read(dir.join(d).join("trace.csv")).unwrap();
    assert!(
        trace("mtls") == trace("local"),
        "a command from a certificate not granted follower 5 changed the run"
    );
}
