//! Bad scenario input: exit code 2, a message naming the file, the key and the reason, nothing written.

use crate::common;

use common::{platoon, scenario, show};

/// Writes a variant of the eps = 0.1 scenario with `from` replaced by `to` and runs `platoon sim` on it.
fn check_rejected(from: &str, to: &str, expect: &[&str]) {
    check_rejected_in("paper_straight/eps_0_1.toml", from, to, &[], expect)
}

/// Writes a variant of `base` with `from` replaced by `to` and runs `platoon sim` on it with `extra` flags.
fn check_rejected_in(base: &str, from: &str, to: &str, extra: &[&str], expect: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenario(base)).unwrap();
    assert!(text.contains(from), "fixture lacks {from:?}");
    let file = dir.path().join("bad.toml");
    std::fs::write(&file, text.replacen(from, to, 1)).unwrap();
    let out_dir = dir.path().join("out");
    let args = [
        &[
            "sim",
            file.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ][..],
        extra,
    ]
    .concat();
    let out = platoon(&args);
    assert_eq!(out.status.code(), Some(2), "{}", show(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.toml"),
        "message does not name the file: {err}"
    );
    for e in expect {
        assert!(err.contains(e), "message lacks {e:?}: {err}");
    }
    assert!(!out_dir.exists(), "output written despite bad input");
}

#[test]
fn unknown_law_names_the_file_table_and_key() {
    check_rejected_in(
        "comparison/paper.toml",
        "kind = \"acc\"",
        "kind = \"acx\"",
        &[],
        &[
            "[comparison.laws.acc]",
            "unknown variant `acx`",
            "path_cacc",
        ],
    );
}

#[test]
fn unknown_law_parameter_names_the_file_table_and_key() {
    check_rejected_in(
        "comparison/paper.toml",
        "omega_n_rad_per_s = 0.2",
        "omega_n_rad_per_s = 0.2\nomega_n = 0.2",
        &[],
        &["[comparison.laws.path_cacc]", "unknown field `omega_n`"],
    );
}

#[test]
fn out_of_range_law_parameter_names_its_key() {
    check_rejected_in(
        "comparison/paper.toml",
        "xi = 1.0",
        "xi = 0.5",
        &[],
        &["comparison.laws.path_cacc.xi"],
    );
}

#[test]
fn an_unknown_v2v_accel_names_its_key() {
    check_rejected_in(
        "cc_crosscheck/cc_crosscheck.toml",
        "0.2\nv2v_accel = \"measured\"",
        "0.2\nv2v_accel = \"commanded\"",
        &[],
        &[
            "comparison.laws.path_cacc_measured.v2v_accel",
            "unknown variant `commanded`",
            "`desired` or `measured`",
        ],
    );
    check_rejected_in(
        "comparison/mixed.toml",
        "omega_n_rad_per_s = 0.5 }",
        "omega_n_rad_per_s = 0.5, v2v_accel = 1 }",
        &[],
        &["controller_override[2].law.v2v_accel", "got 1"],
    );
    check_rejected_in(
        "cc_crosscheck/cc_crosscheck.toml",
        "lambda_per_s = 0.1\n\n[comparison.laws.path_cacc]",
        "lambda_per_s = 0.1\nv2v_accel = \"measured\"\n\n[comparison.laws.path_cacc]",
        &[],
        &["comparison.laws.sumo_cc_acc.v2v_accel", "reads no V2V"],
    );
}

#[test]
fn path_cacc_without_the_leader_broadcast_names_the_key() {
    check_rejected_in(
        "cc_crosscheck/cc_crosscheck.toml",
        "broadcasts = true",
        "broadcasts = false",
        &["--law", "path_cacc"],
        &[
            "leader.broadcasts",
            "path_cacc",
            "reads the leader's V2V broadcast",
        ],
    );
}

#[test]
fn sumo_cc_in_the_pure_model_says_it_runs_only_in_sumo() {
    check_rejected_in(
        "comparison/paper.toml",
        "name = ",
        "name = ",
        &["--law", "sumo_cc"],
        &["comparison.laws.sumo_cc.kind", "runs only in SUMO"],
    );
}

