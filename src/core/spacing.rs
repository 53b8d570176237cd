//! Spacing policies: the bumper-to-bumper gap a law aims for, and the error it acts on.

/// The desired gap of a follower.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpacingPolicy {
    /// A fixed gap: r_i minus the predecessor's length (the paper's eq. be_i).
    ConstantSpacing { desired_gap_m: f64 },
    /// A standstill gap plus a time gap times the own speed.
    ConstantTimeGap {
        standstill_gap_m: f64,
        time_gap_s: f64,
    },
}

impl SpacingPolicy {
    /// The desired bumper-to-bumper gap at own speed `speed_mps`, m.
    pub fn desired_gap_m(&self, speed_mps: f64) -> f64 {
        match *self {
            SpacingPolicy::ConstantSpacing { desired_gap_m } => desired_gap_m,
            SpacingPolicy::ConstantTimeGap {
                standstill_gap_m,
                time_gap_s,
            } => standstill_gap_m + time_gap_s * speed_mps,
        }
    }

    /// Gap minus desired gap, m: positive when the follower is too far back.
    pub fn error_m(&self, gap_m: f64, speed_mps: f64) -> f64 {
        gap_m - self.desired_gap_m(speed_mps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_by_hand() {
        let c = SpacingPolicy::ConstantSpacing { desired_gap_m: 4.0 };
        assert_eq!(c.error_m(5.5, 30.0), 1.5);
        let h = SpacingPolicy::ConstantTimeGap {
            standstill_gap_m: 2.0,
            time_gap_s: 0.5,
        };
        // 2 + 0.5 * 10 = 7 m desired; 6 m measured.
        assert_eq!(h.error_m(6.0, 10.0), -1.0);
    }
}
