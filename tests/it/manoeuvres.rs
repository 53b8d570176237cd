//! Platoons that change: the force at a switch of the vehicle ahead, for every law; bad
//! `[[manoeuvres]]` input; and the manoeuvre scenarios in SUMO with traffic, over every transport.

use platoon::core::ramp::Motion;
use platoon::core::{Link, Measurement, Missing, V2v};
use std::path::Path;

use platoon::scenario::Scenario;
use platoon::world::ManoeuvreState;

use crate::common::{expect_bad_input, platoon, run_to, scenario, show, summary};

/// How follower 1 of `s` is told of the vehicle ahead.
#[derive(Clone, Copy, PartialEq)]
enum Ahead {
    /// The predecessor all along.
    NoCutIn,
    /// A cut-in, with the link that says so.
    Told,
    /// A cut-in the follower is not told of.
    Blind,
}

/// Follower 1 of `s` (its true plant, eq. Model_i) behind a predecessor driving 25 m/s with a
/// slow sway; at `SWITCH_STEP` a car 9 m closer and 3 m/s slower cuts in (unless `NoCutIn`).
/// Returns the force of every step.
fn forces_through_a_cut_in(s: &Scenario, law: &str, ahead: Ahead) -> Vec<f64> {
    let s = s.with_comparison_law(law).expect("comparison law");
    let mut onboard = platoon::assemble::onboard(&s)
        .remove(0)
        .expect("a law of ours");
    let dt = s.control_period_s;
    let plant = s.followers[0].params;
    let h = dt / f64::from(s.run.plant_substeps);
    let spacing = onboard_spacing(&s);
    let mut state = platoon::core::plant::State::new(0.0, 25.0, 0.0);
    let mut ahead_x = spacing.desired_gap_m(25.0) + s.vehicles.length_m;
    let mut forces = Vec::new();
    for k in 0..STEPS {
        let t = k as f64 * dt;
        let cut_in = k >= SWITCH_STEP && ahead != Ahead::NoCutIn;
        let sway = 0.5 * (0.7 * t).sin();
        let ahead_v = if cut_in { 22.0 } else { 25.0 + sway };
        let (x, v, a) = (state[0], state[1], state[2]);
        let gap = ahead_x - s.vehicles.length_m - x - if cut_in { 9.0 } else { 0.0 };
        let m = Measurement {
            seq: k,
            time_s: t,
            speed_mps: v,
            accel_mps2: a,
            preceding_speed_mps: ahead_v,
            gap_m: gap,
            missing: Missing::NONE,
        };
        let l = Link {
            member: true,
            switches: u32::from(cut_in),
            v2v_from: 0,
            v2v_leader: 0,
            v2v_ahead: !cut_in,
            extra_gap: Motion::default(),
            settle_s: 8.0,
        };
        let broadcast = k.checked_sub(1).map(|seq| V2v {
            vehicle: 0,
            seq,
            speed_mps: 25.0 + sway,
            accel_mps2: 0.35 * (0.7 * t).cos(),
            desired_accel_mps2: 0.35 * (0.7 * t).cos(),
        });
        let link = (ahead != Ahead::Blind).then_some(&l);
        let c = onboard.step(&m, link, broadcast, broadcast);
        forces.push(c.force_n);
        state = plant.integrate(&state, c.force_n, t, h, s.run.plant_substeps);
        // Once cut in, `ahead_x` goes on as the old predecessor; the car is 9 m behind it.
        ahead_x += if cut_in { 22.0 } else { ahead_v } * dt;
    }
    forces
}

const SWITCH_STEP: u64 = 3000;
const STEPS: u64 = 3500;

fn onboard_spacing(s: &Scenario) -> platoon::core::SpacingPolicy {
    platoon::assemble::controllers(s)
        .remove(0)
        .expect("a law of ours")
        .spacing()
}

