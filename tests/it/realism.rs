//! Realism through the real binary on the pure backend: the radio leaves V2V-free laws bit for
//! bit alone, faults fall back and restart, actuators saturate and delay, sensors drop samples,
//! degraded CACC leaves and rejoins CACC. Every figure is read back from trace.csv and summary.json.

use crate::common;

use std::path::{Path, PathBuf};

use common::{platoon, scenario, show, summary};
use platoon::core::{CommandStatus, Mode};
use platoon::record::TraceRow;

/// A copy of `base` in `dir` without its [sumo] table, edited by `edit`.
fn variant(dir: &Path, base: &str, name: &str, edit: impl FnOnce(&mut toml::Table)) -> PathBuf {
    let text = std::fs::read_to_string(scenario(base)).unwrap();
    let mut t: toml::Table = toml::from_str(&text).unwrap();
    t.remove("sumo");
    t.insert("name".into(), name.into());
    edit(&mut t);
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, toml::to_string(&t).unwrap()).unwrap();
    path
}

/// Parses a TOML fragment into `t`'s top level, replacing tables of the same name.
fn set(t: &mut toml::Table, fragment: &str) {
    let extra: toml::Table = toml::from_str(fragment).unwrap();
    t.extend(extra);
}

fn sim(path: &Path, out: &Path) {
    let o = platoon(&[
        "sim",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
        "--quiet",
        "--no-check",
    ]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", show(&o));
}

fn rows(dir: &Path) -> Vec<TraceRow> {
    let mut r = csv::Reader::from_path(dir.join("trace.csv")).unwrap();
    r.deserialize().map(|row| row.unwrap()).collect()
}

/// The physics and the control of a row: everything but the radio's own column.
fn dynamics(r: &TraceRow) -> String {
    format!(
        "{:?}",
        TraceRow {
            v2v_age_s: None,
            ..r.clone()
        }
    )
}

#[test]
fn a_law_without_v2v_is_bit_identical_with_and_without_radio_loss() {
    let tmp = tempfile::tempdir().unwrap();
    // The paper's law on followers 1-4, degraded CACC behind them; noisy accelerometers on all.
    let mixed = |loss: &str| {
        let name = format!("mixed_{}", loss.len());
        let eso = std::fs::read_to_string(scenario("realism/v2v_loss_0.toml")).unwrap();
        let eso: toml::Table = toml::from_str(&eso).unwrap();
        let eso_law = eso["comparison"]["laws"]["et_eso_dsc"].clone();
        let dcacc = eso["controller"].clone();
        variant(tmp.path(), "realism/v2v_loss_0.toml", &name, move |t| {
            t.insert("controller".into(), eso_law);
            let mut o = toml::Table::new();
            o.insert(
                "followers".into(),
                toml::Value::try_from(vec![5, 6, 7, 8]).unwrap(),
            );
            o.insert("law".into(), dcacc);
            t.insert(
                "controller_override".into(),
                toml::Value::Array(vec![o.into()]),
            );
            t.remove("comparison");
            set(t, "[sensors.accel]\nnoise_std_mps2 = 0.03\n");
            set(t, &format!("[radio]\nbeacon_period_s = 0.1\n{loss}"));
        })
    };
    let ideal = mixed("");
    let lossy = mixed(
        "loss = { model = \"bernoulli\", probability = 0.5 }\ndelay = { model = \"uniform\", min_s = 0.0, max_s = 0.2 }\n",
    );
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    sim(&ideal, &a);
    sim(&lossy, &b);
    let (ra, rb) = (rows(&a), rows(&b));
    assert_eq!(ra.len(), rb.len());
    let mut differing_behind = 0;
    for (x, y) in ra.iter().zip(&rb) {
        if x.vehicle <= 4 {
            assert_eq!(
                dynamics(x),
                dynamics(y),
                "step {} vehicle {} changed with radio loss",
                x.step,
                x.vehicle
            );
            assert_eq!((x.v2v_age_s, y.v2v_age_s), (None, None));
        } else if dynamics(x) != dynamics(y) {
            differing_behind += 1;
        }
    }
    assert!(
        differing_behind > 1000,
        "the loss must reach the V2V followers: {differing_behind} rows differ"
    );
    let (sa, sb) = (summary(&a), summary(&b));
    let (ra, rb) = (sa.realism.clone().unwrap(), sb.realism.clone().unwrap());
    assert_eq!((ra.v2v_lost, ra.v2v_late), (0, 0));
    assert!(
        rb.v2v_lost as f64 > 0.4 * rb.v2v_beacons as f64 && rb.v2v_late > 0,
        "{rb:?}"
    );
    assert_eq!(ra.v2v_beacons, rb.v2v_beacons);
    let paper = |s: &platoon::record::Summary| s.followers[..4].to_vec();
    assert_eq!(
        format!(
            "{:?}",
            paper(&sa)
                .iter()
                .map(|f| (f.max_abs_error_m, f.triggers))
                .collect::<Vec<_>>()
        ),
        format!(
            "{:?}",
            paper(&sb)
                .iter()
                .map(|f| (f.max_abs_error_m, f.triggers))
                .collect::<Vec<_>>()
        )
    );
}

#[test]
fn a_crashed_controller_falls_back_and_restarts_with_its_state_reset() {
    let tmp = tempfile::tempdir().unwrap();
    let path = variant(tmp.path(), "paper_straight/eps_0_1.toml", "faults", |t| {
        set(
            t,
            "[[faults]]\nfollower = 3\ncrash_s = 5.0\nrestart_s = 8.0\nfallback = \"brake\"\nbrake_decel_mps2 = 2.0\n\n\
             [[faults]]\nfollower = 6\ncrash_s = 10.0\nfallback = \"hold_force\"\n",
        );
    });
    let out = tmp.path().join("out");
    sim(&path, &out);
    let rows = rows(&out);
    let of = |v: u32| rows.iter().filter(move |r| r.vehicle == v);
    for r in of(3) {
        let down = (5.0 - 1e-9..8.0 - 1e-9).contains(&r.time_s);
        let status = r.command_status.unwrap();
        assert_eq!(
            status == CommandStatus::ControllerDown,
            down,
            "step {}",
            r.step
        );
        assert_eq!(r.mode == Some(Mode::FallbackBrake), down, "step {}", r.step);
        if down {
            // -2 m/s^2 through the nominal vehicle: a braking force.
            assert!(r.force_n.unwrap() < -2000.0, "{r:?}");
        }
    }
    // Restarted with its state reset: a fresh observer triggers on its first step.
    let restart = of(3).find(|r| r.time_s >= 8.0 - 1e-9).unwrap();
    assert_eq!(restart.triggered, Some(true));
    assert_eq!(restart.command_status, Some(CommandStatus::Ok));
    let held: Vec<f64> = of(6)
        .filter(|r| r.time_s >= 10.0 - 1e-9)
        .map(|r| r.force_n.unwrap())
        .collect();
    assert!(held.len() > 4000 && held.iter().all(|f| *f == held[0]));
    let s = summary(&out);
    let r = s.realism.unwrap();
    assert!((r.controller_down_s - (3.0 + 5.001)).abs() < 1e-9, "{r:?}");
    assert_eq!(s.followers[2].realism.controller_down, 3000);
    assert_eq!(s.followers[2].commands_by_status["controller_down"], 3000);
}

#[test]
fn saturation_and_input_delay_are_in_the_trace_and_the_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let path = variant(
        tmp.path(),
        "realism/limits_delay_50ms.toml",
        "delayed",
        |t| {
            t["run"]["duration_s"] = 1.0.into();
            t["objectives"]["settle_window_s"] = toml::Value::try_from([0.0, 1.0]).unwrap();
            t["objectives"]["windows_s"] = toml::Value::Array(vec![]);
        },
    );
    sim(&path, &out);
    let rows = rows(&out);
    let mut saturated = 0;
    for v in 1..=8 {
        let f: Vec<&TraceRow> = rows.iter().filter(|r| r.vehicle == v).collect();
        for (k, r) in f.iter().enumerate() {
            let applied = r.applied_force_n.unwrap();
            // Masses are in [1500, 2000] kg: 4 m/s^2 traction, 8 m/s^2 braking at most.
            assert!((-16_000.0..=8_000.0).contains(&applied), "{r:?}");
            if k < 50 {
                assert_eq!(
                    applied, 0.0,
                    "nothing acts before the first command arrives"
                );
            } else if r.saturated == Some(false) {
                assert_eq!(
                    applied,
                    f[k - 50].force_n.unwrap(),
                    "the step-{} command, 50 ms on",
                    k - 50
                );
            }
            saturated += u64::from(r.saturated == Some(true));
        }
    }
    assert!(saturated > 1000);
    assert_eq!(summary(&out).realism.unwrap().saturated_steps, saturated);
}

