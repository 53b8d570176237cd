//! Checks the realism tables and turns them into their descriptions (`spec::realism`).

use super::{delay_periods, periods, within_run, Check};
use crate::error::InputError;
use crate::scenario::file::realism::*;
use crate::scenario::file::{RunSection, ScenarioFile};
use crate::scenario::spec::realism::*;

fn probability(c: &Check, key: &str, p: f64) -> Result<f64, InputError> {
    c.finite(key, p)?;
    if !(0.0..=1.0).contains(&p) {
        c.fail(key, format!("must be a probability in [0, 1], got {p}"))?;
    }
    Ok(p)
}

fn actuator(c: &Check, a: &ActuatorSection, run: &RunSection) -> Result<ActuatorSpec, InputError> {
    let bound = |n: Option<f64>, per_kg: Option<f64>, what: &str| {
        let (kn, ka) = (
            format!("actuator.max_{what}_n"),
            format!("actuator.max_{what}_accel_mps2"),
        );
        match (n, per_kg) {
            (Some(_), Some(_)) => c
                .fail(&kn, format!("give {kn} or {ka}, not both"))
                .map(|_| ForceBound::Unlimited),
            (Some(f), None) => c.positive(&kn, f).map(|_| ForceBound::Newtons(f)),
            (None, Some(a)) => c.positive(&ka, a).map(|_| ForceBound::AccelMps2(a)),
            (None, None) => Ok(ForceBound::Unlimited),
        }
    };
    if let Some(mu) = a.tyre_friction {
        c.positive("actuator.tyre_friction", mu)?;
    }
    if let Some(r) = a.rate_limit_n_per_s {
        c.positive("actuator.rate_limit_n_per_s", r)?;
    }
    Ok(ActuatorSpec {
        max_traction: bound(a.max_traction_n, a.max_traction_accel_mps2, "traction")?,
        max_braking: bound(a.max_braking_n, a.max_braking_accel_mps2, "braking")?,
        tyre_friction: a.tyre_friction,
        rate_limit_n_per_s: a.rate_limit_n_per_s,
        delay_steps: delay_periods(c, "actuator.input_delay_s", a.input_delay_s, run)?,
    })
}

