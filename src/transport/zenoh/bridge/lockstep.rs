//! The lock-step clock: the run's phase, each step's deadline, the commands a step got, and the
//! held command that stands in for a late one. No I/O.

use std::time::Duration;

use crate::core::{Command, CommandStatus};
use crate::transport::zenoh::ZenohArgs;
use crate::transport::TransportStats;

/// Where the run is, and what each hosted follower's controller answered.
pub(super) struct LockStep {
    /// How long a step waits for its commands.
    pub deadline: Duration,
    /// How long step 0 waits for the controllers to claim their followers.
    pub startup_timeout: Duration,
    /// Late commands in a row that fail the run (0: never).
    max_consecutive_late: u32,
    consecutive_late: Vec<u32>,
    /// The command last handed to the runner, per follower: what a late command holds.
    last: Vec<Command>,
    /// This step's commands as they come in, per follower.
    got: Vec<Option<Command>>,
    /// Whether every controller (and every observer asked for) is in.
    pub ready: bool,
    /// Whether the "running" status has gone out.
    pub started: bool,
    pub steps_run: u64,
    pub steps_planned: u64,
}

impl LockStep {
    /// Before step 0 of a run of `steps_planned` steps with `followers` followers.
    pub fn new(args: &ZenohArgs, followers: usize, steps_planned: u64) -> anyhow::Result<Self> {
        let zero = Command {
            status: CommandStatus::HeldLate,
            ..Command::INITIAL
        };
        Ok(Self {
            deadline: args.deadline(),
            startup_timeout: args.startup_timeout()?,
            max_consecutive_late: args.max_consecutive_late,
            consecutive_late: vec![0; followers],
            last: vec![zero; followers],
            got: vec![None; followers],
            ready: false,
            started: false,
            steps_run: 0,
            steps_planned,
        })
    }

    /// Forgets the previous step's commands: a new step's wait begins.
    pub fn begin_step(&mut self) {
        self.got.iter_mut().for_each(|g| *g = None);
    }

    /// Whether follower `vehicle` already answered this step.
    pub fn has(&self, vehicle: usize) -> bool {
        self.got[vehicle - 1].is_some()
    }

    /// Books follower `vehicle`'s command for this step.
    pub fn take(&mut self, vehicle: usize, command: Command) {
        self.got[vehicle - 1] = Some(command);
    }

    /// Step `seq`'s command per follower into `commands`: the one it got, else the last one held
    /// (counted late), or the in-world marker for a follower without a controller of ours. Fails
    /// once a controller has been late `max_consecutive_late` steps in a row.
    pub fn commands(
        &mut self,
        hosted: &[bool],
        seq: u64,
        stats: &mut TransportStats,
        commands: &mut Vec<Command>,
    ) -> anyhow::Result<()> {
        commands.clear();
        for (i, &hosted) in hosted.iter().enumerate() {
            if !hosted {
                commands.push(Command::in_world(seq));
                continue;
            }
            let c = match self.got[i] {
                Some(c) => {
                    self.consecutive_late[i] = 0;
                    c
                }
                None => self.late(i, seq, stats)?,
            };
            self.last[i] = c;
            commands.push(c);
        }
        Ok(())
    }

    /// Follower i + 1's held command for step `seq`, its answer having missed the deadline.
    fn late(&mut self, i: usize, seq: u64, stats: &mut TransportStats) -> anyhow::Result<Command> {
        stats.late_commands += 1;
        self.consecutive_late[i] += 1;
        if self.max_consecutive_late > 0 && self.consecutive_late[i] >= self.max_consecutive_late {
            anyhow::bail!(
                "the controller of follower {} missed the {} ms deadline {} steps in a row (last: step {seq}); is it alive? (--deadline-ms, --max-consecutive-late)",
                i + 1,
                self.deadline.as_millis(),
                self.consecutive_late[i]
            );
        }
        let last = self.last[i];
        Ok(Command::held(
            &last,
            seq,
            last.spacing_error_m,
            CommandStatus::HeldLate,
        ))
    }
}
