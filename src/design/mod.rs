//! `platoon design`: the paper's sufficient conditions (Lemma 1; Theorem 1, C1-C3) and the
//! sampled-data loop's spectral radius, evaluated for a scenario's gains, parameter box,
//! disturbance bounds and operating range.
//!
//! Pure: no I/O, no clock. Paper symbols (e1bar, c_1, alpha_3, xi, ...) appear here as in
//! src/core, with the equation labels of shared/paper/et-eso-platoon.tex. Where the paper has a
//! typo or leaves a choice open, the reading used is stated next to the formula and in
//! [`Report::readings`].

pub mod bounds;
pub mod corners;
pub mod discrete;
pub mod lemma;
pub mod response;
pub mod theorem;
pub mod tune;

use serde::Serialize;

use crate::core::dsc::DscGains;
use crate::core::eso::EsoGains;
use crate::core::et_eso_dsc::ActuatorModel;
use crate::core::plant::State;
use crate::core::AnyController;
use crate::core::LawName;
use crate::error::InputError;
use crate::scenario::{LeaderSpec, Scenario};

pub use bounds::{Bounds, ParameterBox};

/// One condition: the quantity, what it must satisfy, by how much it does, and the verdict.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Condition {
    /// e.g. "Lemma 1: M bound", "C2: k3".
    pub name: String,
    /// The quantity the condition is about (a gain, or a bound computed from the gains).
    pub value: f64,
    /// What it must satisfy, in words and numbers.
    pub requires: String,
    /// Distance to the limit in the quantity's unit; positive when the condition holds.
    pub margin: f64,
    pub holds: bool,
    /// The follower shown (1-based): the worst one when the condition is per follower.
    pub follower: Option<usize>,
    /// The margin per follower, in follower order, when the condition is per follower.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub per_follower_margin: Vec<f64>,
    /// Where the numbers come from, and any reading of the paper it depends on.
    pub note: String,
}

impl Condition {
    /// The per-follower condition of the follower with the smallest `score` (a normalised margin:
    /// negative fails), carrying every follower's margin.
    fn worst_of(per: Vec<(Condition, f64)>) -> Condition {
        let margins: Vec<f64> = per.iter().map(|(c, _)| c.margin).collect();
        let worst = per
            .into_iter()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(c, _)| c)
            .expect("at least one follower");
        Condition {
            per_follower_margin: if margins.len() > 1 { margins } else { vec![] },
            ..worst
        }
    }
}

/// One follower's design data: its gains and its initial state and its predecessor's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowerCase {
    /// 1-based index i.
    pub index: usize,
    pub eso: EsoGains,
    pub dsc: DscGains,
    /// What the law knows of its car's actuator (`[controller.actuator]`).
    pub actuator: ActuatorModel,
    /// (p_i(0), v_i(0), a_i(0)).
    pub initial: State,
    /// (p_{i-1}(0), v_{i-1}(0), a_{i-1}(0)).
    pub preceding_initial: State,
    /// e_i(0) = p_{i-1}(0) - p_i(0) - r_i (eq. be_i), m.
    pub e0: f64,
    /// u_i(0), the law's first force, N (eq. u_i with q_hat(0) = l a_i(0), s(0) = 0).
    pub u0: f64,
    /// q_hat_i(0) = l a_i(0) (eq. ESO with s(0) = 0).
    pub q_hat0: f64,
}

/// The leader's operating range (Assumption A1), from `[leader]` and its initial state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LeaderRange {
    /// v0bar >= sup |v_0(t)|: |v_0(0)| plus the speed every manoeuvre adds, A D/2, m/s.
    pub v0_bar: f64,
    /// u0bar = sup |u_0(t)|, u_0 = a_des + tau_0 a_des' sampled at T over the run, m/s^2.
    pub u0_bar: f64,
    /// a0bar = max{|a_0(0)|, u0bar}, m/s^2.
    pub a0_bar: f64,
}

/// Everything the conditions need, taken from a validated scenario.
#[derive(Clone, Debug)]
pub struct DesignInput {
    pub followers: Vec<FollowerCase>,
    pub params: ParameterBox,
    pub leader: LeaderRange,
    /// delta, safe spacing error, m (`objectives.delta_m`).
    pub delta: f64,
    /// eps, control precision, m (`objectives.eps_m`).
    pub eps: f64,
    /// min_i r_i, m.
    pub min_spacing: f64,
    /// T, s.
    pub control_period_s: f64,
    /// RK4 step of the plant, s.
    pub plant_step_s: f64,
    /// The plant's input delay (`[actuator] input_delay_s`), control periods.
    pub plant_delay_periods: usize,
    /// The speed the discrete loop is linearised at: the leader's v_0(0), m/s.
    pub cruise_speed_mps: f64,
    /// `[sensors.<channel>] noise_std_*` of (gap, preceding speed, speed, accel), white per sample.
    pub noise_std: [f64; 4],
    /// The first-order low-pass the noise amplification is also reported through, s.
    pub low_pass_time_constant_s: f64,
}

