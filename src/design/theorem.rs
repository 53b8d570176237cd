//! Theorem 1: delta and eps, C1 (initial conditions) and C2-C3 (gains and filters, with the
//! free constant xi_i), per follower. Pure.
//!
//! Each inequality of C2-C3 is, in xi > 0, an interval: k1, k2 give xi <= (2k - 1) eps^2/3 and
//! k3, kappa1, kappa2 give a quadratic a xi^2 + b xi + c <= 0. Follower i meets C2-C3 iff the five
//! intervals share a point xi_i.

use super::bounds::Bounds;
use super::{Condition, DesignInput, FollowerCase};

/// A closed interval of xi, or None when empty.
pub type XiInterval = Option<(f64, f64)>;

/// {xi > 0 : a xi^2 + b xi + c <= 0} for a > 0, c >= 0.
pub fn quadratic_interval(a: f64, b: f64, c: f64) -> XiInterval {
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 || b >= 0.0 {
        return None;
    }
    // Stable roots: q = -(b - sqrt(disc))/2 > 0, roots c/q and q/a.
    let q = -0.5 * (b - disc.sqrt());
    Some((c / q, q / a))
}

/// The intersection of intervals.
pub fn intersect(parts: &[XiInterval]) -> XiInterval {
    parts.iter().try_fold((0.0, f64::INFINITY), |(lo, hi), p| {
        let (a, b) = (*p)?;
        let (lo, hi) = (f64::max(lo, a), f64::min(hi, b));
        (lo <= hi).then_some((lo, hi))
    })
}

/// One inequality of C2-C3 for one follower.
#[derive(Clone, Copy, Debug)]
struct Inequality {
    name: &'static str,
    /// The scenario's gain.
    gain: f64,
    /// True for gain >= bound(xi), false for gain <= bound(xi).
    lower_bound: bool,
    /// Where it holds in xi.
    xi: XiInterval,
}

/// The five C2-C3 inequalities of a follower, with their bound as a function of xi.
struct Gains<'a> {
    f: &'a FollowerCase,
    b: &'a Bounds,
    eps: f64,
}

impl Gains<'_> {
    /// (3 xi + eps^2)/(2 eps^2): k1's and k2's lower bound.
    fn k12_min(&self, xi: f64) -> f64 {
        let e2 = self.eps * self.eps;
        (3.0 * xi + e2) / (2.0 * e2)
    }

    fn bound(&self, name: &str, xi: f64) -> f64 {
        let (e2, h1, h2) = (self.eps * self.eps, self.f.dsc.h1, self.f.dsc.h2);
        let (e1, a3, a4) = (self.b.e1_bar, self.b.alpha3, self.b.alpha4);
        match name {
            "C2: k1" | "C2: k2" => self.k12_min(xi),
            // (3 xi^2 h2^2 + e1bar^2 eps^2)/(2 h2^2 eps^2 xi)
            "C2: k3" => (3.0 * xi * xi * h2 * h2 + e1 * e1 * e2) / (2.0 * h2 * h2 * e2 * xi),
            // 2 xi eps^2/(3 xi^2 + xi eps^2 h1^2 + eps^2 alpha3^2)
            "C3: kappa1" => 2.0 * xi * e2 / (3.0 * xi * xi + xi * e2 * h1 * h1 + e2 * a3 * a3),
            // 2 xi eps^2 h1^2/(3 xi^2 h1^2 + xi eps^2 h2^2 + h1^2 eps^2 alpha4^2)
            _ => {
                2.0 * xi * e2 * h1 * h1
                    / (3.0 * xi * xi * h1 * h1 + xi * e2 * h2 * h2 + h1 * h1 * e2 * a4 * a4)
            }
        }
    }

    fn inequalities(&self) -> [Inequality; 5] {
        let g = self.f.dsc;
        let (e2, h1, h2) = (self.eps * self.eps, g.h1, g.h2);
        let k12 = |k: f64| (k > 0.5).then(|| (0.0, (2.0 * k - 1.0) * e2 / 3.0));
        let (e1, a3, a4) = (self.b.e1_bar, self.b.alpha3, self.b.alpha4);
        [
            ("C2: k1", g.k1, true, k12(g.k1)),
            ("C2: k2", g.k2, true, k12(g.k2)),
            (
                "C2: k3",
                g.k3,
                true,
                quadratic_interval(3.0 * h2 * h2, -2.0 * g.k3 * h2 * h2 * e2, e1 * e1 * e2),
            ),
            (
                "C3: kappa1",
                g.kappa1,
                false,
                quadratic_interval(3.0, e2 * (h1 * h1 - 2.0 / g.kappa1), e2 * a3 * a3),
            ),
            (
                "C3: kappa2",
                g.kappa2,
                false,
                quadratic_interval(
                    3.0 * h1 * h1,
                    e2 * (h2 * h2 - 2.0 * h1 * h1 / g.kappa2),
                    h1 * h1 * e2 * a4 * a4,
                ),
            ),
        ]
        .map(|(name, gain, lower_bound, xi)| Inequality {
            name,
            gain,
            lower_bound,
            xi,
        })
    }

    /// The xi most favourable to inequality `q` alone: k1, k2 as xi -> 0; k3, kappa1, kappa2 at
    /// the xi that extremises their bound (sqrt(3)-points of the quadratics above).
    fn best_xi(&self, q: &Inequality) -> f64 {
        let s3 = 3f64.sqrt();
        match q.name {
            "C2: k3" => self.b.e1_bar * self.eps / (s3 * self.f.dsc.h2),
            "C3: kappa1" => self.eps * self.b.alpha3 / s3,
            "C3: kappa2" => self.eps * self.b.alpha4 / s3,
            _ => 0.0,
        }
    }
}

