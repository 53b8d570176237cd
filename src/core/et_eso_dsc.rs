//! The paper's control law for one follower: the event-triggered ESO (eqs. ESO, ET1, ET2)
//! feeding the modified dynamic-surface controller (eq. u_i). On-board inputs only.

use super::dsc::{Dsc, DscGains};
use super::eso::{EsoGains, EtEso};
use super::lower_level::NominalVehicle;
use super::message::{Command, CommandStatus, Measurement};

/// Event-triggered ESO plus dynamic-surface control.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EtEsoDsc {
    pub eso: EtEso,
    pub dsc: Dsc,
    /// r_i minus the preceding vehicle's length: the bumper-to-bumper gap at e_i = 0, m.
    pub desired_gap_m: f64,
    /// Expresses the force as a desired acceleration for the V2V broadcast.
    pub vehicle: NominalVehicle,
    last: Command,
}

impl EtEsoDsc {
    /// A controller at rest, with s(0) = 0 and filters initialised on the first sample.
    pub fn new(eso: EsoGains, dsc: DscGains, desired_gap_m: f64, vehicle: NominalVehicle) -> Self {
        Self {
            eso: EtEso::new(eso),
            dsc: Dsc::new(dsc),
            desired_gap_m,
            vehicle,
            last: Command::INITIAL,
        }
    }

    /// One control period. A non-finite input or result leaves the state untouched and holds the last force.
    pub fn step(&mut self, m: &Measurement) -> Command {
        let mut next = *self;
        let e = m.gap_m - self.desired_gap_m; // eq. be_i
        let a = m.accel_mps2;
        let q_hat = next.eso.q_hat(a);
        let u = next
            .dsc
            .control(e, m.speed_mps, a, m.preceding_speed_mps, q_hat);
        let triggered = next.eso.sample_input(u);
        next.eso.advance(a);
        let a_des = self.vehicle.accel_equivalent_mps2(u, m.speed_mps);
        let finite = m.is_finite()
            && [u, a_des, q_hat, next.eso.s, next.dsc.beta1, next.dsc.beta2]
                .iter()
                .all(|x| x.is_finite());
        if !finite {
            return Command::held(&self.last, m.seq, e, CommandStatus::HeldBadInput);
        }
        next.last = Command {
            unmodelled_estimate_mps3: Some(q_hat),
            triggered,
            ..Command::computed(m.seq, u, a_des, e)
        };
        *self = next;
        self.last
    }
}
