//! Checks a parsed scenario file; the first problem found is reported with its key.

use std::path::Path;

use super::file::{
    Bounds, LeaderSection, ObjectivesSection, PlatoonSection, RoadLoadBounds, RunSection,
    ScenarioFile, SumoSection, V2vAccel, VehicleSection, MAX_GRADE_PERCENT, MAX_WIND_MPS,
};
use crate::core::bounds;
use crate::core::law::LawContext;
use crate::core::LawSpec;
use crate::error::InputError;
use crate::scenario::law;

pub(super) mod bandwidths;
mod manoeuvre;
pub(super) mod realism;
mod supervisor;

pub(super) struct Check<'a> {
    path: &'a Path,
}

impl<'a> Check<'a> {
    pub(super) fn new(path: &'a Path) -> Self {
        Self { path }
    }

    pub(super) fn fail(&self, key: &str, reason: impl Into<String>) -> Result<(), InputError> {
        Err(self.error(key, reason))
    }

    pub(super) fn error(&self, key: &str, reason: impl Into<String>) -> InputError {
        InputError::new(self.path, key, reason)
    }

    /// `r` from a check of the core's `bounds`, refused under `key`.
    pub(super) fn at(&self, key: &str, r: Result<(), String>) -> Result<(), InputError> {
        r.map_err(|reason| self.error(key, reason))
    }

    pub(super) fn finite(&self, key: &str, x: f64) -> Result<(), InputError> {
        self.at(key, bounds::finite(x))
    }

    pub(super) fn positive(&self, key: &str, x: f64) -> Result<(), InputError> {
        self.at(key, bounds::positive(x))
    }

    pub(super) fn non_negative(&self, key: &str, x: f64) -> Result<(), InputError> {
        self.at(key, bounds::non_negative(x))
    }

    fn bounds(&self, key: &str, b: Bounds, positive: bool) -> Result<(), InputError> {
        for x in b {
            if positive {
                self.positive(key, x)?
            } else {
                self.non_negative(key, x)?
            }
        }
        if b[0] > b[1] {
            return self.fail(
                key,
                format!("lower bound {} exceeds upper bound {}", b[0], b[1]),
            );
        }
        Ok(())
    }

    fn all_finite(&self, key: &str, xs: &[f64]) -> Result<(), InputError> {
        xs.iter().try_for_each(|&x| self.finite(key, x))
    }

    fn len(&self, key: &str, n: usize, want: usize) -> Result<(), InputError> {
        if n == want {
            Ok(())
        } else {
            self.fail(key, format!("has {n} entries, expected {want}"))
        }
    }

    pub(super) fn window(&self, key: &str, w: [f64; 2]) -> Result<(), InputError> {
        self.all_finite(key, &w)?;
        if w[0] > w[1] {
            return self.fail(
                key,
                format!("window start {} is after its end {}", w[0], w[1]),
            );
        }
        Ok(())
    }

    /// A window that lies in the run, [0, `run_s`] s: figures on time the run never has hold nothing.
    pub(super) fn window_in_run(
        &self,
        key: &str,
        w: [f64; 2],
        run_s: f64,
    ) -> Result<(), InputError> {
        self.window(key, w)?;
        if w[0] < 0.0 || w[1] > run_s * (1.0 + 1e-12) {
            return self.fail(
                key,
                format!(
                    "window [{}, {}] s is not in the run, [0, {run_s}] s (run.duration_s)",
                    w[0], w[1]
                ),
            );
        }
        Ok(())
    }
}

