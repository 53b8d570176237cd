//! The safety supervisor through the real binary: with `--supervisor` every follower's command is
//! capped, its interventions are in the trace's `mode` column and summary.json (recounted here
//! from trace.csv), `[[supervisor]]` envelope rules bound them, and without it nothing changes.

use crate::common;

use std::path::Path;

use common::{expect_bad_input, platoon, scenario, show, summary};
use platoon::core::Mode;
use platoon::record::TraceRow;

const REAL_CAR: &str = "real_car/delay_050ms.toml";

fn sim(law: &str, supervisor: bool, out: &Path) {
    let path = scenario(REAL_CAR);
    let mut args = vec![
        "sim",
        path.to_str().unwrap(),
        "--law",
        law,
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
        "--quiet",
        "--no-check",
    ];
    if supervisor {
        args.push("--supervisor");
    }
    let o = platoon(&args);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", show(&o));
}

/// Follower `i`'s (episodes, supervised rows) from trace.csv's mode column.
fn recount(dir: &Path, i: u32) -> (u64, u64) {
    let mut r = csv::Reader::from_path(dir.join("trace.csv")).unwrap();
    let (mut episodes, mut rows, mut previous) = (0, 0, false);
    for row in r.deserialize::<TraceRow>() {
        let row = row.unwrap();
        if row.vehicle != i {
            continue;
        }
        let on = row.mode == Some(Mode::Supervised);
        episodes += u64::from(on && !previous);
        rows += u64::from(on);
        previous = on;
    }
    (episodes, rows)
}

#[test]
fn the_supervisor_counts_what_it_did_and_an_envelope_bounds_it() {
    let dir = tempfile::tempdir().unwrap();
    let (off, on) = (dir.path().join("off"), dir.path().join("on"));
    sim("ploeg", false, &off);
    sim("ploeg", true, &on);
    let (s_off, s_on) = (summary(&off), summary(&on));
    assert!(s_off.overall.supervisor.is_none());
    for f in &s_off.followers {
        assert_eq!(f.supervisor, None);
        assert_eq!(recount(&off, f.vehicle.expect("a follower")), (0, 0));
    }
    let dt = 1e-3;
    let mut total = 0;
    for f in &s_on.followers {
        let i = f.supervisor.expect("every follower is supervised");
        let (episodes, rows) = recount(&on, f.vehicle.expect("a follower"));
        assert_eq!(
            i.interventions,
            episodes,
            "follower {}",
            f.vehicle.expect("a follower")
        );
        assert!(
            (i.intervened_s - rows as f64 * dt).abs() < 1e-9,
            "{i:?} {rows}"
        );
        assert!(i.longest_s <= i.intervened_s + 1e-12 && i.largest_change_n > 0.0);
        total += episodes;
    }
    assert_eq!(s_on.overall.supervisor.unwrap().interventions, total);
    // Plexe's Ploeg collides on the real car; the supervisor leaves fewer collisions that an
    // ideal brake would avoid.
    assert!(
        s_on.collisions_avoidable < s_off.collisions_avoidable,
        "{} vs {}",
        s_on.collisions_avoidable,
        s_off.collisions_avoidable
    );

    let env = dir.path().join("supervisor.envelope.toml");
    let check = |run: &Path| {
        platoon(&[
            "check",
            run.to_str().unwrap(),
            "--envelope",
            env.to_str().unwrap(),
        ])
    };
    std::fs::write(&env, "[[supervisor]]\nmax_interventions = 0\n").unwrap();
    let held = check(&off);
    assert_eq!(held.status.code(), Some(0), "{}", show(&held));
    let failed = check(&on);
    assert_eq!(failed.status.code(), Some(1), "{}", show(&failed));
    assert!(String::from_utf8_lossy(&failed.stdout).contains("supervisor[1]"));
    std::fs::write(
        &env,
        format!("[[supervisor]]\nmax_interventions = {total}\nmax_intervened_s = 15.0\n"),
    )
    .unwrap();
    let held = check(&on);
    assert_eq!(held.status.code(), Some(0), "{}", show(&held));
    std::fs::write(&env, "[[supervisor]]\nwindow_s = [2.0, 4.0]\n").unwrap();
    expect_bad_input(&check(&on), &["supervisor[1]", "states neither"]);
}

#[test]
fn the_paper_law_under_the_supervisor_does_not_collide_on_the_real_car() {
    let dir = tempfile::tempdir().unwrap();
    sim("et_eso_dsc_aware", true, dir.path());
    let s = summary(dir.path());
    assert_eq!(s.collisions.len(), 0, "{:?}", s.collisions);
    assert!(s.overall.supervisor.unwrap().interventions > 0);
}

#[test]
fn a_supervisor_without_a_braking_figure_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let o = platoon(&[
        "sim",
        scenario("paper_straight/eps_0_1.toml").to_str().unwrap(),
        "--supervisor",
        "--out",
        dir.path().join("run").to_str().unwrap(),
    ]);
    expect_bad_input(&o, &["supervisor.braking_mps2", "[actuator]"]);
    assert!(!dir.path().join("run").exists());
}

#[test]
fn in_sumo_ploeg_no_longer_runs_into_the_car_that_cuts_in() {
    // Without the supervisor, follower 3 meets the car that cuts in (least gap -11.9 m).
    let dir = tempfile::tempdir().unwrap();
    let path = scenario("manoeuvres/cut_in.toml");
    let o = platoon(&[
        "run",
        path.to_str().unwrap(),
        "--law",
        "ploeg",
        "--supervisor",
        "--out",
        dir.path().to_str().unwrap(),
        "--no-plots",
        "--quiet",
        "--no-check",
    ]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", show(&o));
    let s = summary(dir.path());
    assert_eq!(s.collisions.len(), 0, "{:?}", s.collisions);
    assert!(s.overall.min_gap_m > 0.0, "{}", s.overall.min_gap_m);
    let third = s.followers[2].supervisor.unwrap();
    assert!(
        third.interventions > 0 && third.largest_change_n > 0.0,
        "{third:?}"
    );
    assert!(recount(dir.path(), 3).0 == third.interventions);
}
