//! Desired-acceleration laws (ACC, PATH CACC, Ploeg) behind one controller that turns their output
//! into a traction force through the lower-level step. Pure: no I/O, no clock.

use super::acc::Acc;
use super::degraded_cacc::DegradedCacc;
use super::lower_level::NominalVehicle;
use super::message::{Command, CommandStatus, Inbox, Measurement, Mode, V2vAccel, V2vUse};
use super::path_cacc::PathCacc;
use super::ploeg::Ploeg;
use super::spacing::SpacingPolicy;

/// The upper-level laws a scenario can name.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum UpperLaw {
    Acc(Acc),
    PathCacc(PathCacc),
    Ploeg(Ploeg),
    DegradedCacc(DegradedCacc),
}

impl UpperLaw {
    /// Which broadcasts the law reads.
    pub fn v2v_use(&self) -> V2vUse {
        match self {
            UpperLaw::Acc(_) => V2vUse::None,
            UpperLaw::PathCacc(_) => V2vUse::PredecessorAndLeader,
            UpperLaw::Ploeg(_) | UpperLaw::DegradedCacc(_) => V2vUse::Predecessor,
        }
    }

    /// The law's spacing policy.
    pub fn spacing(&self) -> SpacingPolicy {
        match self {
            UpperLaw::Acc(l) => SpacingPolicy::ConstantTimeGap {
                standstill_gap_m: l.params.standstill_gap_m,
                time_gap_s: l.params.time_gap_s,
            },
            UpperLaw::PathCacc(l) => SpacingPolicy::ConstantSpacing {
                desired_gap_m: l.params().desired_gap_m,
            },
            UpperLaw::Ploeg(l) => SpacingPolicy::ConstantTimeGap {
                standstill_gap_m: l.params.standstill_gap_m,
                time_gap_s: l.params.time_gap_s,
            },
            UpperLaw::DegradedCacc(l) => SpacingPolicy::ConstantTimeGap {
                standstill_gap_m: l.params.ploeg.standstill_gap_m,
                time_gap_s: l.params.ploeg.time_gap_s,
            },
        }
    }

    /// After the supervisor lowered the command: an integrating law (Ploeg, degraded CACC)
    /// carries on from the acceleration `accel_mps2` that acts, not from its own.
    pub fn carry_accel(&mut self, accel_mps2: f64) {
        match self {
            UpperLaw::Ploeg(l) => l.desired_accel_mps2 = accel_mps2,
            UpperLaw::DegradedCacc(l) => l.ploeg.desired_accel_mps2 = accel_mps2,
            UpperLaw::Acc(_) | UpperLaw::PathCacc(_) => {}
        }
    }

    /// The law's mode, for laws that have one.
    fn mode(&self) -> Option<Mode> {
        match self {
            UpperLaw::DegradedCacc(l) => Some(l.mode),
            UpperLaw::Acc(_) | UpperLaw::PathCacc(_) | UpperLaw::Ploeg(_) => None,
        }
    }

    /// The desired acceleration for this step, m/s^2, or the status to hold with when a broadcast is missing.
    fn desired_accel(
        &mut self,
        m: &Measurement,
        inbox: &Inbox,
        dt_s: f64,
        v2v_accel: V2vAccel,
    ) -> Result<f64, CommandStatus> {
        let missing = CommandStatus::HeldNoV2v;
        match self {
            UpperLaw::Acc(l) => {
                Ok(l.desired_accel_mps2(m.speed_mps, m.preceding_speed_mps, m.gap_m))
            }
            UpperLaw::PathCacc(l) => {
                let (p, ld) = (
                    inbox.predecessor.ok_or(missing)?,
                    inbox.leader.ok_or(missing)?,
                );
                // As SUMO's CC model: broadcast speeds and the accelerations `ccca` selects.
                Ok(l.desired_accel_mps2(
                    m.speed_mps,
                    p.speed_mps,
                    p.accel_for(v2v_accel),
                    ld.speed_mps,
                    ld.accel_for(v2v_accel),
                    m.gap_m,
                ))
            }
            UpperLaw::Ploeg(l) => {
                let p = inbox.predecessor.ok_or(missing)?;
                Ok(l.step(
                    m.speed_mps,
                    m.accel_mps2,
                    m.preceding_speed_mps,
                    p.accel_for(v2v_accel),
                    m.gap_m,
                    dt_s,
                ))
            }
            UpperLaw::DegradedCacc(l) => Ok(l.desired_accel_mps2(m, inbox, dt_s, v2v_accel)),
        }
    }
}