/// `v2v_accel` in every law table, checked on the raw TOML so that a bad value names its key.
pub(super) fn check_v2v_accel(path: &Path, t: &toml::Table) -> Result<(), InputError> {
    let mut laws: Vec<(String, &toml::Value)> = Vec::new();
    laws.extend(t.get("controller").map(|l| ("controller".to_string(), l)));
    if let Some(toml::Value::Array(overrides)) = t.get("controller_override") {
        for (k, o) in overrides.iter().enumerate() {
            let at = format!("controller_override[{}].law", k + 1);
            laws.extend(o.get("law").map(|l| (at, l)));
        }
    }
    if let Some(toml::Value::Table(named)) = t.get("comparison").and_then(|c| c.get("laws")) {
        laws.extend(
            named
                .iter()
                .map(|(n, l)| (format!("comparison.laws.{n}"), l)),
        );
    }
    for (at, law) in laws {
        let reason = match law.get("v2v_accel") {
            Some(v @ toml::Value::String(_)) => match v.clone().try_into::<V2vAccel>() {
                Ok(_) => continue,
                Err(e) => e.message().trim().to_string(),
            },
            Some(v) => format!("must be \"desired\" or \"measured\", got {v}"),
            None => continue,
        };
        return Err(InputError::new(path, format!("{at}.v2v_accel"), reason));
    }
    Ok(())
}

/// Control period divided by plant step, when it is a whole number.
pub(super) fn substeps(run: &RunSection) -> Option<u32> {
    let n = (run.control_period_s / run.plant_step_s).round();
    let whole = (n * run.plant_step_s - run.control_period_s).abs() <= 1e-9 * run.control_period_s;
    (whole && (1.0..1e6).contains(&n)).then_some(n as u32)
}

/// Validates every key of the scenario file, one section at a time; the first problem found is
/// returned.
pub(super) fn check(path: &Path, f: &ScenarioFile) -> Result<(), InputError> {
    let c = Check { path };
    check_run(&c, &f.run)?;
    let jitter_m = check_platoon(&c, &f.platoon)?;
    check_vehicles(&c, &f.vehicles, f.platoon.followers)?;
    check_leader(&c, f)?;
    check_vehicle_model(&c, &f.vehicles)?;
    check_laws(&c, f)?;
    check_gain_edits(&c, f)?;
    manoeuvre::check(&c, f)?;
    // After the manoeuvres: they say which vehicles are joiners.
    check_in_line(&c, f, jitter_m)?;
    check_objectives(&c, &f.objectives, f.run.duration_s)?;
    check_sumo(&c, f.sumo.as_ref())
}

/// `[run]`: a positive length, control period and plant step, the step a whole part of the period.
fn check_run(c: &Check, run: &RunSection) -> Result<(), InputError> {
    c.positive("run.duration_s", run.duration_s)?;
    c.positive("run.control_period_s", run.control_period_s)?;
    c.positive("run.plant_step_s", run.plant_step_s)?;
    if substeps(run).is_none() {
        c.fail(
            "run.plant_step_s",
            format!(
                "must divide run.control_period_s = {} into a whole number of steps, got {}",
                run.control_period_s, run.plant_step_s
            ),
        )?;
    }
    if run.duration_s / run.control_period_s > 1e9 {
        c.fail("run.duration_s", "more than 1e9 control periods")?;
    }
    Ok(())
}

/// `[platoon]`: its size, spacings and initial states; returns the largest random spacing error, m.
fn check_platoon(c: &Check, p: &PlatoonSection) -> Result<f64, InputError> {
    if p.followers == 0 {
        c.fail("platoon.followers", "must be at least 1")?;
    }
    c.positive("platoon.spacing_m", p.spacing_m)?;
    c.positive("platoon.vehicle_length_m", p.vehicle_length_m)?;
    if let Some(s) = &p.spacing_per_follower_m {
        c.len("platoon.spacing_per_follower_m", s.len(), p.followers)?;
        s.iter()
            .try_for_each(|&x| c.positive("platoon.spacing_per_follower_m", x))?;
    }
    let n = p.followers + 1;
    c.len("platoon.initial_position_m", p.initial_position_m.len(), n)?;
    c.len("platoon.initial_speed_mps", p.initial_speed_mps.len(), n)?;
    c.len("platoon.initial_accel_mps2", p.initial_accel_mps2.len(), n)?;
    c.all_finite("platoon.initial_position_m", &p.initial_position_m)?;
    c.all_finite("platoon.initial_speed_mps", &p.initial_speed_mps)?;
    c.all_finite("platoon.initial_accel_mps2", &p.initial_accel_mps2)?;
    Ok(match &p.random_initial {
        Some(r) => {
            let key = "platoon.random_initial";
            c.non_negative(&format!("{key}.max_spacing_error_m"), r.max_spacing_error_m)?;
            c.non_negative(&format!("{key}.max_speed_error_mps"), r.max_speed_error_mps)?;
            c.non_negative(&format!("{key}.max_accel_mps2"), r.max_accel_mps2)?;
            r.max_spacing_error_m
        }
        None => 0.0,
    })
}

