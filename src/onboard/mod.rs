//! What runs on board a follower around its controller: the radio receiver, the sample hold for
//! missing sensor samples, the estimator, the safety supervisor, the controller's scheduled
//! faults and its gain edits. Every transport hosts followers
//! through `Onboard`, so all of them see the same inputs at the same steps. No I/O here.

pub mod estimator;
pub mod fault;
pub mod law;
pub mod radio;
pub mod requests;
pub mod topology;
pub mod tuner;

use crate::core::lower_level::NominalVehicle;
use crate::core::sample_hold::SampleHold;
use crate::core::supervisor::Supervisor;
use std::collections::VecDeque;

use crate::core::{
    AnyController, Command, CommandStatus, Controller, Gain, GainEdit, Link, Measurement, V2v,
    V2vUse,
};
use crate::scenario::spec::realism::FaultWindow;
use estimator::Estimator;
use radio::{LinkCounts, Reception};
use requests::GainRequests;
pub use requests::MAX_PENDING_REQUESTS;
use topology::Topology;
use tuner::Tuner;

/// One follower's controller with its receiver and fault schedule.
#[derive(Clone, Debug)]
pub struct Onboard {
    /// The controller as built, to restart from.
    fresh: AnyController,
    law: AnyController,
    hold: SampleHold,
    /// The filter between the sensors and the law; None: the law reads the held samples.
    estimator: Option<Estimator>,
    /// The safety supervisor; None: the law's command goes out as it is.
    supervisor: Option<Supervisor>,
    reception: Reception,
    faults: Vec<FaultWindow>,
    nominal: NominalVehicle,
    last: Command,
    down: bool,
    /// Observer updates of controllers run before the last restart.
    earlier_triggers: u64,
    /// Checks and builds gain edits; None: the law takes none.
    tuner: Option<Tuner>,
    /// Edits due at a step (the scenario's `[[gain_edits]]`), in step order.
    scheduled: VecDeque<(u64, Gain, f64)>,
    /// Live requests, one taken per step when none is scheduled.
    requests: GainRequests,
    /// The edit handled at the last step, with the reason of a refusal.
    answer: Option<(GainEdit, Option<String>)>,
    /// How the law's inputs are moved when the platoon changes.
    topology: Topology,
    /// Not a member at the last step: the law takes the car over at its next member step.
    idle: bool,
}

impl Onboard {
    /// A follower hosting `law`, receiving through `reception`, down over `faults`.
    pub fn new(
        law: AnyController,
        reception: Reception,
        faults: Vec<FaultWindow>,
        nominal: NominalVehicle,
    ) -> Self {
        Self {
            fresh: law.clone(),
            law,
            hold: SampleHold::new(),
            estimator: None,
            supervisor: None,
            reception,
            faults,
            nominal,
            last: Command::INITIAL,
            down: false,
            earlier_triggers: 0,
            tuner: None,
            scheduled: VecDeque::new(),
            requests: GainRequests::default(),
            answer: None,
            topology: Topology::default(),
            idle: false,
        }
    }

    /// The same follower taking gain edits through `tuner`, with `scheduled` = (step, gain, value).
    pub fn with_tuning(mut self, tuner: Tuner, mut scheduled: Vec<(u64, Gain, f64)>) -> Self {
        scheduled.sort_by_key(|e| e.0);
        self.tuner = Some(tuner);
        self.scheduled = scheduled.into();
        self
    }

    /// The same follower reading its sensors through `estimator`.
    pub fn with_estimator(mut self, estimator: Option<Estimator>) -> Self {
        self.estimator = estimator;
        self
    }

    /// The same follower with the safety supervisor `supervisor` between its law and its car.
    pub fn with_supervisor(mut self, supervisor: Option<Supervisor>) -> Self {
        self.supervisor = supervisor;
        self
    }

    /// The supervisor's force ceiling at the on-board reading `m`, N.
    fn ceiling_n(&mut self, m: &Measurement) -> Option<f64> {
        let s = self.supervisor.as_mut()?;
        let a = s.ceiling_mps2(m.speed_mps, m.accel_mps2, m.preceding_speed_mps, m.gap_m);
        Some(self.nominal.force_n(a, m.speed_mps))
    }

    /// The supervisor's last word on the law's `command` at the on-board reading `m`: a held
    /// command, which the law did not supervise, is lowered to `ceiling_n`; a car coming to rest
    /// is held there (`Supervisor::standstill_mps2`).
    fn finish_supervised(
        &self,
        command: Command,
        ceiling_n: Option<f64>,
        m: &Measurement,
    ) -> Command {
        let Some(s) = &self.supervisor else {
            return command;
        };
        let v = m.speed_mps;
        let command = match ceiling_n.filter(|_| command.status != CommandStatus::Ok) {
            Some(c) => command.supervised(c, self.nominal.accel_equivalent_mps2(c, v)),
            None => command,
        };
        match s
            .standstill_mps2(v, m.accel_mps2)
            .filter(|&a| command.desired_accel_mps2 < a)
        {
            Some(a) => command.replaced(self.nominal.force_n(a, v), a),
            None => command,
        }
    }