/// An upper-level law with the lower-level step: desired acceleration to force on the nominal vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AccelLaw<L> {
    pub law: L,
    pub vehicle: NominalVehicle,
    /// Control period, s.
    pub dt_s: f64,
    /// Which broadcast acceleration the V2V laws feed forward.
    pub v2v_accel: V2vAccel,
    last: Command,
}

impl AccelLaw<UpperLaw> {
    /// A controller holding zero acceleration until its first valid input.
    pub fn new(law: UpperLaw, vehicle: NominalVehicle, dt_s: f64) -> Self {
        Self {
            law,
            vehicle,
            dt_s,
            v2v_accel: V2vAccel::Desired,
            last: Command::INITIAL,
        }
    }

    /// The same controller feeding forward the broadcast acceleration `which`.
    pub fn with_v2v_accel(self, which: V2vAccel) -> Self {
        Self {
            v2v_accel: which,
            ..self
        }
    }

    /// One control period. A non-finite input or result, or a missing broadcast, leaves the state
    /// untouched and holds the last command. PATH CACC and Ploeg use the latest broadcast held,
    /// whatever its age (as Plexe's do); degraded CACC switches on its age.
    pub fn step(&mut self, m: &Measurement, inbox: &Inbox) -> Command {
        let e = self.law.spacing().error_m(m.gap_m, m.speed_mps);
        let hold = |last: &Command, status| Command::held(last, m.seq, e, status);
        let readable = inbox.predecessor.is_none_or(|p| p.is_finite())
            && inbox.leader.is_none_or(|l| l.is_finite());
        if !m.is_finite() || !readable {
            return hold(&self.last, CommandStatus::HeldBadInput);
        }
        let saved = self.law;
        let a_des = match self.law.desired_accel(m, inbox, self.dt_s, self.v2v_accel) {
            Ok(a) => a,
            Err(status) => return hold(&self.last, status),
        };
        let force_n = self.vehicle.force_n(a_des, m.speed_mps);
        if !(a_des.is_finite() && force_n.is_finite()) {
            self.law = saved;
            return hold(&self.last, CommandStatus::HeldBadInput);
        }
        self.last = Command {
            mode: self.law.mode(),
            ..Command::computed(m.seq, force_n, a_des, e)
        };
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::message::{Missing, V2v};

    #[test]
    fn path_cacc_feeds_forward_the_acceleration_v2v_accel_names() {
        let m = Measurement {
            seq: 1,
            time_s: 0.1,
            speed_mps: 10.0,
            accel_mps2: 0.0,
            preceding_speed_mps: 10.0,
            gap_m: 8.0,
            missing: Missing::NONE,
        };
        let b = |vehicle, accel_mps2, desired_accel_mps2| V2v {
            vehicle,
            seq: 0,
            speed_mps: 10.0,
            accel_mps2,
            desired_accel_mps2,
        };
        let inbox = Inbox {
            predecessor: Some(b(1, 0.2, 0.6)),
            leader: Some(b(0, 0.4, 1.0)),
        };
        let vehicle = NominalVehicle {
            mass_kg: 1500.0,
            air_drag_kg_per_m: 0.0,
            rolling_resistance: 0.0,
        };
        let law = UpperLaw::PathCacc(PathCacc::new(crate::path_cacc::PathCaccParams {
            desired_gap_m: 8.0,
            ..Default::default()
        }));
        let a = |which| {
            AccelLaw::new(law, vehicle, 0.1)
                .with_v2v_accel(which)
                .step(&m, &inbox)
                .desired_accel_mps2
        };
        // At spacing with equal speeds only the feed-forward acts: 0.5 a_p + 0.5 a_l.
        assert!((a(V2vAccel::Desired) - 0.8).abs() < 1e-12);
        assert!((a(V2vAccel::Measured) - 0.3).abs() < 1e-12);
    }
}