/// `[vehicles]`: the bounds of the draws, the road load and the given vehicles.
fn check_vehicles(c: &Check, v: &VehicleSection, followers: usize) -> Result<(), InputError> {
    c.bounds("vehicles.mass_kg", v.mass_kg, true)?;
    c.bounds("vehicles.air_drag_kg_per_m", v.air_drag_kg_per_m, false)?;
    c.bounds("vehicles.rolling_resistance", v.rolling_resistance, false)?;
    c.bounds("vehicles.inertial_delay_s", v.inertial_delay_s, true)?;
    let d = &v.disturbance;
    c.bounds(
        "vehicles.disturbance.decay_amplitude_mps3",
        d.decay_amplitude_mps3,
        false,
    )?;
    c.bounds(
        "vehicles.disturbance.decay_rate_per_s",
        d.decay_rate_per_s,
        false,
    )?;
    c.bounds(
        "vehicles.disturbance.sine_amplitude_mps3",
        d.sine_amplitude_mps3,
        false,
    )?;
    c.bounds(
        "vehicles.disturbance.sine_freq_rad_per_s",
        d.sine_freq_rad_per_s,
        false,
    )?;
    if let Some(r) = &v.road_load {
        check_road_load(c, r)?;
    }
    if let Some(given) = &v.given {
        c.len("vehicles.given", given.len(), followers)?;
        for g in given {
            c.positive("vehicles.given.mass_kg", g.mass_kg)?;
            c.non_negative("vehicles.given.air_drag_kg_per_m", g.air_drag_kg_per_m)?;
            c.non_negative("vehicles.given.rolling_resistance", g.rolling_resistance)?;
            c.positive("vehicles.given.inertial_delay_s", g.inertial_delay_s)?;
            c.non_negative(
                "vehicles.given.decay_amplitude_mps3",
                g.decay_amplitude_mps3,
            )?;
            c.non_negative("vehicles.given.decay_rate_per_s", g.decay_rate_per_s)?;
            c.finite("vehicles.given.sine_amplitude_mps3", g.sine_amplitude_mps3)?;
            c.finite("vehicles.given.sine_freq_rad_per_s", g.sine_freq_rad_per_s)?;
        }
    }
    Ok(())
}

/// `[leader]`: its delay and manoeuvres, its recording or its SUMO vehicle.
fn check_leader(c: &Check, f: &ScenarioFile) -> Result<(), InputError> {
    match &f.leader {
        LeaderSection::Virtual {
            inertial_delay_s,
            manoeuvres,
            ..
        } => {
            c.positive("leader.inertial_delay_s", *inertial_delay_s)?;
            for m in manoeuvres {
                c.non_negative("leader.manoeuvres.start_s", m.start_s)?;
                c.positive("leader.manoeuvres.duration_s", m.duration_s)?;
                c.finite("leader.manoeuvres.peak_accel_mps2", m.peak_accel_mps2)?;
            }
        }
        LeaderSection::Recorded {
            file,
            inertial_delay_s,
            start_s,
            ..
        } => {
            c.positive("leader.inertial_delay_s", *inertial_delay_s)?;
            if let Some(t) = start_s {
                c.finite("leader.start_s", *t)?;
            }
            if file.is_empty() {
                c.fail("leader.file", "must not be empty")?;
            }
        }
        LeaderSection::Sumo { vehicle_id, .. } => {
            if vehicle_id.is_empty() {
                c.fail("leader.vehicle_id", "must not be empty")?;
            }
            if f.sumo.is_none() {
                c.fail("leader.kind", "\"sumo\" needs a [sumo] section")?;
            }
        }
    }
    Ok(())
}

