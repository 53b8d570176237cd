//! Scheduled controller faults: a follower's controller is down over a window of steps, and the
//! vehicle applies a stated fallback meanwhile. No I/O here.

use crate::core::lower_level::NominalVehicle;
use crate::core::{Command, CommandStatus, Measurement, Mode};
use crate::scenario::spec::realism::{Fallback, FaultWindow};

impl FaultWindow {
    /// Whether the controller is down at step `k`.
    pub fn covers(&self, k: u64) -> bool {
        k >= self.from_step && self.until_step.is_none_or(|u| k < u)
    }

    /// The vehicle's command at measurement `m` while down, after `last` (the last command).
    pub fn fallback_command(
        &self,
        m: &Measurement,
        last: &Command,
        nominal: &NominalVehicle,
    ) -> Command {
        let (force_n, desired_accel_mps2, mode) = match self.fallback {
            Fallback::HoldForce => (last.force_n, last.desired_accel_mps2, Mode::FallbackHold),
            Fallback::Coast => (
                0.0,
                nominal.accel_equivalent_mps2(0.0, m.speed_mps),
                Mode::FallbackCoast,
            ),
            Fallback::Brake { decel_mps2 } => (
                nominal.force_n(-decel_mps2, m.speed_mps),
                -decel_mps2,
                Mode::FallbackBrake,
            ),
        };
        Command {
            force_n,
            desired_accel_mps2,
            mode: Some(mode),
            ..Command::held(
                last,
                m.seq,
                last.spacing_error_m,
                CommandStatus::ControllerDown,
            )
        }
    }
}
