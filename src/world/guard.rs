//! The plausibility rule every world applies to commands before they reach a plant: a force that
//! is not finite or beyond its follower's physical bound is never applied. No I/O here.

use crate::core::{Command, CommandStatus};
use crate::scenario::Scenario;

/// Screens each step's commands and remembers what was applied.
#[derive(Clone, Debug)]
pub struct CommandGuard {
    /// Follower i's largest plausible |force_n| at index i - 1, N; None for a follower whose law
    /// runs inside the world (its command comes from the world, not from a controller).
    max_force_n: Vec<Option<f64>>,
    /// The command last applied to each follower.
    applied: Vec<Command>,
}

impl CommandGuard {
    /// Bounds of mass_kg * max_accel_mps2 per follower, from the scenario's true masses.
    pub fn new(s: &Scenario) -> Self {
        let max_force_n = s
            .followers
            .iter()
            .map(|f| {
                let in_world = f.law.in_world();
                (!in_world).then_some(f.params.m * s.vehicles.max_accel_mps2)
            })
            .collect();
        Self::with_bounds(max_force_n)
    }

    /// A guard with the given bounds, N (None: not checked).
    pub fn with_bounds(max_force_n: Vec<Option<f64>>) -> Self {
        let applied = vec![Command::INITIAL; max_force_n.len()];
        Self {
            max_force_n,
            applied,
        }
    }

    /// Follower i's bound, N, when its commands are checked.
    pub fn max_force_n(&self, follower: usize) -> Option<f64> {
        self.max_force_n[follower - 1]
    }

    /// Replaces each implausible command by the previous applied one, held with status
    /// rejected_implausible, and remembers every command as applied.
    pub fn screen(&mut self, commands: &mut [Command]) {
        for ((c, bound), applied) in commands
            .iter_mut()
            .zip(&self.max_force_n)
            .zip(&mut self.applied)
        {
            if let Some(bound) = *bound {
                if !plausible(c, bound) {
                    let (seq, e) = (c.seq, applied.spacing_error_m);
                    *c = Command::held(applied, seq, e, CommandStatus::RejectedImplausible);
                }
            }
            *applied = *c;
        }
    }
}

/// A finite force within the bound; rejected_implausible is the world's status, never a controller's.
fn plausible(c: &Command, max_force_n: f64) -> bool {
    c.force_n.is_finite()
        && c.force_n.abs() <= max_force_n
        && c.status != CommandStatus::RejectedImplausible
}

#[cfg(test)]
mod tests {
    use super::*;

    fn command(seq: u64, force_n: f64) -> Command {
        Command::computed(seq, force_n, force_n / 1000.0, 0.5)
    }

    #[test]
    fn forces_within_the_bound_pass_unchanged() {
        let mut g = CommandGuard::with_bounds(vec![Some(1e4), Some(1e4)]);
        let mut c = [command(3, 1e4), command(3, -1e4)];
        let before = c;
        g.screen(&mut c);
        assert_eq!(c, before);
    }

    #[test]
    fn an_absurd_or_non_finite_force_holds_the_previous_applied_command() {
        let mut g = CommandGuard::with_bounds(vec![Some(1e4); 3]);
        let mut c = [command(0, 500.0), command(0, -200.0), command(0, 100.0)];
        g.screen(&mut c);
        let mut c = [
            command(1, 1e12),
            command(1, f64::NAN),
            command(1, f64::NEG_INFINITY),
        ];
        g.screen(&mut c);
        for (got, held) in c.iter().zip([500.0, -200.0, 100.0]) {
            assert_eq!(got.status, CommandStatus::RejectedImplausible);
            assert_eq!((got.seq, got.force_n, got.spacing_error_m), (1, held, 0.5));
        }
        // What was held is what was applied: a second absurd command holds the same force.
        let mut c = [command(2, -1e9), command(2, 300.0), command(2, 1e4 + 1e-6)];
        g.screen(&mut c);
        assert_eq!(
            c.map(|c| (c.force_n, c.status)),
            [
                (500.0, CommandStatus::RejectedImplausible),
                (300.0, CommandStatus::Ok),
                (100.0, CommandStatus::RejectedImplausible),
            ]
        );
    }

    #[test]
    fn the_first_rejected_command_holds_no_force() {
        let mut g = CommandGuard::with_bounds(vec![Some(1.0)]);
        let mut c = [command(0, 2.0)];
        g.screen(&mut c);
        assert_eq!(
            (c[0].force_n, c[0].status),
            (0.0, CommandStatus::RejectedImplausible)
        );
    }

    #[test]
    fn a_controller_cannot_claim_the_worlds_status() {
        let mut g = CommandGuard::with_bounds(vec![Some(1e4)]);
        let mut c = [command(0, 50.0)];
        g.screen(&mut c);
        let forged = Command {
            status: CommandStatus::RejectedImplausible,
            ..command(1, 70.0)
        };
        let mut c = [forged];
        g.screen(&mut c);
        assert_eq!(
            (c[0].force_n, c[0].status),
            (50.0, CommandStatus::RejectedImplausible)
        );
    }

    #[test]
    fn unchecked_followers_pass_anything() {
        let mut g = CommandGuard::with_bounds(vec![None]);
        let mut c = [command(0, 1e12)];
        g.screen(&mut c);
        assert_eq!((c[0].force_n, c[0].status), (1e12, CommandStatus::Ok));
    }

    #[test]
    fn the_status_is_named_rejected_implausible_in_traces() {
        let s = CommandStatus::RejectedImplausible;
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(
            (json.as_str(), s.as_str()),
            ("\"rejected_implausible\"", "rejected_implausible")
        );
    }
}