/// `vehicles.max_accel_mps2` and `[vehicles.nominal]`: the command bound and the nominal vehicle.
fn check_vehicle_model(c: &Check, v: &VehicleSection) -> Result<(), InputError> {
    if let Some(a) = v.max_accel_mps2 {
        c.positive("vehicles.max_accel_mps2", a)?;
    }
    if let Some(n) = &v.nominal {
        c.positive("vehicles.nominal.mass_kg", n.mass_kg)?;
        c.non_negative("vehicles.nominal.air_drag_kg_per_m", n.air_drag_kg_per_m)?;
        c.non_negative("vehicles.nominal.rolling_resistance", n.rolling_resistance)?;
    }
    Ok(())
}

/// `[objectives]`: positive delta and eps, windows in the run of `run_s` seconds.
fn check_objectives(c: &Check, o: &ObjectivesSection, run_s: f64) -> Result<(), InputError> {
    c.positive("objectives.delta_m", o.delta_m)?;
    c.positive("objectives.eps_m", o.eps_m)?;
    c.window_in_run("objectives.settle_window_s", o.settle_window_s, run_s)?;
    for w in &o.windows_s {
        c.window_in_run("objectives.windows_s", *w, run_s)?;
    }
    c.non_negative("objectives.transient_s", o.transient_s)?;
    Ok(())
}

/// `[sumo]`: a finite position offset and a named .sumocfg.
fn check_sumo(c: &Check, sumo: Option<&SumoSection>) -> Result<(), InputError> {
    if let Some(s) = sumo {
        c.finite("sumo.position_offset_m", s.position_offset_m)?;
        if s.config.is_empty() {
            c.fail("sumo.config", "must name a .sumocfg")?;
        }
    }
    Ok(())
}

/// `[[gain_edits]]`: each names a follower, a step of the run and a live gain of its law, and
/// leaves the law valid, applied in step order over the edits before it.
fn check_gain_edits(c: &Check, f: &ScenarioFile) -> Result<(), InputError> {
    let steps = (f.run.duration_s / f.run.control_period_s).round() as u64;
    let n = f.platoon.followers;
    let mut order: Vec<usize> = (0..f.gain_edits.len()).collect();
    order.sort_by_key(|&k| (f.gain_edits[k].follower, f.gain_edits[k].step));
    let mut laws: Vec<LawSpec> = (0..=n).map(|i| law::law_of(f, i.max(1))).collect();
    let mut last: Option<(usize, u64, usize)> = None;
    for k in order {
        let e = &f.gain_edits[k];
        let key = format!("gain_edits[{}]", k + 1);
        if !(1..=n).contains(&e.follower) {
            c.fail(
                &format!("{key}.follower"),
                format!(
                    "{} is not a follower: the platoon has followers 1..={n}",
                    e.follower
                ),
            )?;
        }
        if e.step > steps {
            c.fail(
                &format!("{key}.step"),
                format!("{} is after the run's last step {steps}", e.step),
            )?;
        }
        if let Some((i, step, first)) = last {
            if i == e.follower && step == e.step {
                c.fail(
                    &format!("{key}.step"),
                    format!(
                        "follower {i} already has gain_edits[{first}] at step {step}: one edit per follower and step"
                    ),
                )?;
            }
        }
        last = Some((e.follower, e.step, k + 1));
        let law = &mut laws[e.follower];
        let Some(edited) = law.with_gain(e.gain, e.value) else {
            return c.fail(
                &format!("{key}.gain"),
                format!(
                    "follower {}'s law {} has no live gain {}",
                    e.follower,
                    law.name(),
                    e.gain
                ),
            );
        };
        check_law(c, f, &key, &edited)?;
        *law = edited;
    }
    Ok(())
}