#[test]
fn an_unknown_comparison_law_is_named() {
    check_rejected_in(
        "comparison/paper.toml",
        "name = ",
        "name = ",
        &["--law", "nope"],
        &["comparison.laws.nope", "no such law", "path_cacc"],
    );
}

#[test]
fn an_override_of_a_missing_follower_is_named() {
    check_rejected_in(
        "comparison/mixed.toml",
        "followers = [3]",
        "followers = [9]",
        &[],
        &["controller_override[1].followers", "9 is not a follower"],
    );
}

#[test]
fn unknown_key() {
    check_rejected(
        "k1 = 0.8",
        "k1 = 0.8\nk9 = 1.0",
        &["[controller]", "unknown field `k9`"],
    );
}

#[test]
fn missing_field() {
    check_rejected("k2 = 1.5\n", "", &["[controller]", "missing field `k2`"]);
}

#[test]
fn non_positive_mass() {
    check_rejected(
        "mass_kg = [1500.0, 2000.0]",
        "mass_kg = [-1500.0, 2000.0]",
        &["vehicles.mass_kg", "must be positive"],
    );
}

#[test]
fn non_positive_period() {
    check_rejected(
        "control_period_s = 0.001",
        "control_period_s = 0.0",
        &["run.control_period_s", "must be positive"],
    );
}

#[test]
fn nan_value() {
    check_rejected("k3 = 300.0", "k3 = nan", &["controller.k3", "finite"]);
}

#[test]
fn period_too_coarse_for_the_eso() {
    check_rejected(
        "control_period_s = 0.001",
        "control_period_s = 0.002",
        &["run.control_period_s", "too coarse for the ESO gains"],
    );
}

#[test]
fn wrong_number_of_initial_states() {
    check_rejected(
        "initial_speed_mps = [10.0, 10.0,",
        "initial_speed_mps = [10.0,",
        &["platoon.initial_speed_mps", "expected 9"],
    );
}

