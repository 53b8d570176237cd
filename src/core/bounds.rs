//! The check every law's parameters share: a value must be finite and inside a stated band.
//! Pure.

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