/// The vehicles in line, in order and a car length apart; a joiner drives on its own lane
/// until it joins, and SUMO checks it against that lane's cars.
fn check_in_line(c: &Check, f: &ScenarioFile, jitter_m: f64) -> Result<(), InputError> {
    let p = &f.platoon;
    let joiners: Vec<usize> = f
        .manoeuvres
        .iter()
        .filter_map(|m| m.spec().network().departs_on.map(|(i, _)| i))
        .collect();
    let in_line: Vec<(usize, f64)> = (0..p.initial_position_m.len())
        .filter(|i| !joiners.contains(i))
        .map(|i| (i, p.initial_position_m[i]))
        .collect();
    for pair in in_line.windows(2) {
        let ((i, a), (j, b)) = (pair[0], pair[1]);
        if a - b - jitter_m <= p.vehicle_length_m {
            c.fail(
                "platoon.initial_position_m",
                format!(
                    "vehicles {i} and {j} overlap: {} m apart{} with vehicle_length_m = {}",
                    a - b,
                    if jitter_m > 0.0 {
                        format!(", less platoon.random_initial.max_spacing_error_m = {jitter_m},")
                    } else {
                        String::new()
                    },
                    p.vehicle_length_m
                ),
            )?;
        }
    }
    Ok(())
}

/// Every law in the file: the default, each override and each comparison law.
fn check_laws(c: &Check, f: &ScenarioFile) -> Result<(), InputError> {
    check_law(c, f, "controller", &f.controller)?;
    let n = f.platoon.followers;
    let mut claimed = vec![None; n + 1];
    for (k, o) in f.controller_override.iter().enumerate() {
        let key = format!("controller_override[{}]", k + 1);
        if o.followers.is_empty() {
            c.fail(
                &format!("{key}.followers"),
                "must list at least one follower",
            )?;
        }
        for &i in &o.followers {
            if !(1..=n).contains(&i) {
                c.fail(
                    &format!("{key}.followers"),
                    format!("{i} is not a follower: the platoon has followers 1..={n}"),
                )?;
            }
            if let Some(first) = claimed[i].replace(k + 1) {
                c.fail(
                    &format!("{key}.followers"),
                    format!("follower {i} is already overridden by controller_override[{first}]"),
                )?;
            }
        }
        check_law(c, f, &format!("{key}.law"), &o.law)?;
    }
    if let Some(cmp) = &f.comparison {
        if cmp.laws.is_empty() {
            c.fail("comparison.laws", "names no law")?;
        }
        for (name, law) in &cmp.laws {
            check_law(c, f, &format!("comparison.laws.{name}"), law)?;
            check_broadcasts(c, f, 1, law)?;
        }
    }
    for i in 1..=n {
        check_broadcasts(c, f, i, &law::law_of(f, i))?;
    }
    let is_cc = |l: &LawSpec| l.in_world();
    let any_cc = is_cc(&f.controller)
        || f.controller_override.iter().any(|o| is_cc(&o.law))
        || f.comparison.iter().any(|cmp| cmp.laws.values().any(is_cc));
    if let Some(sumo) = &f.sumo {
        if any_cc && sumo.cc_vehicle_type.is_none() {
            c.fail(
                "sumo.cc_vehicle_type",
                "missing: a sumo_cc law needs the vType (carFollowModel=\"CC\") its followers are inserted with",
            )?;
        }
    }
    Ok(())
}