fn interval_text(xi: XiInterval) -> String {
    match xi {
        Some((lo, hi)) => format!("holds for xi in [{lo:.3e}, {hi:.3e}]"),
        None => "holds for no xi > 0".into(),
    }
}

/// delta, eps, C1, C1 with e_i(0), C2 (k1, k2, k3), C3 (kappa1, kappa2) and the common xi.
pub fn conditions(input: &DesignInput, bounds: &[Bounds]) -> Vec<Condition> {
    let mut out = vec![objectives(input)];
    let pairs: Vec<_> = input.followers.iter().zip(bounds).collect();
    out.push(Condition::worst_of(
        pairs.iter().map(|(f, _)| c1(input, f)).collect(),
    ));
    out.push(Condition::worst_of(
        pairs.iter().map(|(f, _)| c1_with_e0(input, f)).collect(),
    ));
    let per: Vec<Vec<(Condition, f64)>> = pairs
        .iter()
        .map(|(f, b)| gain_conditions(input, f, b))
        .collect();
    for k in 0..per[0].len() {
        out.push(Condition::worst_of(
            per.iter().map(|p| p[k].clone()).collect(),
        ));
    }
    out
}

fn objectives(input: &DesignInput) -> Condition {
    let (delta, eps, r) = (input.delta, input.eps, input.min_spacing);
    let margin = (r - delta).min(delta - eps).min(eps);
    Condition {
        name: "Theorem 1: delta, eps".into(),
        value: delta,
        requires: format!("0 < eps = {eps} <= delta < min r_i = {r} m"),
        margin,
        holds: eps > 0.0 && eps <= delta && delta < r,
        follower: None,
        per_follower_margin: vec![],
        note: "objectives.delta_m, objectives.eps_m, platoon.spacing_m".into(),
    }
}

/// v_d,i(0) = v_{i-1}(0) - v_i(0).
fn v_d0(f: &FollowerCase) -> f64 {
    f.preceding_initial[1] - f.initial[1]
}

fn c1(input: &DesignInput, f: &FollowerCase) -> (Condition, f64) {
    let (h1, h2, k2) = (f.dsc.h1, f.dsc.h2, f.dsc.k2);
    let (vd, a) = (v_d0(f), f.initial[2]);
    let value = vd * vd / (h1 * h1) + (a - k2 * vd).powi(2) / (h2 * h2);
    let note = format!(
        "v_d(0) = {vd} m/s, a(0) = {a} m/s^2 from platoon.initial_speed_mps/initial_accel_mps2"
    );
    let lhs = "v_d(0)^2/h1^2 + (a(0) - k2 v_d(0))^2/h2^2";
    within_delta_squared(input, f, "C1", lhs, value, note)
}

fn c1_with_e0(input: &DesignInput, f: &FollowerCase) -> (Condition, f64) {
    let g = f.dsc;
    let (vd, a, e) = (v_d0(f), f.initial[2], f.e0);
    // z_1(0), z_2(0) from eqs. z_1i-alpha_2i with eta(0) = 0 (proof of Theorem 1)
    let z1 = (-vd - g.k1 * e) / g.h1;
    let z2 = (a - g.k2 * vd - (g.k1 * g.k2 + g.h1 * g.h1) * e) / g.h2;
    let value = e * e + z1 * z1 + z2 * z2;
    let note = format!("e(0) = {e:.3} m from platoon.initial_position_m and spacing_m");
    let lhs = "2 V_i(0) = e(0)^2 + z1(0)^2 + z2(0)^2";
    within_delta_squared(input, f, "C1 with e_i(0)", lhs, value, note)
}

/// Follower `f`'s condition `lhs` = `value` <= delta^2, scored by its margin over delta^2.
fn within_delta_squared(
    input: &DesignInput,
    f: &FollowerCase,
    name: &str,
    lhs: &str,
    value: f64,
    note: String,
) -> (Condition, f64) {
    let d2 = input.delta * input.delta;
    let c = Condition {
        name: name.into(),
        value,
        requires: format!("{lhs} <= delta^2 = {d2}"),
        margin: d2 - value,
        holds: value <= d2,
        follower: Some(f.index),
        per_follower_margin: vec![],
        note,
    };
    (c, (d2 - value) / d2)
}