#[test]
fn sensor_dropouts_are_told_to_the_controller_and_counted() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let path = variant(tmp.path(), "paper_straight/eps_0_1.toml", "dropouts", |t| {
        set(t, "[sensors.gap]\ndropout_probability = 0.3\n");
    });
    sim(&path, &out);
    let rows = rows(&out);
    let followers: Vec<&TraceRow> = rows.iter().filter(|r| r.vehicle > 0).collect();
    let missing_gap = followers
        .iter()
        .filter(|r| r.received_gap_m.is_none())
        .count();
    let share = missing_gap as f64 / followers.len() as f64;
    assert!((0.29..0.31).contains(&share), "gap dropouts {share}");
    for r in &followers {
        if let Some(g) = r.received_gap_m {
            assert_eq!(g, r.gap_m.unwrap(), "an exact gap sensor reads the truth");
        }
        assert_eq!(
            r.command_status,
            Some(CommandStatus::Ok),
            "the law holds the last gap"
        );
    }
    let s = summary(&out);
    assert_eq!(
        s.realism.unwrap().missing_sensor_samples,
        missing_gap as u64
    );
    assert!(
        s.eps_held_on_settle_window,
        "the paper's law rides out 30 % gap dropouts"
    );
}

#[test]
fn a_delayed_sensor_gives_no_sample_until_it_fills_and_the_law_holds() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let path = variant(
        tmp.path(),
        "realism/v2v_loss_0.toml",
        "delayed_accel",
        |t| {
            set(t, "[sensors.accel]\ndelay_s = 0.003\n");
        },
    );
    sim(&path, &out);
    for r in rows(&out).iter().filter(|r| r.vehicle > 0) {
        let empty = r.step < 3;
        assert_eq!(r.received_accel_mps2.is_none(), empty, "{r:?}");
        if empty {
            assert_eq!(r.command_status, Some(CommandStatus::HeldMissingSample));
        } else if r.step >= 3 {
            // Three periods late: step k reads the accelerometer of step k - 3.
            assert!(r.received_accel_mps2.unwrap().is_finite());
        }
    }
    assert_eq!(summary(&out).realism.unwrap().missing_sensor_samples, 8 * 3);
}

#[test]
fn degraded_cacc_leaves_cacc_in_a_blackout_and_returns_after_it() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let path = variant(
        tmp.path(),
        "realism/v2v_blackout_2s.toml",
        "blackout",
        |_| {},
    );
    sim(&path, &out);
    let rows = rows(&out);
    for r in rows.iter().filter(|r| r.vehicle > 0 && r.time_s > 1.0) {
        // Blackout [7.5, 9.5) s; a beacon is stale after 0.25 s, and the next one after the
        // blackout is sent at 9.5 s and held from the next step.
        let t = r.time_s;
        let expect = if (7.4 + 0.25 + 0.002..9.5).contains(&t) {
            Some(Mode::Degraded)
        } else if !(7.5..=9.502).contains(&t) {
            Some(Mode::Cacc)
        } else {
            r.mode
        };
        assert_eq!(r.mode, expect, "vehicle {} at {t} s", r.vehicle);
        let age = r.v2v_age_s.unwrap();
        assert!(
            age <= 0.1 + 1e-9 || (7.5..9.6).contains(&t),
            "age {age} at {t} s"
        );
    }
    let s = summary(&out);
    assert!(s.collisions.is_empty());
    assert_eq!(s.realism.unwrap().v2v_lost, 8 * 20);
}