/// The largest step-to-step force change over `range`, N.
fn largest_step(forces: &[f64], range: std::ops::Range<usize>) -> f64 {
    range
        .map(|k| (forces[k] - forces[k - 1]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn no_law_bumps_its_force_at_a_switch_of_the_vehicle_ahead() {
    let paper = Scenario::load(&scenario("comparison/paper.toml")).expect("loads");
    let real = Scenario::load(&scenario("real_car/delay_000ms.toml")).expect("loads");
    let laws: [(&Scenario, &str); 6] = [
        (&paper, "et_eso_dsc"),
        (&paper, "linear"),
        (&paper, "acc"),
        (&paper, "path_cacc"),
        (&paper, "ploeg"),
        (&real, "degraded_cacc"),
    ];
    for (s, law) in laws {
        let calm = forces_through_a_cut_in(s, law, Ahead::NoCutIn);
        let told = forces_through_a_cut_in(s, law, Ahead::Told);
        let blind = forces_through_a_cut_in(s, law, Ahead::Blind);
        let k = SWITCH_STEP as usize;
        // The law's own bound: its largest step change over the second before the switch.
        let own = largest_step(&told, k - 1000..k);
        let bump = (told[k] - calm[k]).abs();
        let unshaped = (blind[k] - calm[k]).abs();
        let after = largest_step(&told, k + 1..STEPS as usize);
        eprintln!(
            "{law}: own {own:.3e} N/step; at the switch {bump:.3e} N off the force without a \
             cut-in ({unshaped:.3e} N without the link); largest step over the next 0.5 s {after:.3e} N"
        );
        assert!(
            bump <= own,
            "{law}: at the switch the force is {bump} N off what it is without a cut-in, more \
             than the {own} N/step the law moved in the second before"
        );
        // The same jump, not told, breaks that bound: the check would catch a bump.
        assert!(
            unshaped > own,
            "{law}: without the link the jump moved the force only {unshaped} N"
        );
        assert!(
            after <= 2.0 * own,
            "{law}: a step of {after} N in the 0.5 s after the switch (own bound {own} N/step)"
        );
    }
}

/// `sumo_scenarios/manoeuvres/<base>` with `edit` applied, in `dir` with its SUMO files.
fn edited(
    dir: &Path,
    base: &str,
    tag: &str,
    edit: impl Fn(String) -> String,
) -> std::path::PathBuf {
    let base = scenario(&format!("manoeuvres/{base}"));
    for f in ["freeway.sumocfg", "freeway.net.xml", "freeway.rou.xml"] {
        std::fs::copy(base.with_file_name(f), dir.join(f)).unwrap();
    }
    let path = dir.join(format!("{tag}.toml"));
    std::fs::write(&path, edit(std::fs::read_to_string(&base).unwrap())).unwrap();
    path
}

/// A change to the scenario's text.
type Edit = Box<dyn Fn(String) -> String>;

#[test]
fn bad_manoeuvres_exit_2_naming_index_and_key_with_nothing_written() {
    let extra_leave =
        "\n[[manoeuvres]]\nkind = \"leave\"\nstart_s = 12.0\nfollower = 3\nlane = 0\n";
    let join_again =
        "\n[[manoeuvres]]\nkind = \"join\"\nstart_s = 45.0\nfollower = 3\nfrom_lane = 2\n";
    let leave_first = "\n[[manoeuvres]]\nkind = \"leave\"\nstart_s = 1.0\nfollower = 3\nlane = 0\n";
    let cases: [(&str, &str, Edit, &[&str]); 24] = [
        (
            "join_position",
            "join.toml",
            Box::new(|t| t.replace("follower = 3", "follower = 6")),
            &["manoeuvres[1].follower", "follower 6 does not exist"],
        ),
        (
            "join_lane",
            "join.toml",
            Box::new(|t| t.replace("from_lane = 2", "from_lane = 1")),
            &["manoeuvres[1].from_lane", "not beside the platoon's lane 1"],
        ),
        (
            "join_twice",
            "join.toml",
            Box::new(move |t| t + join_again),
            &[
                "manoeuvres[2].follower",
                "follower 3 comes in with manoeuvres[1] already",
            ],
        ),
        (
            "before_join",
            "join.toml",
            Box::new(move |t| t + leave_first),
            &["manoeuvres[1].start_s", "not a member before its join"],
        ),
        (
            "vehicle",
            "cut_in.toml",
            Box::new(|t| t.replace("follower = 3", "follower = 9")),
            &["manoeuvres[1].follower", "follower 9 does not exist"],
        ),
        (
            "lane",
            "cut_in.toml",
            Box::new(|t| t.replace("from_lane = 2", "from_lane = 7")),
            &["manoeuvres[1].from_lane", "lane 7 does not exist"],
        ),
        (
            "vtype",
            "cut_in.toml",
            Box::new(|t| t.replace("vehicle_type = \"cutter\"", "vehicle_type = \"truck\"")),
            &["manoeuvres[1].vehicle_type", "no vType \"truck\""],
        ),
        (
            "overlap",
            "cut_in.toml",
            Box::new(move |t| t + extra_leave),
            &["manoeuvres[2].start_s", "overlaps manoeuvres[1]"],
        ),
        (
            "platoon_id",
            "cut_in.toml",
            Box::new(|t| t.replace("vehicle_id = \"cutter\"", "vehicle_id = \"f2\"")),
            &["manoeuvres[1].vehicle_id", "is vehicle 2 of this platoon"],
        ),
        (
            "split_vehicle",
            "split.toml",
            Box::new(|t| t.replace("follower = 3", "follower = 9")),
            &["manoeuvres[1].follower", "follower 9 does not exist"],
        ),
        (
            "split_cruise",
            "split.toml",
            Box::new(|t| t.replace("cruise_speed_mps = 23.0", "cruise_speed_mps = -3.0")),
            &["manoeuvres[1].cruise_speed_mps", "must not be negative"],
        ),
        (
            "merge_approach",
            "merge.toml",
            Box::new(|t| t.replace("approach_mps = 3.0", "approach_mps = 0.0")),
            &["manoeuvres[1].approach_mps", "must be positive"],
        ),
        (
            "leave_time",
            "cut_in.toml",
            Box::new(|t| t.replace("leave_s = 16.0", "leave_s = 5.0")),
            &["manoeuvres[1].leave_s", "not after start_s"],
        ),
        (
            "exit_edge",
            "leave.toml",
            Box::new(|t| t.replace("exit_edge = \"off\"", "exit_edge = \"nowhere\"")),
            &["manoeuvres[1].exit_edge", "no edge \"nowhere\""],
        ),
        (
            "exit_unreachable",
            "leave.toml",
            Box::new(|t| t.replace("exit_edge = \"off\"", "exit_edge = \"on\"")),
            &["manoeuvres[1].exit_edge", "cannot be reached"],
        ),
        (
            "flow_id",
            "cut_in.toml",
            Box::new(|t| t.replace("vehicle_id = \"cutter\"", "vehicle_id = \"bg_through.5\"")),
            &["manoeuvres[1].vehicle_id", "flow \"bg_through\""],
        ),
        (
            "cut_in_own_lane",
            "cut_in.toml",
            Box::new(|t| t.replace("from_lane = 2", "from_lane = 1")),
            &["manoeuvres[1].from_lane", "not beside the platoon's lane 1"],
        ),
        (
            "leave_own_lane",
            "leave.toml",
            Box::new(|t| t.replace("lane = 0", "lane = 1")),
            &["manoeuvres[1].lane", "the platoon's own lane"],
        ),
        (
            "lane_change_own_lane",
            "lane_change.toml",
            Box::new(|t| t.replace("lane = 2", "lane = 1")),
            &["manoeuvres[1].lane", "the platoon's own lane"],
        ),
        (
            "merge_no_rear_group",
            "merge.toml",
            Box::new(|t| t.replace("110.0, 50.0, 30.0, 10.0", "110.0, 90.0, 70.0, 50.0")),
            &["manoeuvres[1].follower", "behind its place"],
        ),
        (
            "leave_after_end",
            "cut_in.toml",
            Box::new(|t| t.replace("leave_s = 16.0", "leave_s = 61.0")),
            &["manoeuvres[1].leave_s", "not before the run's end"],
        ),
        (
            "start_between_periods",
            "cut_in.toml",
            Box::new(|t| t.replace("start_s = 10.0", "start_s = 10.0005")),
            &["manoeuvres[1].start_s", "whole number of control periods"],
        ),
        (
            "split_too_late",
            "split.toml",
            Box::new(|t| t.replace("start_s = 8.0", "start_s = 37.0")),
            &[
                "manoeuvres[1].start_s",
                "cannot complete before the run's end",
            ],
        ),
        (
            "settle_after_end",
            "cut_in.toml",
            Box::new(|t| {
                t.replace(
                    "settle_window_s = [55.0, 60.0]",
                    "settle_window_s = [55.0, 65.0]",
                )
            }),
            &["objectives.settle_window_s", "not in the run"],
        ),
    ];
    let tmp = tempfile::tempdir().unwrap();
    for (tag, base, edit, names) in cases {
        let s = edited(tmp.path(), base, tag, edit);
        let out = tmp.path().join(format!("{tag}_out"));
        let o = run_to("run", &s, &out);
        expect_bad_input(&o, names);
        assert!(!out.exists(), "{tag}: {} was written", out.display());
    }
    let out = tmp.path().join("sim");
    let o = run_to("sim", &scenario("manoeuvres/cut_in.toml"), &out);
    expect_bad_input(&o, &["manoeuvres[1].kind", "needs SUMO", "platoon run"]);
    assert!(!out.exists());
}

/// (time, command status) of `vehicle`'s rows in the run's trace.
fn joiner_statuses(dir: &Path, vehicle: &str) -> Vec<(f64, String)> {
    let mut r = csv::Reader::from_path(dir.join("trace.csv")).expect("trace.csv");
    let head = r.headers().unwrap().clone();
    let col = |name: &str| head.iter().position(|h| h == name).expect(name);
    let (t, v, st) = (col("time_s"), col("vehicle"), col("command_status"));
    r.records()
        .map(|row| row.unwrap())
        .filter(|row| &row[v] == vehicle)
        .map(|row| (row[t].parse().unwrap(), row[st].to_string()))
        .collect()
}

/// How far a force step at a switch may exceed the law's own bound: a force that ramps steps a
/// little more each step (up to 0.3% in the shipped runs); a bump was 100 to 5600 times it.
const RAMP_SLACK: f64 = 1.05;

/// One follower row of a trace: step, gap (m; None when nothing is ahead), force (N), status.
type Row = (u64, Option<f64>, f64, String);

/// The SUMO run in `dir` took every switch without a bump: at each step where a member's gap
/// jumps by more than 1 m (a cut-in, a leave, a join ahead), and at each step where a vehicle
/// became or stopped being a member (and the step after, when its broadcast arrives), every
/// member that ran on its own law through the second before moved its force by no more than
/// `RAMP_SLACK` times the largest step it made in that second. Returns how many steps it checked.
pub fn switches_without_a_bump(dir: &Path) -> Result<usize, String> {
    let mut r = csv::Reader::from_path(dir.join("trace.csv")).map_err(|e| e.to_string())?;
    let head = r.headers().unwrap().clone();
    let col = |name: &str| head.iter().position(|h| h == name).expect(name);
    let (k, v, g, f, st) = (
        col("step"),
        col("vehicle"),
        col("gap_m"),
        col("force_n"),
        col("command_status"),
    );
    let mut rows: std::collections::BTreeMap<u32, Vec<Row>> = Default::default();
    for row in r.records() {
        let row = row.map_err(|e| e.to_string())?;
        let vehicle: u32 = row[v].parse().unwrap();
        if vehicle != 0 {
            rows.entry(vehicle).or_default().push((
                row[k].parse().unwrap(),
                row[g].parse().ok(),
                row[f].parse().unwrap(),
                row[st].to_string(),
            ));
        }
    }
    let member = |r: &Row| r.3 != "not_member";
    let mut roles = std::collections::BTreeSet::new();
    for rs in rows.values() {
        for w in rs.windows(2) {
            if member(&w[0]) != member(&w[1]) {
                roles.extend([w[1].0, w[1].0 + 1]);
            }
        }
    }
    let (mut checked, mut bumps) = (0, Vec::new());
    for (vehicle, rs) in &rows {
        for j in 1001..rs.len() {
            let (before, now) = (&rs[j - 1], &rs[j]);
            let jump = matches!((before.1, now.1), (Some(a), Some(b)) if (b - a).abs() > 1.0);
            if !(jump || roles.contains(&now.0)) || rs[j - 1001..=j].iter().any(|r| r.3 != "ok") {
                continue;
            }
            let own = rs[j - 1001..j]
                .windows(2)
                .map(|w| (w[1].2 - w[0].2).abs())
                .fold(0.0, f64::max);
            let step = (now.2 - before.2).abs();
            checked += 1;
            if step > RAMP_SLACK * own {
                bumps.push(format!(
                    "follower {vehicle} at step {}: {step:.3} N against its own bound {own:.3} N",
                    now.0
                ));
            }
        }
    }
    if bumps.is_empty() {
        Ok(checked)
    } else {
        Err(format!("{}: {}", dir.display(), bumps.join("; ")))
    }
}

fn trace_bytes(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join("trace.csv")).expect("trace.csv")
}

/// The chained scenario (a join at the tail, a cut-in and a leave) in SUMO with traffic: every
/// manoeuvre completes, nothing collides, its envelope holds, the joiner is idle until it is in,
/// and the trace is the same bytes in process, over in-process Zenoh and with the controllers
/// in two processes (the joiner's in the second).
#[test]
fn chained_manoeuvres_complete_and_give_one_trace_on_every_transport() {
    use crate::zenoh_support::{endpoint, finish, spawn};
    let tmp = tempfile::tempdir().unwrap();
    let s = scenario("manoeuvres/chained.toml");
    let s = s.to_str().unwrap();
    let out = |d: &str| tmp.path().join(d).to_str().unwrap().to_string();
    let local = platoon(&[
        "run",
        s,
        "--out",
        &out("local"),
        "--transport",
        "local",
        "--no-plots",
        "--quiet",
        "--no-check",
    ]);
    // Exit 0: δ is not judged on the followers whose gap a manoeuvre moves while it runs.
    assert_eq!(local.status.code(), Some(0), "{}", show(&local));
    let check = platoon(&["check", &out("local")]);
    assert_eq!(check.status.code(), Some(0), "envelope: {}", show(&check));
    let switches = switches_without_a_bump(&tmp.path().join("local")).unwrap();
    assert!(
        switches >= 3,
        "{switches} switch steps: the cut-in and the leave make 3"
    );
    let sum = summary(&tmp.path().join("local"));
    assert!(sum.collisions.is_empty(), "{:?}", sum.collisions);
    assert_eq!(sum.manoeuvres.len(), 3);
    for m in &sum.manoeuvres {
        assert!(
            m.completed,
            "manoeuvres[{}] ({}): {:?}",
            m.index, m.kind, m.failure
        );
        let last = m.states.last().expect("states");
        assert_eq!(last.state, ManoeuvreState::Completed);
    }
    let kinds: Vec<&str> = sum.manoeuvres.iter().map(|m| m.kind.as_str()).collect();
    assert_eq!(kinds, ["join", "cut_in", "leave"]);
    assert!(
        sum.ok && sum.delta_held && sum.reasons.is_empty(),
        "{:?}",
        sum.reasons
    );
    let exempt: Vec<(usize, usize)> = sum
        .delta_exempt
        .iter()
        .map(|x| (x.manoeuvre, x.follower))
        .collect();
    assert_eq!(exempt, [(1, 6), (2, 2), (3, 4), (3, 5)]);
    // The cut-in breaks δ on follower 2 while it runs, and the judged error leaves it out.
    let f2 = &sum.followers[1];
    assert!(f2.max_abs_error_m > sum.delta_m, "{}", f2.max_abs_error_m);
    assert!(f2.judged_max_abs_error_m <= sum.delta_m);
    let joined_s = sum.manoeuvres[0]
        .states
        .iter()
        .find(|s| s.state == ManoeuvreState::ClosingUp)
        .expect("the join's closing_up state")
        .time_s;
    let statuses = joiner_statuses(&tmp.path().join("local"), "6");
    assert!(
        statuses.len() > 1000,
        "{} rows of follower 6",
        statuses.len()
    );
    for (t, status) in &statuses {
        let want = if *t < joined_s - 1e-9 {
            "not_member"
        } else {
            "ok"
        };
        assert_eq!(status, want, "follower 6 at {t} s (in at {joined_s} s)");
    }

    let zenoh = platoon(&[
        "run",
        s,
        "--out",
        &out("zenoh"),
        "--no-plots",
        "--quiet",
        "--no-check",
    ]);
    assert_eq!(zenoh.status.code(), Some(0), "{}", show(&zenoh));

    let ep = endpoint();
    let limit = std::time::Duration::from_secs(300);
    let prefix = ["--platoon", "manoeuvres_split"];
    let bridge = spawn(
        &[
            &["bridge", s, "--out", &out("procs"), "--listen", &ep][..],
            &prefix,
            &[
                "--startup-timeout-s",
                "20",
                "--no-plots",
                "--quiet",
                "--no-check",
            ],
        ]
        .concat(),
    );
    let controls: Vec<_> = ["1,2,3", "4,5,6"]
        .iter()
        .map(|v| {
            spawn(
                &[
                    &["control", s, "--connect", &ep, "--vehicles", v][..],
                    &prefix,
                    &["--startup-timeout-s", "20"],
                ]
                .concat(),
            )
        })
        .collect();
    let b = finish(bridge, limit, "bridge");
    for c in controls {
        let c = finish(c, limit, "control");
        assert!(c.status.success(), "control: {}", c.stderr);
    }
    assert_eq!(b.status.code(), Some(0), "bridge: {}", b.stderr);
    let reference = trace_bytes(&tmp.path().join("local"));
    for d in ["zenoh", "procs"] {
        assert!(
            trace_bytes(&tmp.path().join(d)) == reference,
            "the {d} trace differs from the local one"
        );
    }
}
