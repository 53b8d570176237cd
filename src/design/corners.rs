//! The discrete loop of `discrete` judged at every corner of the parameter box: its spectral
//! radius, delay margin, phase margin and noise amplification (`response`), and the conditions
//! `platoon design` reports. Pure.

use serde::Serialize;

use super::discrete::{corners, delay_margin, largest_stable_period, DelayMargin, SampledLoop};
use super::response::{
    noise_amplification, phase_margin, Linear, NoiseAmplification, PhaseMargin, Prefilter,
};
use super::{Condition, DesignInput};
use crate::core::dsc::DscGains;
use crate::core::eso::EsoGains;
use crate::core::et_eso_dsc::ActuatorModel;

/// The spectral radius at one corner of the box, and its delay margin.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CornerRadius {
    pub follower: usize,
    pub mass_kg: f64,
    pub air_drag_kg_per_m: f64,
    pub rolling_resistance: f64,
    pub inertial_delay_s: f64,
    /// max |lambda| of the one-step Jacobian at the scenario's delays; infinite when it could not be computed.
    pub spectral_radius: f64,
    /// The largest plant input delay that keeps this corner stable; None when the law's own delay does not.
    pub delay_margin: Option<DelayMargin>,
    /// At the scenario's delays, the loop broken at the plant input.
    pub phase_margin: PhaseMargin,
    /// The RMS force the scenario's white sensor noise causes: raw, and through the low-pass.
    pub noise_raw: NoiseAmplification,
    pub noise_low_pass: NoiseAmplification,
}

/// Every corner of every follower whose gains differ from an earlier one's, and the period bound.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DiscreteReport {
    /// T, s.
    pub period_s: f64,
    /// v*, m/s.
    pub speed_mps: f64,
    /// The plant's input delay in the scenario (`[actuator] input_delay_s`), s.
    pub plant_delay_s: f64,
    pub corners: Vec<CornerRadius>,
    /// The largest T, by bisection, at which the worst corner stays below 1 (per distinct gains),
    /// the delays held in periods.
    pub largest_stable_period_s: Option<f64>,
    /// The sensor noise std per sample, in `response::CHANNELS` order.
    pub noise_std: [f64; 4],
    /// The time constant of the first-order low-pass of `noise_low_pass`, s.
    pub low_pass_time_constant_s: f64,
}

/// The discrete loop of each follower with distinct gains, at every corner of the box.
pub fn analyse(input: &DesignInput) -> DiscreteReport {
    let box_corners = corners(&input.params);
    let mut seen: Vec<(EsoGains, DscGains, ActuatorModel)> = Vec::new();
    let mut out = Vec::new();
    let mut largest: Option<f64> = None;
    for f in &input.followers {
        if seen.contains(&(f.eso, f.dsc, f.actuator)) {
            continue;
        }
        seen.push((f.eso, f.dsc, f.actuator));
        let lp = SampledLoop::of(input, f);
        let low_pass = Prefilter::low_pass(input.low_pass_time_constant_s, input.control_period_s);
        let filters = [0, 1, 2, 3].map(|_| Some(low_pass.clone()));
        out.extend(box_corners.iter().map(|p| {
            let lin = Linear::of(&lp, p);
            CornerRadius {
                follower: f.index,
                mass_kg: p.m,
                air_drag_kg_per_m: p.c,
                rolling_resistance: p.mu,
                inertial_delay_s: p.tau,
                spectral_radius: lp.radius(p),
                delay_margin: delay_margin(&lp, p),
                phase_margin: phase_margin(&lin),
                noise_raw: noise_amplification(&lin, &input.noise_std, &Default::default()),
                noise_low_pass: noise_amplification(&lin, &input.noise_std, &filters),
            }
        }));
        let t = largest_stable_period(&lp, &box_corners, input.control_period_s);
        largest = match (largest, t) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
    }
    DiscreteReport {
        period_s: input.control_period_s,
        speed_mps: input.cruise_speed_mps,
        plant_delay_s: input.plant_delay_periods as f64 * input.control_period_s,
        corners: out,
        largest_stable_period_s: largest,
        noise_std: input.noise_std,
        low_pass_time_constant_s: input.low_pass_time_constant_s,
    }
}

impl DiscreteReport {
    /// One condition per corner, then the worst corner.
    pub fn conditions(&self) -> Vec<Condition> {
        let corner = |c: &CornerRadius| Condition {
            name: format!(
                "Discrete loop: m = {} kg, c = {}, mu = {}, tau = {} s",
                c.mass_kg, c.air_drag_kg_per_m, c.rolling_resistance, c.inertial_delay_s
            ),
            value: c.spectral_radius,
            requires: "spectral radius < 1".into(),
            margin: 1.0 - c.spectral_radius,
            holds: c.spectral_radius < 1.0,
            follower: Some(c.follower),
            per_follower_margin: vec![],
            note: format!(
                "one-step Jacobian at the equilibrium, time-triggered ESO; {}",
                describe_margin(c.delay_margin)
            ),
        };
        let mut out: Vec<Condition> = self.corners.iter().map(corner).collect();
        if let Some(w) = self
            .corners
            .iter()
            .max_by(|a, b| a.spectral_radius.total_cmp(&b.spectral_radius))
        {
            let largest = self
                .largest_stable_period_s
                .map_or("no stable T found above T".to_string(), |t| {
                    format!("stable up to T = {:.4} ms (bisection)", t * 1e3)
                });
            out.push(Condition {
                name: "Discrete loop: worst corner".into(),
                note: format!(
                    "T = {} s, v* = {} m/s; {largest}",
                    self.period_s, self.speed_mps
                ),
                ..corner(w)
            });
        }
        if let Some(w) = self
            .corners
            .iter()
            .min_by_key(|c| c.delay_margin.map(|m| m.periods))
        {
            let seconds = w.delay_margin.map_or(f64::NEG_INFINITY, |m| m.seconds);
            out.push(Condition {
                name: "Discrete loop: delay margin".into(),
                value: seconds,
                requires: format!(">= the plant's input delay {} s", self.plant_delay_s),
                margin: seconds - self.plant_delay_s,
                holds: seconds >= self.plant_delay_s - 1e-12,
                follower: Some(w.follower),
                per_follower_margin: vec![],
                note: format!(
                    "worst corner m = {} kg, c = {}, mu = {}, tau = {} s: {}",
                    w.mass_kg,
                    w.air_drag_kg_per_m,
                    w.rolling_resistance,
                    w.inertial_delay_s,
                    describe_margin(w.delay_margin)
                ),
            });
        }
        out
    }
}

fn describe_margin(m: Option<DelayMargin>) -> String {
    match m {
        None => "unstable at the law's own input delay".into(),
        Some(m) if m.at_cap => format!(
            "stable for every input delay up to the search's cap, {:.1} ms ({} periods)",
            m.seconds * 1e3,
            m.periods
        ),
        Some(m) => format!(
            "delay margin {:.1} ms ({} periods)",
            m.seconds * 1e3,
            m.periods
        ),
    }
}
