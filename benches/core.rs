//! Core speed: one controller step (ns per vehicle-step) of every law that runs in Rust, and the
//! whole eps = 0.1 paper run in the pure-model backend. `cargo bench --bench core`.

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use platoon::core::{Controller, Inbox, Measurement, V2v};
use platoon::runner::{self, RunOptions};
use platoon::scenario::Scenario;
use platoon::transport::local::LocalTransport;
use platoon::world::pure::PureWorld;

/// The k-th step's measurement of the controller benches: a slowly growing drive.
fn measurement(k: u64) -> Measurement {
    let x = (k % 1000) as f64 * 1e-3;
    Measurement {
        seq: k,
        time_s: x,
        speed_mps: 10.0 + 0.1 * x,
        accel_mps2: 0.05 * x,
        preceding_speed_mps: 10.0 + 0.1 * x,
        gap_m: 4.0 + 0.01 * x,
        missing: platoon::core::Missing::NONE,
    }
}

fn scenario(rel: &str) -> Scenario {
    Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("sumo_scenarios")
            .join(rel),
    )
    .unwrap()
}

fn paper(name: &str) -> Scenario {
    scenario(&format!("paper_straight/{name}"))
}

fn controller_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("controller_step");
    let cmp = scenario("comparison/paper.toml");
    let car = scenario("real_car/delay_050ms.toml");
    let mut law = car.sections.controller;
    if let platoon::core::LawSpec::EtEsoDsc(platoon::core::law::et_eso_dsc::EtEsoDscSpec {
        actuator: Some(a),
        ..
    }) = &mut law
    {
        a.predictor = true;
    }
    let predicting = car.with_law(law).unwrap();
    // The paper's law; the same gains actuator-aware at 50 ms (limits, anti-windup, a 50-period
    // line, exact updates), and with the predictor too.
    let cases = [
        ("et_eso_dsc", &cmp, Some("et_eso_dsc")),
        ("et_eso_dsc_aware_50ms", &car, None),
        ("et_eso_dsc_aware_predictor_50ms", &predicting, None),
        ("linear", &cmp, Some("linear")),
        ("acc", &cmp, Some("acc")),
        ("path_cacc", &cmp, Some("path_cacc")),
        ("ploeg", &cmp, Some("ploeg")),
    ];
    for (name, s, law) in cases {
        let s = law.map_or_else(|| s.clone(), |l| s.with_comparison_law(l).unwrap());
        let mut ctrl = platoon::assemble::controllers(&s).swap_remove(1).unwrap();
        let mut k = 0u64;
        g.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                let m = measurement(k);
                let pre = V2v {
                    vehicle: 0,
                    seq: k - 1,
                    speed_mps: 10.0,
                    accel_mps2: 0.0,
                    desired_accel_mps2: 0.0,
                };
                let inbox = Inbox {
                    predecessor: Some(pre),
                    leader: Some(pre),
                };
                black_box(ctrl.step(black_box(&m), black_box(&inbox)))
            })
        });
    }
    // The actuator-aware law at 50 ms reading through the on-board Kalman filter (sensors at their
    // real rates): filter and law per step, against et_eso_dsc_aware_50ms.
    let rated = scenario("real_car/variants/estimator_050ms.toml");
    let mut ctrl = platoon::assemble::controllers(&rated)
        .swap_remove(1)
        .unwrap();
    let mut est = platoon::assemble::estimator(&rated, 2).unwrap();
    let (mut k, mut force_n) = (0u64, 0.0);
    g.bench_function("et_eso_dsc_aware_50ms_kalman", |b| {
        b.iter(|| {
            k += 1;
            let m = measurement(k);
            let filtered = est.filter(black_box(&m), &m, force_n);
            let inbox = Inbox {
                predecessor: None,
                leader: None,
            };
            let cmd = ctrl.step(black_box(&filtered), black_box(&inbox));
            force_n = cmd.force_n;
            black_box(cmd)
        })
    });
    // The safety supervisor alone (its ceiling and deficit estimate), and the aware law at 50 ms
    // under it, against et_eso_dsc_aware_50ms.
    let supervised = car.supervised().unwrap();
    let params = supervised.realism.supervisor.unwrap();
    let mut guard = platoon::core::supervisor::Supervisor::new(params, car.control_period_s);
    let mut k = 0u64;
    g.bench_function("supervisor", |b| {
        b.iter(|| {
            k += 1;
            let m = measurement(k);
            let a = guard.ceiling_mps2(m.speed_mps, m.accel_mps2, m.preceding_speed_mps, m.gap_m);
            guard.issued(black_box(a.min(0.1)));
            black_box(a)
        })
    });
    let mut ctrl = platoon::assemble::controllers(&supervised)
        .swap_remove(1)
        .unwrap();
    let mut guard = platoon::core::supervisor::Supervisor::new(params, car.control_period_s);
    let nominal = car.vehicles.nominal;
    let mut k = 0u64;
    g.bench_function("et_eso_dsc_aware_50ms_supervised", |b| {
        b.iter(|| {
            k += 1;
            let m = measurement(k);
            let a = guard.ceiling_mps2(m.speed_mps, m.accel_mps2, m.preceding_speed_mps, m.gap_m);
            let ceiling_n = nominal.force_n(a, m.speed_mps);
            let cmd = ctrl.step_within(&m, &Inbox::default(), Some(ceiling_n), &nominal);
            guard.issued(cmd.desired_accel_mps2);
            black_box(cmd)
        })
    });
    g.finish();
}

fn whole_run(c: &mut Criterion) {
    let scenario = paper("eps_0_1.toml");
    let dir = tempfile::tempdir().unwrap();
    let opts = RunOptions::into_dir(dir.path());
    let mut g = c.benchmark_group("paper_run_eps_0_1");
    g.sample_size(10);
    g.bench_function("pure_with_trace_and_summary", |b| {
        b.iter(|| {
            let mut world = PureWorld::new(std::slice::from_ref(&scenario)).unwrap();
            let mut transport = LocalTransport::new(platoon::assemble::onboard(&scenario));
            black_box(
                runner::run(&scenario, &mut world, &mut transport, &opts)
                    .unwrap()
                    .summary
                    .ok,
            )
        })
    });
    g.finish();
}

criterion_group!(benches, controller_step, whole_run);
criterion_main!(benches);