/// A law that reads the leader's broadcast, or a predecessor's when the predecessor is the leader,
/// needs a leader that broadcasts.
pub(super) fn check_broadcasts(
    c: &Check,
    f: &ScenarioFile,
    follower: usize,
    law: &LawSpec,
) -> Result<(), InputError> {
    let v2v = law.law().v2v_use();
    let needs_leader = v2v.leader() || (follower == 1 && v2v.predecessor());
    if needs_leader && !f.leader.broadcasts() {
        c.fail(
            "leader.broadcasts",
            format!(
                "follower {follower}'s law {} reads the leader's V2V broadcast, but the leader does not broadcast: set broadcasts = true in [leader]",
                law.name()
            ),
        )?;
    }
    Ok(())
}

/// `[vehicles.road_load]`: ordered ranges of plausible grades and winds.
fn check_road_load(c: &Check, r: &RoadLoadBounds) -> Result<(), InputError> {
    let ranges = [
        (
            "grade_percent",
            r.grade_percent,
            MAX_GRADE_PERCENT,
            "%: steeper than any public road",
        ),
        (
            "head_wind_mps",
            r.head_wind_mps,
            MAX_WIND_MPS,
            "m/s: beyond hurricane force (Beaufort 12)",
        ),
    ];
    for (name, b, max, why) in ranges {
        let key = format!("vehicles.road_load.{name}");
        c.all_finite(&key, &b)?;
        if b[0] > b[1] {
            c.fail(
                &key,
                format!("lower bound {} exceeds upper bound {}", b[0], b[1]),
            )?;
        }
        if let Some(x) = b.iter().find(|x| x.abs() > max) {
            c.fail(&key, format!("{x} is beyond +/-{max} {why}"))?;
        }
    }
    Ok(())
}

/// `[controller.actuator]`: both limits or neither, in newtons or per car (m/s^2), each > 0; the
/// The law's own bounds (`Law::validate`), in table `at` of the scenario `f`.
pub(super) fn check_law(
    c: &Check,
    f: &ScenarioFile,
    at: &str,
    law: &LawSpec,
) -> Result<(), InputError> {
    law.law()
        .validate(&law_context(f, at))
        .map_err(|r| c.error(&r.key, r.reason))
}

/// What the laws of `f` are checked against, for the law in table `at`.
pub(in crate::scenario) fn law_context(f: &ScenarioFile, at: &str) -> LawContext {
    LawContext {
        table: at.to_string(),
        control_period_s: f.run.control_period_s,
        run_duration_s: f.run.duration_s,
        max_input_gain: max_input_gain(f),
        desired_gap_m: f.platoon.spacing_m - f.platoon.vehicle_length_m,
    }
}

/// The largest true b = 1/(m tau) the scenario can produce.
fn max_input_gain(f: &ScenarioFile) -> f64 {
    match &f.vehicles.given {
        Some(g) => g
            .iter()
            .map(|g| 1.0 / (g.mass_kg * g.inertial_delay_s))
            .fold(0.0, f64::max),
        None => 1.0 / (f.vehicles.mass_kg[0] * f.vehicles.inertial_delay_s[0]),
    }
}

pub(crate) use crate::core::bounds::whole_periods;

/// A duration or an instant as a whole number of control periods, or an error naming `key`.
pub(super) fn periods(c: &Check, key: &str, x: f64, dt: f64) -> Result<u64, InputError> {
    bounds::periods(x, dt).map_err(|reason| c.error(key, reason))
}

/// A delay as a whole number of control periods, no longer than the run.
pub(super) fn delay_periods(
    c: &Check,
    key: &str,
    x: f64,
    run: &RunSection,
) -> Result<usize, InputError> {
    let n = periods(c, key, x, run.control_period_s)?;
    within_run(c, key, x, run.duration_s)?;
    Ok(n as usize)
}

/// A delay longer than the run holds memory for nothing: refused.
pub(super) fn within_run(c: &Check, key: &str, x: f64, duration_s: f64) -> Result<(), InputError> {
    c.at(key, bounds::within_run(x, duration_s))
}