/// C2's and C3's five inequalities, each at its own most favourable xi (so each fails only if no
/// xi > 0 meets it), then whether one xi meets them all.
fn gain_conditions(input: &DesignInput, f: &FollowerCase, b: &Bounds) -> Vec<(Condition, f64)> {
    let g = Gains {
        f,
        b,
        eps: input.eps,
    };
    let all = g.inequalities();
    let mut out: Vec<(Condition, f64)> = all
        .iter()
        .map(|q| {
            let xi = g.best_xi(q);
            let bound = g.bound(q.name, xi);
            let (op, margin, score) = if q.lower_bound {
                (">=", q.gain - bound, 1.0 - bound / q.gain)
            } else {
                ("<=", bound - q.gain, 1.0 - q.gain / bound)
            };
            let c = Condition {
                name: q.name.into(),
                value: q.gain,
                requires: format!(
                    "{op} {bound:.4e} = {} at xi = {xi:.3e}; {}",
                    best_bound_formula(q.name),
                    interval_text(q.xi)
                ),
                margin,
                holds: q.xi.is_some(),
                follower: Some(f.index),
                per_follower_margin: vec![],
                note: format!(
                    "e1bar = {:.4e}, alpha3 = {:.4e}, alpha4 = {:.4e}",
                    b.e1_bar, b.alpha3, b.alpha4
                ),
            };
            (c, score)
        })
        .collect();
    out.push(common_xi(f, &all));
    out
}

/// The bound of an inequality at its most favourable xi, as a formula.
fn best_bound_formula(name: &str) -> &'static str {
    match name {
        "C2: k3" => {
            "min over xi of (3 xi^2 h2^2 + e1bar^2 eps^2)/(2 h2^2 eps^2 xi) = sqrt(3) e1bar/(h2 eps)"
        }
        "C3: kappa1" => "max over xi of 2 xi eps^2/(3 xi^2 + xi eps^2 h1^2 + eps^2 alpha3^2)",
        "C3: kappa2" => {
            "max over xi of 2 xi eps^2 h1^2/(3 xi^2 h1^2 + xi eps^2 h2^2 + h1^2 eps^2 alpha4^2)"
        }
        _ => "inf over xi > 0 of (3 xi + eps^2)/(2 eps^2)",
    }
}

/// Whether the five xi intervals share a point: value sqrt(max lo * min hi), margin log10(min hi / max lo).
fn common_xi(f: &FollowerCase, all: &[Inequality; 5]) -> (Condition, f64) {
    let empty: Vec<&str> = all
        .iter()
        .filter(|q| q.xi.is_none())
        .map(|q| q.name)
        .collect();
    let ends = all.iter().filter_map(|q| q.xi);
    let lo = ends.clone().map(|x| x.0).fold(0.0, f64::max);
    let hi = ends.map(|x| x.1).fold(f64::INFINITY, f64::min);
    let (value, margin, requires) = if empty.is_empty() {
        (
            (lo * hi).sqrt(),
            (hi / lo).log10(),
            format!(
                "largest lower end {lo:.3e} <= smallest upper end {hi:.3e} (margin in decades)"
            ),
        )
    } else {
        (
            f64::NAN,
            f64::NAN,
            format!("every interval non-empty; empty: {}", empty.join(", ")),
        )
    };
    let holds = intersect(&all.map(|q| q.xi)).is_some();
    let c = Condition {
        name: "C2-C3: one xi".into(),
        value,
        requires,
        margin,
        holds,
        follower: Some(f.index),
        per_follower_margin: vec![],
        note: "xi_i is the proof's free constant (Theorem 1, C2); one xi_i per follower".into(),
    };
    (c, if holds { margin } else { -1.0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadratic_interval_by_hand() {
        // (xi - 1)(xi - 4) = xi^2 - 5 xi + 4 <= 0 on [1, 4].
        let (lo, hi) = quadratic_interval(1.0, -5.0, 4.0).unwrap();
        assert!((lo - 1.0).abs() < 1e-12 && (hi - 4.0).abs() < 1e-12);
        // xi^2 + xi + 1 > 0 everywhere; xi^2 - xi + 1 has no real root.
        assert_eq!(quadratic_interval(1.0, 1.0, 1.0), None);
        assert_eq!(quadratic_interval(1.0, -1.0, 1.0), None);
    }

    #[test]
    fn intersection_of_intervals() {
        let a = Some((0.0, 3.0));
        assert_eq!(intersect(&[a, Some((1.0, 4.0))]), Some((1.0, 3.0)));
        assert_eq!(intersect(&[a, Some((3.5, 4.0))]), None);
        assert_eq!(intersect(&[a, None]), None);
    }
}
