//! Series for figures, kept to a bounded number of points whatever the run's length: consecutive
//! samples are merged into buckets that keep their smallest and largest value, and the bucket size
//! doubles when the buckets are full. Pure.

use super::trace::TraceRow;

/// Buckets kept per series (each draws as at most two points).
pub const BUCKETS: usize = 2048;

#[derive(Clone, Copy, Debug, PartialEq)]
struct Bucket {
    lo: (f64, f64),
    hi: (f64, f64),
}

impl Bucket {
    fn add(&mut self, p: (f64, f64)) {
        // A non-finite value is kept, so that a figure can say it was not drawn.
        if p.1 < self.lo.1 {
            self.lo = p;
        }
        if p.1 > self.hi.1 || (!p.1.is_finite() && self.hi.1.is_finite()) {
            self.hi = p;
        }
    }

    fn merge(mut self, other: Bucket) -> Bucket {
        self.add(other.lo);
        self.add(other.hi);
        self
    }
}

/// A min/max-preserving decimated series of (time s, value) points.
#[derive(Clone, Debug, PartialEq)]
pub struct Decimated {
    per_bucket: u64,
    in_last: u64,
    buckets: Vec<Bucket>,
}

impl Default for Decimated {
    fn default() -> Self {
        Self {
            per_bucket: 1,
            in_last: 0,
            buckets: Vec::new(),
        }
    }
}

impl Decimated {
    /// Adds the next sample.
    pub fn push(&mut self, t: f64, v: f64) {
        if self.in_last > 0 && self.in_last < self.per_bucket {
            self.buckets.last_mut().expect("a bucket").add((t, v));
            self.in_last += 1;
            return;
        }
        if self.buckets.len() == BUCKETS {
            self.buckets = self
                .buckets
                .chunks(2)
                .map(|c| c[1..].iter().fold(c[0], |a, b| a.merge(*b)))
                .collect();
            self.per_bucket *= 2;
            // The last merged bucket is full: every bucket held per_bucket/2 samples.
        }
        self.buckets.push(Bucket {
            lo: (t, v),
            hi: (t, v),
        });
        self.in_last = 1;
    }

    /// The points to draw, in time order.
    pub fn points(&self) -> Vec<(f64, f64)> {
        let mut out = Vec::with_capacity(2 * self.buckets.len());
        for b in &self.buckets {
            let (a, c) = if b.lo.0 <= b.hi.0 {
                (b.lo, b.hi)
            } else {
                (b.hi, b.lo)
            };
            out.push(a);
            if c != a {
                out.push(c);
            }
        }
        out
    }
}

/// What the figures draw, per follower: e_i, the commanded and applied force, the acceleration
/// and the triggers for all, q and q_hat for `featured`.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSeries {
    pub spacing_error_m: Vec<Decimated>,
    pub force_n: Vec<Decimated>,
    /// The force the actuator gave the plant (the command's where there is no actuator model).
    pub applied_force_n: Vec<Decimated>,
    pub accel_mps2: Vec<Decimated>,
    /// 1 where the ESO triggered, 0 elsewhere; a bucket's largest point is its first trigger.
    pub triggered: Vec<Decimated>,
    /// The followers (from 1) whose q and q_hat are kept.
    pub featured: [usize; 2],
    pub q_mps3: [Decimated; 2],
    pub q_hat_mps3: [Decimated; 2],
    pub has_eso: bool,
    pub end_time_s: f64,
}

impl PlotSeries {
    /// Series for `n` followers; q and q_hat are kept for followers 1 and min(7, n).
    pub fn new(n: usize) -> Self {
        Self {
            spacing_error_m: vec![Decimated::default(); n],
            force_n: vec![Decimated::default(); n],
            applied_force_n: vec![Decimated::default(); n],
            accel_mps2: vec![Decimated::default(); n],
            triggered: vec![Decimated::default(); n],
            featured: [1, n.clamp(1, 7)],
            q_mps3: Default::default(),
            q_hat_mps3: Default::default(),
            has_eso: false,
            end_time_s: 0.0,
        }
    }

    /// Adds one trace row (leader rows and rows without a command are skipped).
    pub fn push(&mut self, r: &TraceRow) {
        let i = r.vehicle as usize;
        let (Some(e), Some(u)) = (r.spacing_error_m, r.force_n) else {
            return;
        };
        if i == 0 || i > self.spacing_error_m.len() || !r.present || r.gap_m.is_none() {
            return;
        }
        let t = r.time_s;
        self.end_time_s = self.end_time_s.max(t);
        self.spacing_error_m[i - 1].push(t, e);
        self.force_n[i - 1].push(t, u);
        self.applied_force_n[i - 1].push(t, r.applied_force_n.unwrap_or(u));
        self.accel_mps2[i - 1].push(t, r.accel_mps2);
        self.triggered[i - 1].push(t, f64::from(u8::from(r.triggered.unwrap_or(false))));
        self.has_eso |= r.q_hat_mps3.is_some();
        for (k, &f) in self.featured.iter().enumerate() {
            if f == i {
                if let Some(q) = r.q_mps3 {
                    self.q_mps3[k].push(t, q);
                }
                if let Some(q) = r.q_hat_mps3 {
                    self.q_hat_mps3[k].push(t, q);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_series_keeps_a_bounded_number_of_points_and_its_extremes() {
        let mut d = Decimated::default();
        let n = 1_000_003u64;
        for k in 0..n {
            let v = if k == 777_777 {
                50.0
            } else if k == 3 {
                -9.0
            } else {
                (k as f64 * 1e-3).sin()
            };
            d.push(k as f64, v);
        }
        let p = d.points();
        assert!(p.len() <= 2 * BUCKETS, "{} points", p.len());
        assert!(p.len() > BUCKETS / 2, "{} points", p.len());
        assert!(p.contains(&(777_777.0, 50.0)) && p.contains(&(3.0, -9.0)));
        assert!(p.windows(2).all(|w| w[0].0 < w[1].0), "in time order");
    }

    #[test]
    fn a_short_series_is_kept_whole() {
        let mut d = Decimated::default();
        for k in 0..10 {
            d.push(k as f64, k as f64);
        }
        assert_eq!(d.points().len(), 10);
    }
}
