//! Lemma 1 (the event-triggered ESO's error bound) and the inter-event time of the proof of
//! Theorem 1 (Zeno exclusion), per follower. Pure.

use super::bounds::Bounds;
use super::{Condition, DesignInput, FollowerCase};

/// l_min = (c1 + c2 e1bar) / ((1 - cb) e1bar): Lemma 1 needs l > l_min (infinite when cb >= 1).
pub fn l_min(b: &Bounds) -> f64 {
    if b.cb_bar >= 1.0 {
        return f64::INFINITY;
    }
    (b.c1 + b.c2 * b.e1_bar) / ((1.0 - b.cb_bar) * b.e1_bar)
}

/// M_max = [e1bar (l - c2 - cb l) - c1] / (l b_hat (1 + cb)), the largest admissible trigger
/// threshold (Lemma 1, parenthesis balanced as in NOTES.md), N.
pub fn m_max(f: &FollowerCase, b: &Bounds) -> f64 {
    let (l, b_hat) = (f.eso.l, f.eso.b_hat);
    (b.e1_bar * (l - b.c2 - b.cb_bar * l) - b.c1) / (l * b_hat * (1.0 + b.cb_bar))
}

/// Whether the threshold M satisfies Lemma 1: 0 < M <= M_max.
pub fn threshold_holds(f: &FollowerCase, b: &Bounds) -> bool {
    let m = f.eso.m_threshold;
    m > 0.0 && m <= m_max(f, b)
}

/// t_{k+1} - t_k > M / (l M + B) (end of the proof of Theorem 1), s; None unless Lemma 1's
/// threshold condition holds, since B rests on |e_1| <= e1bar.
pub fn min_inter_event_s(f: &FollowerCase, b: &Bounds) -> Option<f64> {
    let (l, m) = (f.eso.l, f.eso.m_threshold);
    threshold_holds(f, b).then(|| m / (l * m + b.big_b))
}

/// Lemma 1's conditions and the inter-event bound, each at its worst follower.
pub fn conditions(input: &DesignInput, bounds: &[Bounds]) -> Vec<Condition> {
    let pairs: Vec<_> = input.followers.iter().zip(bounds).collect();
    let each = |make: &dyn Fn(&FollowerCase, &Bounds) -> (Condition, f64)| {
        Condition::worst_of(pairs.iter().map(|(f, b)| make(f, b)).collect())
    };
    vec![
        each(&b_hat_range),
        each(&observer_gain),
        each(&threshold),
        each(&|f, b| inter_event(f, b, input.control_period_s)),
    ]
}

fn b_hat_range(f: &FollowerCase, b: &Bounds) -> (Condition, f64) {
    let (lo, hi, b_hat) = (b.b_lo.max(0.5 * b.b_hi), b.b_hi, f.eso.b_hat);
    let margin = (b_hat - lo).min(hi - b_hat);
    let holds = b_hat > lo && b_hat <= hi;
    let c = Condition {
        name: "Lemma 1: b_hat range".into(),
        value: b_hat,
        requires: format!("max{{b_lo, b_hi/2}} = {lo:.4e} < b_hat <= b_hi = {hi:.4e}"),
        margin,
        holds,
        follower: Some(f.index),
        per_follower_margin: vec![],
        note: format!(
            "b = 1/(m tau) over [vehicles] mass_kg x inertial_delay_s; gives cb = {:.4}",
            b.cb_bar
        ),
    };
    (c, margin / b_hat)
}

fn observer_gain(f: &FollowerCase, b: &Bounds) -> (Condition, f64) {
    let (l, need) = (f.eso.l, l_min(b));
    let c = Condition {
        name: "Lemma 1: l bound".into(),
        value: l,
        requires: format!(
            "l > (c1 + c2 e1bar)/((1 - cb) e1bar) = {need:.4e} (c1 = {:.4e}, c2 = {:.4e}, e1bar = {:.4e})",
            b.c1, b.c2, b.e1_bar
        ),
        margin: l - need,
        holds: l > need,
        follower: Some(f.index),
        per_follower_margin: vec![],
        note: "c1, c2 from the |q'| bound in the proof of Theorem 1, on Omega".into(),
    };
    (c, (l - need) / need)
}