#[test]
fn missing_file() {
    let out = platoon(&[
        "sim",
        "sumo_scenarios/nowhere/none.toml",
        "--out",
        "/tmp/never",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", show(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("none.toml") && err.contains("cannot read"),
        "{err}"
    );
}

#[test]
fn a_command_bound_that_is_not_a_positive_number_is_named() {
    for bad in ["0.0", "-5.0", "nan", "inf"] {
        check_rejected(
            "mass_kg = [1500.0, 2000.0]",
            &format!("mass_kg = [1500.0, 2000.0]\nmax_accel_mps2 = {bad}"),
            &["vehicles.max_accel_mps2"],
        );
    }
}

#[test]
fn bad_realism_tables_name_the_table_and_key() {
    let noise = "realism/limits_noise.toml";
    let loss = "realism/v2v_loss_10.toml";
    let cases: &[(&str, &str, &str, &[&str])] = &[
        (noise, "noise_std_m = 0.1", "noise_std_m = -0.1", &["sensors.gap.noise_std_m", "must not be negative"]),
        (noise, "noise_std_mps2 = 0.026", "noise_std_mps2 = 0.026\ndropout_probability = 1.5", &["sensors.accel.dropout_probability", "[0, 1]"]),
        (noise, "quantum_mps = 0.01", "quantum_mps = 0.01\ndelay_s = 0.0015", &["sensors.speed.delay_s", "whole number of control periods"]),
        (noise, "noise_std_mps = 0.28", "noise_std_m = 0.28", &["[sensors.preceding_speed]", "unknown field `noise_std_m`"]),
        (noise, "quantum_mps = 0.01", "quantum_mps = 0.01\nsample_period_s = 0.0015", &["sensors.speed.sample_period_s", "whole number of control periods"]),
        (noise, "quantum_mps = 0.01", "quantum_mps = 0.01\nsample_period_s = 0.0", &["sensors.speed.sample_period_s", "must be positive"]),
        (noise, "noise_std_m = 0.1", "noise_std_m = 0.1\nsample_period_s = 1e6", &["sensors.gap.sample_period_s", "must not exceed the run"]),
        (noise, "[actuator]", "[estimator]\nkind = \"low_pass\"\n\n[actuator]", &["estimator.time_constant_s", "required with kind = \"low_pass\""]),
        (noise, "[actuator]", "[estimator]\nkind = \"low_pass\"\ntime_constant_s = -0.1\n\n[actuator]", &["estimator.time_constant_s", "must be positive"]),
        (noise, "[actuator]", "[estimator]\nkind = \"kalman\"\ntime_constant_s = 0.1\n\n[actuator]", &["estimator.time_constant_s", "only for kind = \"low_pass\""]),
        (noise, "[actuator]", "[estimator]\nkind = \"low_pass\"\ntime_constant_s = 0.1\nown_jerk_mps3 = 3.0\n\n[actuator]", &["estimator.own_jerk_mps3", "only for kind = \"kalman\""]),
        (noise, "[actuator]", "[estimator]\nkind = \"kalman\"\npreceding_jerk_mps3 = 0.0\n\n[actuator]", &["estimator.preceding_jerk_mps3", "must be positive"]),
        (noise, "[actuator]", "[estimator]\nkind = \"ekf\"\n\n[actuator]", &["estimator", "unknown variant `ekf`"]),
        (noise, "tyre_friction = 0.9", "tyre_friction = 0.9\nmax_traction_n = 5000.0", &["actuator.max_traction_n", "not both"]),
        (noise, "tyre_friction = 0.9", "tyre_friction = 0.9\ninput_delay_s = 0.0505", &["actuator.input_delay_s", "whole number"]),
        (noise, "tyre_friction = 0.9", "tyre_friction = 0.9\nrate_limit = 1.0", &["[actuator]", "unknown field `rate_limit`"]),
        (noise, "tyre_friction = 0.9", "tyre_friction = 0.9\ninput_delay_s = 1e6", &["actuator.input_delay_s", "must not exceed the run"]),
        (loss, "probability = 0.1", "probability = 1.1", &["radio.loss.probability", "[0, 1]"]),
        (loss, "beacon_period_s = 0.1", "beacon_period_s = 0.1005", &["radio.beacon_period_s", "whole number"]),
        (loss, "beacon_period_s = 0.1", "beacon_period_s = 0.1\nbeacon_rate_hz = 10.0", &["[radio]", "unknown field `beacon_rate_hz`"]),
        (loss, "v2v_timeout_s = 0.25", "v2v_timeout_s = 0.0", &["controller.v2v_timeout_s", "must be positive"]),
        (loss, "beacon_period_s = 0.1", "beacon_period_s = 0.1\ndelay = { model = \"uniform\", min_s = 0.05, max_s = 0.01 }", &["radio.delay.max_s"]),
        (loss, "[radio]", "[[faults]]\nfollower = 9\ncrash_s = 1.0\nfallback = \"coast\"\n\n[radio]", &["faults[1].follower", "1..=8"]),
        (loss, "[radio]", "[[faults]]\nfollower = 2\ncrash_s = 1.0\nfallback = \"brake\"\n\n[radio]", &["faults[1].brake_decel_mps2", "required"]),
        (loss, "[radio]", "[[faults]]\nfollower = 2\ncrash_s = 2.0\nrestart_s = 1.0\nfallback = \"coast\"\n\n[radio]", &["faults[1].restart_s", "after crash_s"]),
        (loss, "[radio]", "[[faults]]\nfollower = 2\ncrash_s = 1.0\nfallback = \"reboot\"\n\n[radio]", &["[[faults]]", "unknown variant `reboot`"]),
    ];
    for (base, from, to, expect) in cases {
        check_rejected_in(base, from, to, &[], expect);
    }
}

#[test]
fn realism_tables_are_refused_with_sumos_own_model() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenario("comparison/paper.toml")).unwrap();
    let file = dir.path().join("bad.toml");
    std::fs::write(&file, text + "\n[radio]\nbeacon_period_s = 0.1\n").unwrap();
    let out_dir = dir.path().join("out");
    let out = platoon(&[
        "sim",
        file.to_str().unwrap(),
        "--law",
        "sumo_cc",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    common::expect_bad_input(&out, &["bad.toml", "radio", "sumo_cc"]);
    assert!(!out_dir.exists());
}

/// Runs `platoon sim` on the HWFET scenario with its recording replaced by `csv` (and `from`
/// replaced by `to` in the scenario), and expects exit 2 naming `expect`, with nothing written.
fn check_recording_rejected(csv: &str, from: &str, to: &str, expect: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenario("drive_cycles/hwfet.toml")).unwrap();
    assert!(text.contains(from), "fixture lacks {from:?}");
    let text = text
        .replacen("file = \"hwfet.csv\"", "file = \"drive.csv\"", 1)
        .replacen(from, to, 1);
    let file = dir.path().join("drive.toml");
    std::fs::write(&file, text).unwrap();
    std::fs::write(dir.path().join("drive.csv"), csv).unwrap();
    let out_dir = dir.path().join("out");
    let out = platoon(&[
        "sim",
        file.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    common::expect_bad_input(&out, expect);
    assert!(!out_dir.exists(), "output written despite bad input");
}

/// The HWFET's rows, with `edit` applied to the data row `row` (from 1).
fn hwfet_with(row: usize, edit: &str) -> String {
    let text = std::fs::read_to_string(scenario("drive_cycles/hwfet.csv")).unwrap();
    let mut k = 0;
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let data = l.as_bytes()[0].is_ascii_digit();
            k += usize::from(data);
            if data && k == row {
                edit.to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn a_recording_whose_time_does_not_increase_names_its_row() {
    // Data row 11 is t = 10 s, on line 12 (the header is line 1).
    check_recording_rejected(
        &hwfet_with(11, "9,21.8"),
        "",
        "",
        &["drive.csv", "row 11 (line 12), time_s", "does not increase"],
    );
}

#[test]
fn a_gap_in_a_recording_names_its_row() {
    let csv = "time_s,speed_mps\n0,10\n1,10\n2,10\n3,10\n14,10\n15,10\n";
    check_recording_rejected(
        csv,
        "start_s = 42.0",
        "start_s = 0.0",
        &[
            "drive.csv",
            "row 5 (line 6), time_s",
            "a gap: 11 s",
            "10 times the median step (10 s)",
        ],
    );
}

#[test]
fn a_negative_speed_names_its_row_and_column() {
    check_recording_rejected(
        &hwfet_with(101, "100,-48.5"),
        "",
        "",
        &[
            "drive.csv",
            "row 101 (line 102), speed_mph",
            "negative speed -48.5",
        ],
    );
}

#[test]
fn a_value_that_is_not_a_number_names_its_row_and_column() {
    check_recording_rejected(
        &hwfet_with(51, "50,fast"),
        "",
        "",
        &[
            "drive.csv",
            "row 51 (line 52), speed_mph",
            "`fast` is not a finite number",
        ],
    );
    check_recording_rejected(
        &hwfet_with(51, "50,NaN"),
        "",
        "",
        &["drive.csv", "row 51 (line 52), speed_mph", "`NaN`"],
    );
}

#[test]
fn a_recording_without_its_columns_names_the_header() {
    for csv in [
        "",
        "time_s,speed\n0,1\n1,2\n",
        "t,speed_mps\n0,1\n1,2\n",
        "time_s,speed_mps,speed_mph\n0,1,2\n1,2,4\n",
    ] {
        check_recording_rejected(
            csv,
            "",
            "",
            &[
                "drive.csv",
                "header",
                "time_s and one of speed_mps, speed_kmh, speed_mph, accel_mps2",
            ],
        );
    }
}

#[test]
fn a_row_with_a_missing_field_names_its_row() {
    check_recording_rejected(&hwfet_with(3, "2"), "", "", &["drive.csv", "row 3"]);
}

#[test]
fn a_recording_of_one_row_is_refused() {
    check_recording_rejected(
        "time_s,speed_mps\n0,16.54048\n",
        "",
        "",
        &["drive.csv", "rows", "at least two data rows; found 1"],
    );
}

#[test]
fn a_run_longer_than_its_recording_names_run_duration() {
    check_recording_rejected(
        &hwfet_with(0, ""),
        "duration_s = 723.0",
        "duration_s = 724.0",
        &["drive.toml", "run.duration_s", "past its last row at 765 s"],
    );
}

#[test]
fn a_leader_initial_speed_off_the_recording_names_the_key_and_the_recorded_speed() {
    check_recording_rejected(
        &hwfet_with(0, ""),
        "initial_speed_mps = [16.54048,",
        "initial_speed_mps = [16.0,",
        &["drive.toml", "platoon.initial_speed_mps[0]", "16.5405 m/s"],
    );
}

#[test]
fn an_acceleration_recording_whose_speed_goes_negative_names_the_row() {
    // From 16.54048 m/s at 42 s, -2 m/s^2 from 44 s on: below zero at t = 52 s (row 53).
    let mut csv = String::from("time_s,accel_mps2\n");
    for t in 0..=800 {
        csv += &format!("{t},{}\n", if t < 44 { 0.0 } else { -2.0 });
    }
    check_recording_rejected(
        &csv,
        "",
        "",
        &["drive.csv", "row 53 (line 54), accel_mps2", "falls to"],
    );
}

#[test]
fn a_bad_road_load_names_its_key() {
    let car = "real_car/variants/road_load_050ms.toml";
    let grade = "grade_percent = [-4.0, 4.0]";
    let wind = "head_wind_mps = [-10.0, 10.0]";
    let cases: &[(&str, &str, &[&str])] = &[
        (
            grade,
            "grade_percent = [4.0, -4.0]",
            &["vehicles.road_load.grade_percent", "lower bound 4 exceeds"],
        ),
        (
            grade,
            "grade_percent = [-4.0, 45.0]",
            &[
                "vehicles.road_load.grade_percent",
                "45",
                "steeper than any public road",
            ],
        ),
        (
            wind,
            "head_wind_mps = [-10.0, nan]",
            &["vehicles.road_load.head_wind_mps", "finite"],
        ),
        (
            wind,
            "head_wind_mps = [-50.0, 10.0]",
            &["vehicles.road_load.head_wind_mps", "hurricane"],
        ),
        (wind, "gust_mps = [0.0, 1.0]", &["unknown field `gust_mps`"]),
    ];
    for (from, to, expect) in cases {
        check_rejected_in(car, from, to, &[], expect);
    }
}

#[test]
fn bad_actuator_aware_options_name_the_key() {
    let car = "real_car/variants/road_load_050ms.toml";
    let own = "max_traction_accel_mps2 = 4.0\nmax_braking_accel_mps2 = 8.0\ninput_delay_s = 0.05";
    let cases: &[(&str, &str, &[&str])] = &[
        (
            own,
            "max_traction_n = 6000.0\ninput_delay_s = 0.05",
            &["controller.actuator.max_braking_n", "both"],
        ),
        (
            own,
            "max_traction_n = -1.0\nmax_braking_n = 12000.0\ninput_delay_s = 0.05",
            &["controller.actuator.max_traction_n", "must be positive"],
        ),
        (
            own,
            "max_traction_n = 6000.0\nmax_braking_n = 12000.0\ninput_delay_s = 0.0505",
            &[
                "controller.actuator.input_delay_s",
                "whole number of control periods",
            ],
        ),
        (
            own,
            "max_traction_n = 6000.0\nmax_braking_n = 12000.0\ninput_delay_s = -0.05",
            &["controller.actuator.input_delay_s", "negative"],
        ),
        (
            own,
            "max_traction_n = 6000.0\nmax_braking_n = 12000.0\npredictor = true",
            &["controller.actuator.predictor", "input_delay_s is 0"],
        ),
        (
            own,
            "max_traction_n = 6000.0\nmax_braking_n = 12000.0\ninput_delay_s = 0.05\nsmith = true",
            &["unknown field `smith`"],
        ),
        (
            "discretisation = \"zero_order_hold\"\n\n[controller.actuator]",
            "discretisation = \"tustin\"\n\n[controller.actuator]",
            &[
                "unknown variant `tustin`",
                "forward_euler",
                "zero_order_hold",
            ],
        ),
        (
            own,
            "max_traction_accel_mps2 = 4.0\ninput_delay_s = 0.05",
            &["controller.actuator.max_braking_accel_mps2", "missing"],
        ),
        (
            own,
            "max_traction_accel_mps2 = 4.0\nmax_braking_accel_mps2 = 0.0\ninput_delay_s = 0.05",
            &["controller.actuator.max_braking_accel_mps2", "must be positive"],
        ),
        (
            own,
            "max_traction_accel_mps2 = 4.0\nmax_braking_accel_mps2 = 8.0\nmax_braking_n = 12000.0\ninput_delay_s = 0.05",
            &["controller.actuator.max_traction_accel_mps2", "not both"],
        ),
        (
            "actuator = { max_traction_accel_mps2 = 4.0, max_braking_accel_mps2 = 8.0, input_delay_s = 0.05 }",
            "actuator = { max_braking_n = 12000.0, input_delay_s = 0.05 }",
            &[
                "comparison.laws.et_eso_dsc_aware.actuator.max_traction_n",
                "both",
            ],
        ),
    ];
    for (from, to, expect) in cases {
        check_rejected_in(car, from, to, &[], expect);
    }
}

#[test]
fn a_coarse_period_for_euler_is_accepted_with_exact_updates() {
    // l T = 2.4 > 2: refused under forward Euler, naming the way out; run with zero_order_hold.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenario("paper_straight/eps_0_1.toml")).unwrap();
    let coarse = text.replacen("control_period_s = 0.001", "control_period_s = 0.002", 1);
    let euler = dir.path().join("euler.toml");
    std::fs::write(&euler, &coarse).unwrap();
    let out = platoon(&[
        "sim",
        euler.to_str().unwrap(),
        "--out",
        dir.path().join("e").to_str().unwrap(),
    ]);
    common::expect_bad_input(
        &out,
        &["euler.toml", "run.control_period_s", "zero_order_hold"],
    );
    let exact = dir.path().join("exact.toml");
    let law = "trigger_threshold_n = 50.0   # M\ndiscretisation = \"zero_order_hold\"";
    let with_zoh = coarse.replacen("trigger_threshold_n = 50.0   # M", law, 1);
    assert_ne!(with_zoh, coarse, "fixture lacks the trigger threshold line");
    std::fs::write(&exact, with_zoh).unwrap();
    let out = platoon(&[
        "sim",
        exact.to_str().unwrap(),
        "--out",
        dir.path().join("z").to_str().unwrap(),
        "--no-plots",
        "--no-check",
        "--quiet",
    ]);
    assert!(
        out.status.code() == Some(0) || out.status.code() == Some(1),
        "{}",
        show(&out)
    );
    assert!(
        common::summary(&dir.path().join("z")).completed,
        "{}",
        show(&out)
    );
}

/// Runs `platoon sim` on the eps = 0.1 scenario with `--out out`: exit 2, naming --out and `reason`.
fn check_out_refused(out: &std::path::Path, reason: &str) {
    let s = scenario("paper_straight/eps_0_1.toml");
    let o = platoon(&[
        "sim",
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", show(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--out") && err.contains(reason),
        "the message does not name --out and {reason:?}: {err}"
    );
    assert!(o.stdout.is_empty(), "the run started: {}", show(&o));
}

#[test]
fn an_existing_file_as_out_is_refused_and_left_alone() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("taken");
    std::fs::write(&file, "mine").unwrap();
    check_out_refused(&file, "is an existing file");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
    let entries = std::fs::read_dir(dir.path()).unwrap().count();
    assert_eq!(entries, 1, "something was written next to the file");
}

#[test]
fn an_out_in_a_directory_we_may_not_write_is_refused() {
    use std::os::unix::fs::PermissionsExt;
    if unsafe { libc::geteuid() } == 0 {
        eprintln!("skipped: running as root, which may write into a mode 0555 directory");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let locked = dir.path().join("locked");
    std::fs::create_dir(&locked).unwrap();
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o555)).unwrap();
    check_out_refused(&locked, "permission denied");
    check_out_refused(&locked.join("run"), "permission denied");
    let entries = std::fs::read_dir(&locked).unwrap().count();
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o755)).unwrap();
    assert_eq!(
        entries, 0,
        "something was written into the locked directory"
    );
}

