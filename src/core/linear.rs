//! The paper's linear comparison law (eq. su_i): u = kp e + kv v_d + ka a_{i-1} + kd a_i.
//! It needs a_{i-1}, which only V2V communication supplies.

use super::lower_level::NominalVehicle;
use super::message::{Command, CommandStatus, Inbox, Measurement};

/// Gains of eq. su_i.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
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
    /// Expresses the force as a desired acceleration for the V2V broadcast.
    pub vehicle: NominalVehicle,
    last: Command,
}

impl Linear {
    /// A controller holding zero force until its first valid input.
    pub fn new(gains: LinearGains, desired_gap_m: f64, vehicle: NominalVehicle) -> Self {
        Self {
            gains,
            desired_gap_m,
            vehicle,
            last: Command::INITIAL,
        }
    }

    /// eq. su_i with a_{i-1} from the predecessor's latest broadcast; without one the last force is held.
    pub fn step(&mut self, m: &Measurement, inbox: &Inbox) -> Command {
        let LinearGains { kp, kv, ka, kd } = self.gains;
        let e = m.gap_m - self.desired_gap_m; // eq. be_i
        let Some(pre) = inbox.predecessor else {
            return Command::held(&self.last, m.seq, e, CommandStatus::HeldNoV2v);
        };
        let v_d = m.preceding_speed_mps - m.speed_mps;
        let u = kp * e + kv * v_d + ka * pre.accel_mps2 + kd * m.accel_mps2;
        let a_des = self.vehicle.accel_equivalent_mps2(u, m.speed_mps);
        if !(u.is_finite() && a_des.is_finite() && m.is_finite()) {
            return Command::held(&self.last, m.seq, e, CommandStatus::HeldBadInput);
        }
        self.last = Command::computed(m.seq, u, a_des, e);
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::message::V2v;

    #[test]
    fn law_by_hand_and_missing_v2v_holds() {
        let gains = LinearGains {
            kp: 2000.0,
            kv: 4000.0,
            ka: 2000.0,
            kd: 100.0,
        };
        let vehicle = NominalVehicle {
            mass_kg: 1000.0,
            air_drag_kg_per_m: 0.0,
            rolling_resistance: 0.0,
        };
        let mut c = Linear::new(gains, 4.0, vehicle);
        let m = Measurement {
            seq: 3,
            time_s: 0.003,
            speed_mps: 10.0,
            accel_mps2: 0.5,
            preceding_speed_mps: 10.5,
            gap_m: 5.0,
            missing: crate::Missing::NONE,
        };
        let pre = V2v {
            vehicle: 0,
            seq: 2,
            speed_mps: 10.5,
            accel_mps2: -1.0,
            desired_accel_mps2: -1.0,
        };
        // 2000*1 + 4000*0.5 + 2000*(-1) + 100*0.5 = 2050 N, 2.05 m/s^2 on 1000 kg without resistance.
        let inbox = Inbox {
            predecessor: Some(pre),
            leader: None,
        };
        let cmd = c.step(&m, &inbox);
        assert_eq!((cmd.force_n, cmd.status), (2050.0, CommandStatus::Ok));
        assert_eq!((cmd.spacing_error_m, cmd.desired_accel_mps2), (1.0, 2.05));
        let held = c.step(&Measurement { seq: 4, ..m }, &Inbox::default());
        assert_eq!(
            (held.seq, held.force_n, held.status),
            (4, 2050.0, CommandStatus::HeldNoV2v)
        );
    }
}