fn threshold(f: &FollowerCase, b: &Bounds) -> (Condition, f64) {
    let (m, top) = (f.eso.m_threshold, m_max(f, b));
    let margin = top - m;
    let c = Condition {
        name: "Lemma 1: M bound".into(),
        value: top,
        requires: format!("M_max > 0 and M = {m} N <= M_max"),
        margin,
        holds: threshold_holds(f, b),
        follower: Some(f.index),
        per_follower_margin: vec![],
        note: "M_max = [e1bar (l - c2 - cb l) - c1]/(l b_hat (1 + cb)), N".into(),
    };
    // Margins in N compare across followers; M = 0 (time-triggered) fails outright.
    (c, if m <= 0.0 { f64::NEG_INFINITY } else { margin })
}

fn inter_event(f: &FollowerCase, b: &Bounds, t: f64) -> (Condition, f64) {
    let bound = min_inter_event_s(f, b);
    let (l, m) = (f.eso.l, f.eso.m_threshold);
    let value = m / (l * m + b.big_b);
    let c = Condition {
        name: "Lemma 1: inter-event time".into(),
        value,
        requires: format!(
            "M/(l M + B) > 0 with B = {:.4e} N/s, valid when the M bound holds \
             (a trigger checked every T = {t} s is at least T apart anyway)",
            b.big_b
        ),
        margin: bound.unwrap_or(f64::NAN),
        holds: bound.is_some(),
        follower: Some(f.index),
        per_follower_margin: vec![],
        note: "t_{k+1} - t_k > M/(l M + B), eq. absdu_i and the proof's last paragraph, s".into(),
    };
    (c, bound.unwrap_or(-1.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::dsc::DscGains;
    use crate::core::eso::EsoGains;
    use crate::core::plant::State;

    fn case(m_threshold: f64) -> FollowerCase {
        let t = 1e-3;
        FollowerCase {
            index: 1,
            eso: EsoGains {
                l: 200.0,
                b_hat: 0.002,
                m_threshold,
                t,
                discretisation: Default::default(),
            },
            dsc: DscGains {
                k1: 1.0,
                k2: 1.0,
                k3: 10.0,
                kappa1: 0.1,
                kappa2: 0.1,
                h1: 1.0,
                h2: 1.0,
                b_hat: 0.002,
                t,
                discretisation: Default::default(),
            },
            actuator: Default::default(),
            initial: State::zeros(),
            preceding_initial: State::zeros(),
            e0: 0.0,
            u0: 0.0,
            q_hat0: 0.0,
        }
    }

    fn bounds() -> Bounds {
        Bounds {
            follower: 1,
            b_lo: 0.001,
            b_hi: 0.003,
            cb_bar: 0.5,
            sigma1: 0.0,
            sigma2: 0.0,
            e1_bar: 100.0,
            v_bar: 0.0,
            a_bar: 0.0,
            a_prev_bar: 0.0,
            alpha3: 0.0,
            alpha4: 0.0,
            c1: 1000.0,
            c2: 10.0,
            big_b: 1e6,
        }
    }

    #[test]
    fn lemma_1_figures_by_hand() {
        // l_min = (1000 + 10*100)/(0.5*100) = 40;
        // M_max = [100 (200 - 10 - 0.5*200) - 1000]/(200*0.002*1.5) = 8000/0.6;
        // M = 1000: t_min = 1000/(200*1000 + 1e6) = 1/1200 s.
        let (f, b) = (case(1000.0), bounds());
        assert!((l_min(&b) - 40.0).abs() < 1e-12);
        assert!((m_max(&f, &b) - 8000.0 / 0.6).abs() < 1e-9);
        let t = min_inter_event_s(&f, &b).expect("M <= M_max");
        assert!((t - 1.0 / 1200.0).abs() < 1e-15);
    }

    #[test]
    fn no_inter_event_bound_above_m_max_or_at_m_zero() {
        assert_eq!(min_inter_event_s(&case(14_000.0), &bounds()), None);
        assert_eq!(min_inter_event_s(&case(0.0), &bounds()), None);
    }
}