/// `low_pass_time_constant_s` unless the command line says otherwise, s.
pub const DEFAULT_LOW_PASS_S: f64 = 0.05;

impl DesignInput {
    /// The design data of a scenario whose every follower runs `et_eso_dsc` behind a virtual leader.
    pub fn from_scenario(s: &Scenario) -> Result<Self, InputError> {
        let pulses = match &s.leader {
            LeaderSpec::Virtual {
                inertial_delay_s,
                pulses,
            } => (*inertial_delay_s, pulses.clone()),
            LeaderSpec::Sumo { .. } | LeaderSpec::Recorded { .. } => return Err(InputError::new(
                &s.path,
                "leader.kind",
                "design needs a virtual leader: Assumption A1 bounds the leader's u_0 and v_0, \
                     which only the virtual leader's manoeuvres give",
            )),
        };
        let followers = crate::assemble::controllers(s)
            .into_iter()
            .enumerate()
            .map(|(k, c)| follower_case(s, k, c))
            .collect::<Result<Vec<_>, _>>()?;
        let v = &s.vehicles.bounds;
        let o = &s.sections.objectives;
        Ok(Self {
            followers,
            params: ParameterBox {
                mass_kg: v.mass_kg,
                air_drag_kg_per_m: v.air_drag_kg_per_m,
                rolling_resistance: v.rolling_resistance,
                inertial_delay_s: v.inertial_delay_s,
                disturbance: v.disturbance.clone(),
            },
            leader: leader_range(
                s.leader_initial,
                pulses.0,
                &pulses.1,
                s.run.duration_s,
                s.control_period_s,
            ),
            delta: o.delta_m,
            eps: o.eps_m,
            min_spacing: s
                .followers
                .iter()
                .map(|f| f.spacing_m)
                .fold(f64::INFINITY, f64::min),
            control_period_s: s.control_period_s,
            plant_step_s: s.run.plant_step_s,
            plant_delay_periods: s.realism.actuator.as_ref().map_or(0, |a| a.delay_steps),
            cruise_speed_mps: s.leader_initial[1],
            noise_std: {
                let n = &s.realism.sensors;
                [n.gap, n.preceding_speed, n.speed, n.accel].map(|c| c.noise_std)
            },
            low_pass_time_constant_s: DEFAULT_LOW_PASS_S,
        })
    }
}

/// Follower `k`'s (from 0) design case: its law's gains and its first sample, from its
/// controller as the scenario builds it; refused unless that is et_eso_dsc.
fn follower_case(
    s: &Scenario,
    k: usize,
    controller: Option<AnyController>,
) -> Result<FollowerCase, InputError> {
    let (i, f) = (k + 1, &s.followers[k]);
    let Some(AnyController::EtEsoDsc(mut c)) = controller else {
        return Err(InputError::new(
            &s.path,
            format!("{}.kind", s.law_key(i)),
            format!(
                "follower {i} runs {:?}: the paper's conditions are for et_eso_dsc only",
                LawName::of(&f.law)
            ),
        ));
    };
    let pre = if k == 0 {
        s.leader_initial
    } else {
        s.followers[k - 1].initial
    };
    let e0 = pre[0] - f.initial[0] - f.spacing_m;
    let first = c.step(&crate::core::Measurement {
        seq: 0,
        time_s: 0.0,
        speed_mps: f.initial[1],
        accel_mps2: f.initial[2],
        preceding_speed_mps: pre[1],
        gap_m: c.desired_gap_m + e0,
        missing: crate::core::message::Missing::NONE,
    });
    Ok(FollowerCase {
        index: i,
        eso: c.eso.gains,
        dsc: c.dsc.gains,
        actuator: ActuatorModel {
            limits: c.limits,
            delay_periods: c.line.periods(),
            predictor: c.predictor,
        },
        initial: f.initial,
        preceding_initial: pre,
        e0,
        u0: first.force_n,
        q_hat0: first.unmodelled_estimate_mps3.unwrap_or(0.0),
    })
}