fn channel(
    c: &Check,
    name: &str,
    figures: [(&'static str, f64); 5],
    sample_period_s: Option<f64>,
    run: &RunSection,
) -> Result<ChannelSpec, InputError> {
    let key = |k: &str| format!("sensors.{name}.{k}");
    let [(noise_key, noise_std), (bias_key, bias), (quantum_key, quantum), (_, delay_s), (_, dropout)] =
        figures;
    c.non_negative(&key(noise_key), noise_std)?;
    c.finite(&key(bias_key), bias)?;
    c.non_negative(&key(quantum_key), quantum)?;
    Ok(ChannelSpec {
        noise_std,
        bias,
        quantum,
        delay_steps: delay_periods(c, &key("delay_s"), delay_s, run)?,
        dropout_probability: probability(c, &key("dropout_probability"), dropout)?,
        sample_period_steps: match sample_period_s {
            Some(p) => sample_period(c, &key("sample_period_s"), p, run)?,
            None => 1,
        },
    })
}

/// A sample period: a positive whole number of control periods, no longer than the run.
fn sample_period(c: &Check, key: &str, p: f64, run: &RunSection) -> Result<u64, InputError> {
    c.positive(key, p)?;
    let n = delay_periods(c, key, p, run)?;
    if n == 0 {
        c.fail(key, "must be at least one control period")?;
    }
    Ok(n as u64)
}

fn sensors(c: &Check, s: &SensorsSection, run: &RunSection) -> Result<SensorSpec, InputError> {
    Ok(SensorSpec {
        gap: channel(c, "gap", s.gap.figures(), s.gap.sample_period_s, run)?,
        preceding_speed: channel(
            c,
            "preceding_speed",
            s.preceding_speed.figures(),
            s.preceding_speed.sample_period_s,
            run,
        )?,
        speed: channel(c, "speed", s.speed.figures(), s.speed.sample_period_s, run)?,
        accel: channel(c, "accel", s.accel.figures(), s.accel.sample_period_s, run)?,
    })
}

fn radio(c: &Check, r: &RadioSection, run: &RunSection) -> Result<RadioSpec, InputError> {
    let (dt, duration_s) = (run.control_period_s, run.duration_s);
    let beacon_period_steps = periods(c, "radio.beacon_period_s", r.beacon_period_s, dt)?;
    if beacon_period_steps == 0 {
        c.fail(
            "radio.beacon_period_s",
            "must be at least one control period",
        )?;
    }
    let loss = match r.loss {
        LossSection::None => Loss::None,
        LossSection::Bernoulli { probability: p } => Loss::Bernoulli {
            probability: probability(c, "radio.loss.probability", p)?,
        },
        LossSection::GilbertElliott {
            good_to_bad,
            bad_to_good,
            loss_in_good,
            loss_in_bad,
        } => Loss::GilbertElliott {
            good_to_bad: probability(c, "radio.loss.good_to_bad", good_to_bad)?,
            bad_to_good: probability(c, "radio.loss.bad_to_good", bad_to_good)?,
            loss_in_good: probability(c, "radio.loss.loss_in_good", loss_in_good)?,
            loss_in_bad: probability(c, "radio.loss.loss_in_bad", loss_in_bad)?,
        },
    };
    let delay = match r.delay {
        DelaySection::Constant { delay_s } => {
            c.non_negative("radio.delay.delay_s", delay_s)?;
            within_run(c, "radio.delay.delay_s", delay_s, duration_s)?;
            Delay::Constant { delay_s }
        }
        DelaySection::Uniform { min_s, max_s } => {
            c.non_negative("radio.delay.min_s", min_s)?;
            c.non_negative("radio.delay.max_s", max_s)?;
            within_run(c, "radio.delay.max_s", max_s, duration_s)?;
            if min_s > max_s {
                c.fail(
                    "radio.delay.max_s",
                    format!("must not be below radio.delay.min_s = {min_s}, got {max_s}"),
                )?;
            }
            Delay::Uniform { min_s, max_s }
        }
    };
    let mut blackouts_steps = Vec::with_capacity(r.blackouts_s.len());
    for w in &r.blackouts_s {
        c.window("radio.blackouts_s", *w)?;
        c.non_negative("radio.blackouts_s", w[0])?;
        blackouts_steps.push(w.map(|t| (t / dt).round() as u64));
    }
    Ok(RadioSpec {
        beacon_period_steps,
        loss,
        delay,
        blackouts_steps,
        control_period_s: dt,
    })
}

fn faults(c: &Check, f: &ScenarioFile, dt: f64) -> Result<Vec<Vec<FaultWindow>>, InputError> {
    let n = f.platoon.followers;
    let mut out = vec![Vec::<FaultWindow>::new(); n];
    for (k, fs) in f.faults.iter().enumerate() {
        let key = |x: &str| format!("faults[{}].{x}", k + 1);
        if !(1..=n).contains(&fs.follower) {
            c.fail(
                &key("follower"),
                format!("must name a follower 1..={n}, got {}", fs.follower),
            )?;
        }
        let from_step = periods(c, &key("crash_s"), fs.crash_s, dt)?;
        let until_step = match fs.restart_s {
            Some(t) => {
                let s = periods(c, &key("restart_s"), t, dt)?;
                if s <= from_step {
                    c.fail(
                        &key("restart_s"),
                        format!("must be after crash_s = {}, got {t}", fs.crash_s),
                    )?;
                }
                Some(s)
            }
            None => None,
        };
        let fallback = match (fs.fallback, fs.brake_decel_mps2) {
            (FallbackName::Brake, Some(d)) => {
                c.positive(&key("brake_decel_mps2"), d)?;
                Fallback::Brake { decel_mps2: d }
            }
            (FallbackName::Brake, None) => {
                return Err(c.error(
                    &key("brake_decel_mps2"),
                    "is required with fallback = \"brake\"",
                ))
            }
            (_, Some(_)) => {
                return Err(c.error(&key("brake_decel_mps2"), "is only for fallback = \"brake\""))
            }
            (FallbackName::HoldForce, None) => Fallback::HoldForce,
            (FallbackName::Coast, None) => Fallback::Coast,
        };
        let window = FaultWindow {
            from_step,
            until_step,
            fallback,
        };
        let windows = &mut out[fs.follower - 1];
        if windows
            .iter()
            .any(|w| w.covers(from_step) || window.covers(w.from_step))
        {
            c.fail(
                &key("crash_s"),
                format!("overlaps another fault of follower {}", fs.follower),
            )?;
        }
        windows.push(window);
        windows.sort_by_key(|w| w.from_step);
    }
    Ok(out)
}

/// `[estimator]`: each kind takes only its own keys.
fn estimator(
    c: &Check,
    e: &EstimatorSection,
    f: &ScenarioFile,
) -> Result<EstimatorSpec, InputError> {
    let only = |present: bool, key: &str, kind: &str| {
        if present {
            c.fail(
                &format!("estimator.{key}"),
                format!("is only for kind = \"{kind}\""),
            )?;
        }
        Ok(())
    };
    match e.kind {
        EstimatorKind::LowPass => {
            only(
                e.preceding_jerk_mps3.is_some(),
                "preceding_jerk_mps3",
                "kalman",
            )?;
            only(e.own_jerk_mps3.is_some(), "own_jerk_mps3", "kalman")?;
            let Some(t) = e.time_constant_s else {
                return Err(c.error(
                    "estimator.time_constant_s",
                    "is required with kind = \"low_pass\"",
                ));
            };
            c.positive("estimator.time_constant_s", t)?;
            Ok(EstimatorSpec::LowPass { time_constant_s: t })
        }
        EstimatorKind::Kalman => {
            only(e.time_constant_s.is_some(), "time_constant_s", "low_pass")?;
            let v = &f.vehicles;
            let d = &v.disturbance;
            let preceding = e.preceding_jerk_mps3.unwrap_or(ISO_15622_JERK_MPS3);
            c.positive("estimator.preceding_jerk_mps3", preceding)?;
            let own = e.own_jerk_mps3.unwrap_or_else(|| match &v.given {
                Some(g) => g
                    .iter()
                    .map(|g| g.decay_amplitude_mps3.abs() + g.sine_amplitude_mps3.abs())
                    .fold(0.0, f64::max),
                None => d.decay_amplitude_mps3[1].abs() + d.sine_amplitude_mps3[1].abs(),
            });
            c.positive("estimator.own_jerk_mps3", own)?;
            let nominal_tau_s = match &v.given {
                Some(g) => g.iter().map(|g| g.inertial_delay_s).sum::<f64>() / g.len() as f64,
                None => 0.5 * (v.inertial_delay_s[0] + v.inertial_delay_s[1]),
            };
            Ok(EstimatorSpec::Kalman(KalmanSpec {
                preceding_jerk_mps3: preceding,
                own_jerk_mps3: own,
                nominal_tau_s,
            }))
        }
    }
}

/// ISO 15622's bound on an ACC's jerk, m/s^3: the predecessor's jerk the Kalman filter assumes.
const ISO_15622_JERK_MPS3: f64 = 2.5;

/// Validates the realism tables of `f` into their specifications.
pub(in crate::scenario) fn check(c: &Check, f: &ScenarioFile) -> Result<Realism, InputError> {
    let dt = f.run.control_period_s;
    let actuator = f
        .actuator
        .as_ref()
        .map(|a| actuator(c, a, &f.run))
        .transpose()?;
    let sensors = match &f.sensors {
        Some(s) => sensors(c, s, &f.run)?,
        None => SensorSpec::EXACT,
    };
    let realism = Realism {
        supervisor: f
            .supervisor
            .as_ref()
            .map(|s| super::supervisor::check(c, s, f, actuator.as_ref(), &sensors))
            .transpose()?,
        actuator,
        sensors,
        radio: f.radio.as_ref().map(|r| radio(c, r, &f.run)).transpose()?,
        faults: faults(c, f, dt)?,
        estimator: f
            .estimator
            .as_ref()
            .map(|e| estimator(c, e, f))
            .transpose()?,
    };
    let cc = (1..=f.platoon.followers).find(|&i| crate::scenario::law::law_of(f, i).in_world());
    let table = [
        (f.actuator.is_some(), "actuator"),
        (f.sensors.is_some(), "sensors"),
        (f.radio.is_some(), "radio"),
        (!f.faults.is_empty(), "faults"),
        (f.estimator.is_some(), "estimator"),
        (f.supervisor.is_some(), "supervisor"),
    ]
    .into_iter()
    .find_map(|(present, name)| present.then_some(name));
    if let (Some(i), Some(table)) = (cc, table) {
        c.fail(
            table,
            format!("follower {i} runs sumo_cc, SUMO's own model, which the [actuator], [sensors], [radio], [[faults]], [estimator] and [supervisor] tables cannot reach: use them with the project's laws"),
        )?;
    }
    Ok(realism)
}
