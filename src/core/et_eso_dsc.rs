//! The paper's control law for one follower: the event-triggered ESO (eqs. ESO, ET1, ET2)
//! feeding the modified dynamic-surface controller (eq. u_i). On-board inputs only.
//!
//! Actuator-aware options (the paper's open problem, Section 6): the law may know its car's
//! nominal force limits and input delay of d periods. It then limits its own command, feeds the
//! observer and its trigger the force that acts on the plant at this step (the limited command of
//! d periods ago), and keeps the surfaces from winding up with the compensator of `anti_windup`.
//! With neither option the law is the paper's, operation for operation.

use super::anti_windup::{Compensator, ForceLimits};
use super::delay_line::DelayLine;
use super::dsc::{Dsc, DscGains};
use super::eso::{EsoGains, EtEso};
use super::lower_level::NominalVehicle;
use super::message::{Command, CommandStatus, Measurement};
use super::predictor::{self, Predicted};

/// What the law knows of its car's actuator.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActuatorModel {
    /// The law's own bounds on its force, with anti-windup; None: unlimited (the paper).
    pub limits: Option<ForceLimits>,
    /// d: a force acts on the plant this many control periods after it is issued.
    pub delay_periods: usize,
    /// The surface controller acts on the state predicted d periods ahead (`predictor`).
    pub predictor: bool,
}

/// Event-triggered ESO plus dynamic-surface control.
#[derive(Clone, Debug, PartialEq)]
pub struct EtEsoDsc {
    pub eso: EtEso,
    pub dsc: Dsc,
    /// r_i minus the preceding vehicle's length: the bumper-to-bumper gap at e_i = 0, m.
    pub desired_gap_m: f64,
    /// Expresses the force as a desired acceleration for the V2V broadcast.
    pub vehicle: NominalVehicle,
    pub limits: Option<ForceLimits>,
    /// xi_0, xi_1, xi_2 of the anti-windup compensation (zero without limits).
    pub compensator: Compensator,
    /// The limited forces issued in the last d periods.
    pub line: DelayLine,
    pub predictor: bool,
    last: Command,
}

impl EtEsoDsc {
    /// A controller at rest, with s(0) = 0 and filters initialised on the first sample.
    pub fn new(
        eso: EsoGains,
        dsc: DscGains,
        desired_gap_m: f64,
        vehicle: NominalVehicle,
        actuator: ActuatorModel,
    ) -> Self {
        Self {
            eso: EtEso::new(eso),
            dsc: Dsc::new(dsc),
            desired_gap_m,
            vehicle,
            limits: actuator.limits,
            compensator: Compensator::default(),
            line: DelayLine::new(actuator.delay_periods),
            predictor: actuator.predictor,
            last: Command::INITIAL,
        }
    }

    /// One control period. A non-finite input or result leaves the state untouched and holds the last force.
    pub fn step(&mut self, m: &Measurement) -> Command {
        self.step_within(m, None)
    }

    /// One control period under the safety supervisor's force ceiling `ceiling_n`, N (None: none).
    /// The observer, the delay line and the anti-windup see the supervised force, as they see the
    /// limited one.
    pub fn step_within(&mut self, m: &Measurement, ceiling_n: Option<f64>) -> Command {
        let (mut eso, mut dsc, mut xi) = (self.eso, self.dsc, self.compensator);
        let e = m.gap_m - self.desired_gap_m; // eq. be_i
        let a = m.accel_mps2;
        let q_hat = eso.q_hat(a);
        let x = self.surface_state(e, m, q_hat);
        let free = dsc.control(
            x.e,
            x.v,
            x.a,
            m.preceding_speed_mps,
            q_hat,
            [xi.xi0, xi.xi1],
        );
        let clamp = |f: f64| self.limits.map_or(f, |l| l.clamp(f));
        let limited = clamp(free);
        let supervised = ceiling_n.filter(|&c| c < limited);
        // The supervisor may ask for more braking than the law's own limit: the car has it.
        let u = supervised.unwrap_or(limited);
        let triggered = eso.sample_input(self.line.acting(u));
        eso.advance(a);
        if self.limits.is_some() || supervised.is_some() || xi != Compensator::default() {
            xi.advance(&dsc.gains, u - free);
        }
        let a_des = self.vehicle.accel_equivalent_mps2(u, m.speed_mps);
        let finite = m.is_finite()
            && xi.is_finite()
            && [u, a_des, q_hat, eso.s, dsc.beta1, dsc.beta2]
                .iter()
                .all(|x| x.is_finite());
        if !finite {
            return Command::held(&self.last, m.seq, e, CommandStatus::HeldBadInput);
        }
        (self.eso, self.dsc, self.compensator) = (eso, dsc, xi);
        self.line.push(u);
        self.last = Command {
            unmodelled_estimate_mps3: Some(q_hat),
            triggered,
            ..Command::computed(m.seq, limited, a_des, e)
        }
        .supervised(u, a_des);
        self.last
    }

