//! Platoons that change: the force at a switch of the vehicle ahead, for every law; bad
//! `[[manoeuvres]]` input; and the manoeuvre scenarios in SUMO with traffic, over every transport.

use platoon::core::ramp::Motion;
use platoon::core::{Link, Measurement, Missing, V2v};
use platoon::scenario::Scenario;

use crate::common::scenario;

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
    let h = dt / f64::from(s.plant_substeps);
    let spacing = onboard_spacing(&s);
    let mut state = platoon::core::plant::State::new(0.0, 25.0, 0.0);
    let mut ahead_x = spacing.desired_gap_m(25.0) + s.vehicle_length_m;
    let mut forces = Vec::new();
    for k in 0..STEPS {
        let t = k as f64 * dt;
        let cut_in = k >= SWITCH_STEP && ahead != Ahead::NoCutIn;
        let sway = 0.5 * (0.7 * t).sin();
        let ahead_v = if cut_in { 22.0 } else { 25.0 + sway };
        let (x, v, a) = (state[0], state[1], state[2]);
        let gap = ahead_x - s.vehicle_length_m - x - if cut_in { 9.0 } else { 0.0 };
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
        state = plant.integrate(&state, c.force_n, t, h, s.plant_substeps);
        // Once cut in, `ahead_x` goes on as the old predecessor; the car is 9 m behind it.
        ahead_x += if cut_in { 22.0 } else { ahead_v } * dt;
    }
    forces
}

const SWITCH_STEP: u64 = 3000;
const STEPS: u64 = 3500;

fn onboard_spacing(s: &Scenario) -> platoon::core::SpacingPolicy {
    use platoon::core::Controller;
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
        // The same jump, not told: the check above would catch a bump.
        assert!(
            unshaped > 10.0 * own,
            "{law}: without the link the jump moved the force only {unshaped} N"
        );
        assert!(
            after < 0.01 * unshaped,
            "{law}: a step of {after} N in the 0.5 s after the switch"
        );
    }
}