/// A1's bounds from the leader's initial state and its sin^2 manoeuvres.
pub fn leader_range(
    initial: State,
    tau0: f64,
    pulses: &[crate::core::leader::Sin2Pulse],
    duration_s: f64,
    t: f64,
) -> LeaderRange {
    let v0_bar = initial[1].abs()
        + pulses
            .iter()
            .map(|p| 0.5 * p.peak.abs() * p.duration)
            .sum::<f64>();
    let steps = (duration_s / t).round() as u64;
    let u0_bar = (0..=steps)
        .map(|k| crate::core::leader::leader_input(pulses, tau0, k as f64 * t).abs())
        .fold(0.0, f64::max);
    LeaderRange {
        v0_bar,
        u0_bar,
        a0_bar: initial[2].abs().max(u0_bar),
    }
}

/// Every condition, the bounds behind them and the paper readings used.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub conditions: Vec<Condition>,
    /// Per follower, the constants of Lemma 1 and Theorem 1.
    pub bounds: Vec<Bounds>,
    pub leader: LeaderRange,
    /// The discrete loop at every corner of the parameter box.
    pub discrete: corners::DiscreteReport,
    /// Where the paper was read past a typo or an open choice.
    pub readings: Vec<&'static str>,
}

impl Report {
    /// Whether every condition holds.
    pub fn all_hold(&self) -> bool {
        self.conditions.iter().all(|c| c.holds)
    }
}

/// Evaluates Lemma 1, Theorem 1 (C1-C3) and the discrete loop for `input`.
pub fn evaluate(input: &DesignInput) -> Report {
    let bounds = bounds::per_follower(input);
    let mut conditions = lemma::conditions(input, &bounds);
    conditions.extend(theorem::conditions(input, &bounds));
    let discrete = corners::analyse(input);
    conditions.extend(discrete.conditions());
    Report {
        conditions,
        bounds,
        leader: input.leader,
        discrete,
        readings: READINGS.to_vec(),
    }
}

/// The readings of the paper this module makes (shared/NOTES.md and our own).
pub const READINGS: &[&str] = &[
    "Lemma 1's M formula has an unbalanced parenthesis: read M = [e1bar (l - c2 - cb l) - c1] / (l b_hat (1 + cb)) (NOTES.md).",
    "Lemma 1 states M equal to that value; its proof only needs |psi| < it, so any 0 < M <= M_max is accepted.",
    "e1bar: |a_i(0)|/tau_i uses the lower bound tau_lo, and the 2 c v(0) |a(0)| / m term the paper leaves out is added (NOTES.md).",
    "a0bar = max{|a_0(0)|, u0bar}: the paper prints a_i(0); a_0' = (u_0 - a_0)/tau_0 bounds the leader's a_0 by this.",
    "alpha_4: the paper prints alpha_3/kappa_1 inside the bracket multiplied by delta; eq. dalpha_2i bounds alpha_1'/kappa_1 by alpha_3/kappa_1, without delta. Used: without delta.",
    "c_1 and B: eq. u_i2 multiplies every term of its bracket by h_2; the paper's c_1 keeps h_2 only on the first two. Used: h_2 on every term, so that c_1's cb-part is cb (b_hat B - (l + k3) e1bar), with B as printed except alpha_4/kappa_2 taken out of the delta bracket (as in eq. u_i2).",
    "xi is free in C2-C3 (one xi_i per follower): the theorem holds for follower i if one xi_i > 0 meets all five inequalities; each inequality is an interval of xi; each line shows its bound at its own most favourable xi, and 'C2-C3: one xi' whether the five intervals meet.",
    "C1 as printed leaves out e_i(0); the proof needs V_i(0) = (e_i(0)^2 + z_1i(0)^2 + z_2i(0)^2)/2 <= delta^2/2, checked as 'C1 with e_i(0)'.",
    "The filter terms use beta' = -eta/kappa and beta_2(0) = alpha_2(0) (NOTES.md), as src/core does.",
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::leader::Sin2Pulse;

    #[test]
    fn leader_range_of_the_paper_manoeuvre() {
        // v0bar = 10 + 2*3/2 = 13 m/s. u_0 = 2 sin^2 w + 0.5 (2 pi/3) sin 2w peaks at
        // 1 + sqrt(1 + (pi/3)^2) = 2.4478 m/s^2 (sampled at 1 ms: within 1e-5).
        let p = [Sin2Pulse {
            start: 6.0,
            duration: 3.0,
            peak: 2.0,
        }];
        let r = leader_range(State::new(80.0, 10.0, 0.0), 0.5, &p, 15.0, 1e-3);
        assert!((r.v0_bar - 13.0).abs() < 1e-12);
        let exact = 1.0 + (1.0 + (std::f64::consts::PI / 3.0).powi(2)).sqrt();
        assert!((r.u0_bar - exact).abs() < 1e-5, "u0bar = {}", r.u0_bar);
        assert_eq!(r.a0_bar, r.u0_bar);
    }
}