    /// Queues a live request to follower `vehicle` for a coming step boundary; Err(reason) when
    /// the queue is full (counted in the next command's `gain_requests_overflowed`).
    pub fn request(&mut self, vehicle: usize, gain: Gain, value: f64) -> Result<(), String> {
        self.requests.push(vehicle, gain, value)
    }

    /// The edit handled at the last step and why it was refused, once.
    pub fn take_answer(&mut self) -> Option<(GainEdit, Option<String>)> {
        self.answer.take()
    }

    /// At the boundary before step `seq`: the edit due (scheduled first, else the oldest live
    /// request), checked and, if it passes, taken by the law and by its restart copy.
    fn edit_at(&mut self, seq: u64) -> Option<GainEdit> {
        let (gain, value) = match self.scheduled.front() {
            Some(&(step, g, v)) if step == seq => {
                self.scheduled.pop_front();
                (g, v)
            }
            _ => self.requests.pop()?,
        };
        let tuner = self.tuner.as_mut()?;
        let (accepted, reason) = match tuner.retune(gain, value) {
            Ok(built) => {
                let taken = self.law.retune(&built) && self.fresh.retune(&built);
                (
                    taken,
                    (!taken).then(|| "the law cannot be retuned live".to_string()),
                )
            }
            Err(reason) => (false, Some(reason)),
        };
        let edit = GainEdit {
            gain,
            value,
            accepted,
        };
        self.answer = Some((edit, reason));
        Some(edit)
    }

    /// Which broadcasts the law reads.
    pub fn v2v_use(&self) -> V2vUse {
        self.law.v2v_use()
    }

    /// Event-triggered observer updates over the run, across restarts.
    pub fn triggers(&self) -> u64 {
        self.earlier_triggers + self.law.triggers()
    }

    /// The receiver's link counts.
    pub fn link_counts(&self) -> impl Iterator<Item = &LinkCounts> {
        self.reception.counts()
    }

    /// One control period: the step-k measurement, the follower's place in the platoon when it
    /// changes (`link`), and the broadcasts the senders sent at step k - 1 (None: none sent) to
    /// the vehicle's command.
    pub fn step(
        &mut self,
        m: &Measurement,
        link: Option<&Link>,
        predecessor: Option<V2v>,
        leader: Option<V2v>,
    ) -> Command {
        let gain_edit = self.edit_at(m.seq);
        // The radio runs whether or not the controller is up.
        let inbox = self.reception.inbox(m.seq, predecessor, leader);
        let held_seq = inbox.predecessor.map(|p| p.seq);
        let command = if let Some(l) = link.filter(|l| !l.member) {
            self.topology.leave(l);
            self.idle = true;
            // SUMO's driver drives it: it broadcasts its measured acceleration, as the leader does.
            Command {
                status: CommandStatus::NotMember,
                desired_accel_mps2: m.accel_mps2,
                ..Command::in_world(m.seq)
            }
        } else if let Some(f) = self.faults.iter().find(|f| f.covers(m.seq)) {
            self.down = true;
            f.fallback_command(m, &self.last, &self.nominal)
        } else {
            if std::mem::take(&mut self.down) {
                self.earlier_triggers += self.law.triggers();
                self.law = self.fresh.clone();
                self.hold = SampleHold::new();
                if let Some(e) = &mut self.estimator {
                    e.reset();
                }
            }
            let issued_n = self.last.force_n;
            let filled = self.hold.fill(m).map(|h| match &mut self.estimator {
                Some(e) => e.filter(m, &h, issued_n),
                None => h,
            });
            match filled {
                Some(filled) => {
                    // The supervisor reads the car's own sensing, not the law's shaped inputs.
                    let ceiling_n = self.ceiling_n(&filled);
                    let nominal = self.nominal;
                    let command = match link {
                        Some(l) => {
                            if std::mem::take(&mut self.idle) {
                                let gap_m = filled.gap_m - l.extra_gap.value;
                                let error_m = self.law.spacing().error_m(gap_m, filled.speed_mps);
                                self.topology.take_over(&filled, l, error_m);
                                self.law.take_over(filled.accel_mps2);
                            }
                            let (shaped, inbox) = self.topology.shape(&filled, l, inbox);
                            self.law.step_within(&shaped, &inbox, ceiling_n, &nominal)
                        }
                        None => self.law.step_within(&filled, &inbox, ceiling_n, &nominal),
                    };
                    self.finish_supervised(command, ceiling_n, &filled)
                }
                None => Command::held(
                    &self.last,
                    m.seq,
                    self.last.spacing_error_m,
                    CommandStatus::HeldMissingSample,
                ),
            }
        };
        if let Some(s) = &mut self.supervisor {
            s.issued(command.desired_accel_mps2);
        }
        self.last = Command {
            predecessor_v2v_seq: held_seq,
            gain_edit,
            gain_requests_overflowed: self.requests.take_overflowed(),
            ..command
        };
        self.last
    }
}