#[test]
fn an_out_on_a_pseudo_filesystem_is_refused() {
    check_out_refused(
        std::path::Path::new("/proc/self/platoon-out"),
        "on a pseudo-filesystem (proc)",
    );
}

#[test]
fn a_missing_out_below_a_file_is_refused_without_creating_anything() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("f"), "").unwrap();
    check_out_refused(
        &dir.path().join("f/a/b"),
        "is an existing file, not a directory",
    );
}

#[test]
fn every_command_with_an_out_refuses_an_existing_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("taken");
    std::fs::write(&file, "mine").unwrap();
    let (f, s) = (
        file.to_str().unwrap(),
        scenario("paper_straight/eps_0_1.toml"),
    );
    let s = s.to_str().unwrap();
    let compare = scenario("comparison/paper.toml").display().to_string();
    let cases: &[&[&str]] = &[
        &["run", s, "--out", f],
        &["bridge", s, "--out", f],
        &["compare", &compare, "--laws", "acc", "--out", f],
        &["sweep", s, "--seeds", "1,2", "--out", f],
        &["design", s, "--tune", "--out", f],
        &["sweep", "merge", s, "--out", f],
    ];
    for args in cases {
        let o = platoon(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", show(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("--out") && err.contains("is an existing file"),
            "{args:?}: {err}"
        );
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
    // envelope record --out is a file: a directory there is refused.
    let runs = dir.path().to_str().unwrap();
    let o = platoon(&["envelope", "record", runs, "--out", runs]);
    assert_eq!(o.status.code(), Some(2), "{}", show(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--out") && err.contains("is an existing directory, not a file"),
        "{err}"
    );
}

#[test]
fn bandwidths_beside_a_gain_name_the_law_and_the_gain() {
    check_rejected(
        "[controller]\n",
        "[controller]\nbandwidths = { observer_rad_per_s = 1200.0, surface_rad_per_s = 1.0 }\n",
        &["controller.bandwidths", "controller.k1", "not both"],
    );
}

#[test]
fn a_bad_bandwidth_names_its_key() {
    check_rejected(
        "k1 = 0.8\nk2 = 1.5\nk3 = 300.0\nkappa1 = 0.05\nkappa2 = 0.01\nl = 1200.0\n",
        "bandwidths = { observer_rad_per_s = 0.0, surface_rad_per_s = 1.0 }\n",
        &["controller.bandwidths.observer_rad_per_s", "positive"],
    );
}

#[test]
fn a_law_by_bandwidths_runs_as_its_gains() {
    // The same law by bandwidths and by the gains they give: the same trace, byte for byte.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenario("paper_straight/eps_0_1.toml")).unwrap();
    let gains = "k1 = 0.8\nk2 = 1.5\nk3 = 300.0\nkappa1 = 0.05\nkappa2 = 0.01\nl = 1200.0\n";
    let by_bw = "bandwidths = { observer_rad_per_s = 1200.0, surface_rad_per_s = 2.0, filter_rad_per_s = 40.0 }\n";
    let by_gains = "k1 = 2.0\nk2 = 2.0\nk3 = 2.0\nkappa1 = 0.025\nkappa2 = 0.025\nl = 1200.0\n";
    let mut traces = Vec::new();
    for (name, law) in [("bw", by_bw), ("gains", by_gains)] {
        let file = dir.path().join(format!("{name}.toml"));
        let varied = text.replacen(gains, law, 1);
        std::fs::write(&file, varied).unwrap();
        let out_dir = dir.path().join(name);
        let out = platoon(&[
            "sim",
            file.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", show(&out));
        let trace = walk_trace(&out_dir);
        traces.push(std::fs::read(trace).unwrap());
    }
    assert!(traces[0] == traces[1], "the traces differ");
}

/// The trace.csv under `dir`.
fn walk_trace(dir: &std::path::Path) -> std::path::PathBuf {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            let t = p.join("trace.csv");
            if t.exists() {
                return t;
            }
        } else if p.ends_with("trace.csv") {
            return p;
        }
    }
    panic!("no trace.csv under {}", dir.display());
}
