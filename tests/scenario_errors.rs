//! Bad scenario input: exit code 2, a message naming the file, the key and the reason, nothing written.

mod common;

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
