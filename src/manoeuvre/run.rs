//! How a manoeuvre runs, whatever its kind: it waits for its start, then each step its kind
//! moves it on from its own state (`Kind::advance`, pure) or it fails at its timeout. The kinds
//! say what SUMO must do as typed actions; the run reports each state it enters and each refusal.

use super::action::Action;
use super::formation::Formation;
use super::spec::Spec;
use super::state::ManoeuvreState;
use super::view::View;
use crate::core::ramp::{Motion, Quintic};

/// How often a refusal is repeated in the events while a manoeuvre waits for room, s.
const REFUSAL_EVERY_S: f64 = 1.0;

/// A kind of manoeuvre: its file section, with its own states and how it moves between them.
pub trait Kind: Spec + Clone + 'static {
    /// Its states after its start (waiting, completed and failed are every kind's), each with
    /// the data it needs.
    type State: KindState;
    /// Each step before its start.
    fn before_start(&self, s: &mut Step);
    /// At its start: what it does, and the state it enters.
    fn start(&self, s: &mut Step) -> Self::State;
    /// One step in `state`: what it does, and whether it stays, refuses, moves on or completes.
    fn advance(&self, state: &mut Self::State, s: &mut Step) -> Next<Self::State>;
    /// The gap a follower holds open for it in `state`, if any.
    fn extra_gap(&self, state: &Self::State, f: &Formation) -> Option<PlannedGap>;
    /// The lane whose room it waits for in `state`, and the vehicles that need room on it.
    fn probe(&self, state: &Self::State, f: &Formation) -> Option<Probe>;
}

/// A kind's state, as events and reports name it.
pub trait KindState: Clone + std::fmt::Debug {
    fn reported(&self) -> ManoeuvreState;
}

/// What a step leads to.
#[derive(Clone, Debug, PartialEq)]
pub enum Next<S> {
    Stay,
    /// It stays, waiting for the reason given.
    Refuse(String),
    Enter(S),
    Complete,
}

/// A gap that follower `follower` opens by `open_m` over `ramp_s` from `opened_s` on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedGap {
    pub follower: usize,
    pub open_m: f64,
    pub ramp_s: f64,
    pub opened_s: f64,
}

impl PlannedGap {
    /// The extra gap it holds at `t`.
    pub fn at(&self, t: f64) -> Motion {
        Quintic::new(Motion::default(), self.open_m, self.ramp_s).at(t - self.opened_s)
    }
}

/// A lane whose room the next view must report, and the platoon vehicles that need it.
pub type Probe = (u32, Vec<usize>);

/// What a kind sees and does in one step: the view, the platoon it changes, the actions it asks
/// of SUMO, and when it entered its current state.
pub struct Step<'s, 'v> {
    pub view: &'s View<'v>,
    pub formation: &'s mut Formation,
    pub actions: &'s mut Vec<Action>,
    /// When the manoeuvre entered its current state, s.
    pub entered_s: f64,
}

impl Step<'_, '_> {
    /// The time of the step, s.
    pub fn t(&self) -> f64 {
        self.view.time_s
    }

    /// How long it has been in its current state, s.
    pub fn since_s(&self) -> f64 {
        self.view.time_s - self.entered_s
    }

    pub fn act(&mut self, a: Action) {
        self.actions.push(a);
    }

    /// Whether follower i has absorbed its last switch (`Formation::settled`).
    pub fn settled(&self, i: usize) -> bool {
        self.formation.settled(i, self.entered_s, self.view.time_s)
    }

    /// Whether follower i's radar is locked on the vehicle in line ahead of it.
    pub fn sees_in_line_ahead(&self, i: usize) -> bool {
        let ahead = self.formation.in_line_ahead(i);
        self.view.sees(i, &self.formation.ids[ahead])
    }

    /// `Formation::drive_to`.
    pub fn drive_to(&mut self, i: usize, behind_m: f64, approach_mps: Option<f64>) -> (f64, f64) {
        self.formation
            .drive_to(i, behind_m, approach_mps, self.view, self.actions)
    }

    /// Follower i is in (`Formation::capture`).
    pub fn capture(&mut self, i: usize) {
        let a = self.formation.capture(i, self.view);
        self.actions.push(a);
    }
}

/// What a manoeuvre reports at a step.
#[derive(Clone, Debug, PartialEq)]
pub enum Report {
    Entered {
        state: ManoeuvreState,
        reason: Option<String>,
    },
    Refused(String),
}

/// A running manoeuvre of any kind.
pub trait Running {
    fn spec(&self) -> &dyn Spec;
    fn state(&self) -> ManoeuvreState;
    /// Moves it on by what `view` shows; what it asks of SUMO goes to `actions`.
    fn advance(
        &mut self,
        f: &mut Formation,
        view: &View,
        actions: &mut Vec<Action>,
    ) -> Option<Report>;
    fn extra_gap(&self, f: &Formation) -> Option<PlannedGap>;
    fn probe(&self, f: &Formation) -> Option<Probe>;
}

enum Progress<S> {
    Waiting,
    Active(S),
    Completed,
    Failed,
}

/// A manoeuvre of kind K over the run.
pub struct Run<K: Kind> {
    spec: K,
    progress: Progress<K::State>,
    /// When it entered its current state, s.
    entered_s: f64,
    /// When it last said why it waits, s.
    refused_s: Option<f64>,
}

