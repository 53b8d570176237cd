//! The paper's linear comparison law (eq. su_i): u = kp e + kv v_d + ka a_{i-1} + kd a_i.
//! It needs a_{i-1}, which only V2V communication supplies.

use super::message::{Command, CommandStatus, Measurement, V2v};

/// Gains of eq. su_i.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearGains {
    pub kp: f64,
    pub kv: f64,
    pub ka: f64,
    pub kd: f64,
}

/// The linear baseline for one follower.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linear {
    pub gains: LinearGains,
    /// r_i minus the preceding vehicle's length, m.
    pub desired_gap_m: f64,
    last_force_n: f64,
}

impl Linear {
    /// A controller holding zero force until its first valid input.
    pub fn new(gains: LinearGains, desired_gap_m: f64) -> Self {
        Self {
            gains,
            desired_gap_m,
            last_force_n: 0.0,
        }
    }

    /// eq. su_i. Without a finite V2V a_{i-1} of the same step, the last force is held.
    pub fn step(&mut self, m: &Measurement, v2v: Option<&V2v>) -> Command {
        let LinearGains { kp, kv, ka, kd } = self.gains;
        let u = v2v.filter(|c| c.seq == m.seq).map(|c| {
            let e = m.gap_m - self.desired_gap_m;
            let v_d = m.preceding_speed_mps - m.speed_mps;
            kp * e + kv * v_d + ka * c.accel_mps2 + kd * m.accel_mps2
        });
        let (force_n, status) = match u {
            Some(u) if u.is_finite() && m.is_finite() => {
                self.last_force_n = u;
                (u, CommandStatus::Ok)
            }
            _ => (self.last_force_n, CommandStatus::HeldBadInput),
        };
        Command {
            seq: m.seq,
            force_n,
            unmodelled_estimate_mps3: None,
            triggered: false,
            status,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn law_by_hand_and_missing_v2v_holds() {
        let gains = LinearGains {
            kp: 2000.0,
            kv: 4000.0,
            ka: 2000.0,
            kd: 100.0,
        };
        let mut c = Linear::new(gains, 4.0);
        let m = Measurement {
            seq: 3,
            time_s: 0.003,
            speed_mps: 10.0,
            accel_mps2: 0.5,
            preceding_speed_mps: 10.5,
            gap_m: 5.0,
        };
        // 2000*1 + 4000*0.5 + 2000*(-1) + 100*0.5 = 2050
        let cmd = c.step(
            &m,
            Some(&V2v {
                seq: 3,
                accel_mps2: -1.0,
            }),
        );
        assert_eq!(cmd.force_n, 2050.0);
        assert_eq!(cmd.status, CommandStatus::Ok);
        let stale = c.step(
            &m,
            Some(&V2v {
                seq: 2,
                accel_mps2: 9.0,
            }),
        );
        assert_eq!(
            (stale.force_n, stale.status),
            (2050.0, CommandStatus::HeldBadInput)
        );
    }
}