    /// (e, v, a) as measured, or d periods ahead with the predictor.
    fn surface_state(&self, e: f64, m: &Measurement, q_hat: f64) -> Predicted {
        let now = Predicted {
            e,
            v: m.speed_mps,
            a: m.accel_mps2,
        };
        if !self.predictor {
            return now;
        }
        let g = &self.eso.gains;
        predictor::ahead(
            now,
            m.preceding_speed_mps,
            q_hat,
            g.b_hat,
            g.t,
            self.line.pending(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretisation::Discretisation;
    use crate::dsc::PAPER_GAINS;
    use crate::message::Missing;

    const ESO: EsoGains = EsoGains {
        l: 1200.0,
        b_hat: 0.003,
        m_threshold: 0.0,
        t: 1e-3,
        discretisation: Discretisation::ForwardEuler,
    };
    const DSC: DscGains = PAPER_GAINS;
    const LIMITS: ForceLimits = ForceLimits {
        max_traction_n: 6000.0,
        max_braking_n: 12000.0,
    };

    fn law(actuator: ActuatorModel) -> EtEsoDsc {
        EtEsoDsc::new(ESO, DSC, 4.0, NominalVehicle::pure_lag(1500.0), actuator)
    }

    fn measurement(seq: u64, gap_m: f64) -> Measurement {
        Measurement {
            seq,
            time_s: seq as f64 * 1e-3,
            speed_mps: 10.0,
            accel_mps2: 0.0,
            preceding_speed_mps: 10.5,
            gap_m,
            missing: Missing::NONE,
        }
    }

    #[test]
    fn limits_bound_the_command_and_the_compensator_takes_the_excess() {
        let mut c = law(ActuatorModel {
            limits: Some(LIMITS),
            ..ActuatorModel::default()
        });
        let mut paper = law(ActuatorModel::default());
        // 1.5 m too far: the paper's law asks for far more than 6 kN.
        let first = c.step(&measurement(0, 5.5));
        assert!(paper.step(&measurement(0, 5.5)).force_n > 1e5);
        assert_eq!(first.force_n, 6000.0);
        assert_eq!(
            c.eso.gamma, 6000.0,
            "the observer must see the limited force"
        );
        assert!(c.compensator.xi2 < 0.0, "{:?}", c.compensator);
        for k in 1..2000 {
            let u = c.step(&measurement(k, 5.5)).force_n;
            assert!((-12000.0..=6000.0).contains(&u));
        }
    }

    #[test]
    fn the_observer_sees_the_force_of_d_periods_ago() {
        let mut c = law(ActuatorModel {
            limits: Some(LIMITS),
            delay_periods: 3,
            predictor: false,
        });
        let issued: Vec<f64> = (0..6)
            .map(|k| c.step(&measurement(k, 4.0 + 0.1 * k as f64)).force_n)
            .collect();
        // After step 5 the acting force is the one issued at step 2.
        assert_eq!(c.eso.gamma, issued[2]);
        assert_eq!(c.line.pending().collect::<Vec<_>>(), issued[3..]);
    }

    #[test]
    fn the_observer_and_the_anti_windup_take_the_supervised_force() {
        let mut c = law(ActuatorModel {
            limits: Some(LIMITS),
            ..ActuatorModel::default()
        });
        // 1.5 m too far: the law asks for its 6 kN, the supervisor allows -2 kN.
        let first = c.step_within(&measurement(0, 5.5), Some(-2000.0));
        assert_eq!(first.force_n, -2000.0);
        assert_eq!(first.supervised_from_n, Some(6000.0));
        assert_eq!(first.mode, Some(crate::Mode::Supervised));
        assert_eq!(
            c.eso.gamma, -2000.0,
            "the observer must see the supervised force"
        );
        assert!(c.compensator.xi2 < 0.0, "{:?}", c.compensator);
        // Beyond the law's own braking limit: the car has it, the law passes it on.
        let deep = c.step_within(&measurement(1, 5.5), Some(-20000.0));
        assert_eq!(deep.force_n, -20000.0);
        // A ceiling above the law's command changes nothing.
        let mut free = law(ActuatorModel::default());
        let mut loose = law(ActuatorModel::default());
        for k in 0..200 {
            let m = measurement(k, 4.0 - 0.001 * k as f64);
            let (a, b) = (free.step(&m), loose.step_within(&m, Some(1e12)));
            assert_eq!(a.force_n.to_bits(), b.force_n.to_bits());
            assert_eq!(b.supervised_from_n, None);
        }
    }

    #[test]
    fn without_options_the_law_is_the_paper_law_bit_for_bit() {
        // xi stays 0 when nothing limits: with limits far out of reach, the commands are identical.
        let wide = ForceLimits {
            max_traction_n: 1e12,
            max_braking_n: 1e12,
        };
        let mut a = law(ActuatorModel::default());
        let mut b = law(ActuatorModel {
            limits: Some(wide),
            ..ActuatorModel::default()
        });
        for k in 0..500 {
            let m = measurement(k, 4.0 + 0.002 * k as f64);
            assert_eq!(a.step(&m).force_n.to_bits(), b.step(&m).force_n.to_bits());
        }
    }
}