impl<K: Kind> Run<K> {
    pub fn new(spec: K) -> Self {
        Self {
            spec,
            progress: Progress::Waiting,
            entered_s: 0.0,
            refused_s: None,
        }
    }

    /// Its own state, when it is past waiting and not done.
    pub fn active(&self) -> Option<&K::State> {
        match &self.progress {
            Progress::Active(s) => Some(s),
            Progress::Waiting | Progress::Completed | Progress::Failed => None,
        }
    }

    fn enter(&mut self, p: Progress<K::State>, t: f64, reason: Option<String>) -> Report {
        self.progress = p;
        self.entered_s = t;
        self.refused_s = None;
        Report::Entered {
            state: self.state(),
            reason,
        }
    }

    /// A refusal while waiting for room, said once every `REFUSAL_EVERY_S`.
    fn refuse(&mut self, t: f64, reason: String) -> Option<Report> {
        if self.refused_s.is_some_and(|r| t - r < REFUSAL_EVERY_S) {
            return None;
        }
        self.refused_s = Some(t);
        Some(Report::Refused(reason))
    }
}

impl<K: Kind> Running for Run<K> {
    fn spec(&self) -> &dyn Spec {
        &self.spec
    }

    fn state(&self) -> ManoeuvreState {
        match &self.progress {
            Progress::Waiting => ManoeuvreState::Waiting,
            Progress::Active(s) => s.reported(),
            Progress::Completed => ManoeuvreState::Completed,
            Progress::Failed => ManoeuvreState::Failed,
        }
    }

    fn advance(
        &mut self,
        f: &mut Formation,
        view: &View,
        actions: &mut Vec<Action>,
    ) -> Option<Report> {
        let t = view.time_s;
        let mut s = Step {
            view,
            formation: f,
            actions,
            entered_s: self.entered_s,
        };
        let next = match &mut self.progress {
            Progress::Completed | Progress::Failed => return None,
            Progress::Waiting if t + 1e-9 < self.spec.start_s() => {
                self.spec.before_start(&mut s);
                return None;
            }
            Progress::Waiting => Next::Enter(self.spec.start(&mut s)),
            Progress::Active(state) if t - self.entered_s > self.spec.timeout_s() => {
                let (was, most) = (state.reported(), self.spec.timeout_s());
                let why = format!("timeout: still {was} after {most} s");
                return Some(self.enter(Progress::Failed, t, Some(why)));
            }
            Progress::Active(state) => self.spec.advance(state, &mut s),
        };
        match next {
            Next::Stay => None,
            Next::Refuse(why) => self.refuse(t, why),
            Next::Enter(state) => Some(self.enter(Progress::Active(state), t, None)),
            Next::Complete => Some(self.enter(Progress::Completed, t, None)),
        }
    }

    fn extra_gap(&self, f: &Formation) -> Option<PlannedGap> {
        self.active().and_then(|s| self.spec.extra_gap(s, f))
    }

    fn probe(&self, f: &Formation) -> Option<Probe> {
        self.active().and_then(|s| self.spec.probe(s, f))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manoeuvre::lane_change::LaneChange;
    use crate::manoeuvre::testing::{Bench, Road};
    use ManoeuvreState as S;

    fn bench() -> Bench<LaneChange> {
        let spec = LaneChange {
            start_s: 1.0,
            lane: 2,
            timeout_s: 2.0,
        };
        Bench::new(spec, Road::new(2))
    }

    #[test]
    fn a_manoeuvre_fails_when_it_stays_in_a_state_longer_than_its_timeout_and_then_does_nothing() {
        let mut b = bench();
        b.road.lane_clear = Some(false);
        b.enters(1.0, S::WaitingForRoom);
        b.refuses(1.1, "no gap");
        b.refuses(2.1, "no gap");
        b.stays(3.0);
        let failed = Report::Entered {
            state: S::Failed,
            reason: Some("timeout: still waiting_for_room after 2 s".into()),
        };
        assert_eq!(b.at(3.1), Some(failed));
        b.road.lane_clear = Some(true);
        b.stays(3.2);
        assert!(b.take().is_empty());
        assert!(b.run.probe(&b.formation).is_none());
    }

    #[test]
    fn a_refusal_is_said_once_a_second_and_anew_in_a_new_state() {
        let mut b = bench();
        b.road.lane_clear = Some(false);
        b.enters(1.0, S::WaitingForRoom);
        b.refuses(1.1, "no gap");
        b.stays(1.2);
        b.stays(2.0);
        b.refuses(2.1, "no gap");
        b.road.lane_clear = Some(true);
        b.enters(2.2, S::ChangingLane);
        assert_eq!(b.run.state(), S::ChangingLane);
        b.road.lanes = vec![Some(2); 3];
        b.enters(2.3, S::Completed);
        b.stays(2.4);
    }

    #[test]
    fn a_planned_gap_ramps_from_its_opening_to_its_width() {
        let g = PlannedGap {
            follower: 1,
            open_m: 4.0,
            ramp_s: 2.0,
            opened_s: 1.0,
        };
        assert_eq!(g.at(0.5).value, 0.0);
        assert!((g.at(2.0).value - 2.0).abs() < 1e-12, "half way");
        assert_eq!(g.at(3.0).value, 4.0);
    }
}
