//! The checks every law's parameters share: a value must be finite and inside a stated band, a
//! duration a whole number of control periods. Each gives the reason a value is refused. Pure.

/// A refused parameter: its key and why.
pub type Refusal = (&'static str, String);

/// Refuses `x` under `key` unless it is finite and `ok`; `band` says which values are, e.g. "> 0".
pub fn finite_and(key: &'static str, x: f64, ok: bool, band: &str) -> Result<(), Refusal> {
    if x.is_finite() && ok {
        Ok(())
    } else {
        Err((key, format!("must be finite and {band}, got {x}")))
    }
}

/// Refuses a non-finite `x`.
pub fn finite(x: f64) -> Result<(), String> {
    match x.is_finite() {
        true => Ok(()),
        false => Err(format!("must be a finite number, got {x}")),
    }
}

/// Refuses a non-finite `x` or one that is not above 0.
pub fn positive(x: f64) -> Result<(), String> {
    finite(x)?;
    match x > 0.0 {
        true => Ok(()),
        false => Err(format!("must be positive, got {x}")),
    }
}

/// Refuses a non-finite `x` or one below 0.
pub fn non_negative(x: f64) -> Result<(), String> {
    finite(x)?;
    match x >= 0.0 {
        true => Ok(()),
        false => Err(format!("must not be negative, got {x}")),
    }
}

/// `x` s as a whole number of `dt` s periods, if it is one (to 1e-9 relative): the one rule for
/// every time the run acts at, a delay, a start, a departure.
pub fn whole_periods(x: f64, dt: f64) -> Option<u64> {
    let n = (x / dt).round();
    ((n * dt - x).abs() <= 1e-9 * dt.max(x)).then_some(n as u64)
}

/// A non-negative duration `x`, s, as a whole number of control periods `dt`, s.
pub fn periods(x: f64, dt: f64) -> Result<u64, String> {
    non_negative(x)?;
    whole_periods(x, dt).ok_or_else(|| {
        format!("must be a whole number of control periods (run.control_period_s = {dt}), got {x}")
    })
}

/// A delay `x`, s, no longer than the run of `duration_s`, s: longer holds memory for nothing.
pub fn within_run(x: f64, duration_s: f64) -> Result<(), String> {
    match x > duration_s {
        true => Err(format!(
            "must not exceed the run (run.duration_s = {duration_s}), got {x}"
        )),
        false => Ok(()),
    }
}
