//! Assembly: a validated scenario (`scenario::Scenario`, plain data) turned into the running
//! parts: each follower's law, its on-board stack and radio receiver, the radio's replay for the
//! recorder, and what the recorder needs of each follower. The one place that builds them.

use crate::core::supervisor::Supervisor;
use crate::core::{AnyController, Controller, LawName, V2vUse};
use crate::onboard::estimator::Estimator;
use crate::onboard::law;
use crate::onboard::radio::{RadioMonitor, Reception};
use crate::onboard::tuner::Tuner;
use crate::onboard::Onboard;
use crate::record::trace::FollowerRecord;
use crate::scenario::Scenario;
use crate::world::in_world::cc_followers;

/// One fresh controller per follower; None for a follower whose law runs inside the world (sumo_cc).
pub fn controllers(s: &Scenario) -> Vec<Option<AnyController>> {
    (1..=s.follower_count())
        .map(|i| law::build(s, i, &s.followers[i - 1].law))
        .collect()
}

/// Every follower as its transport hosts it: the controller with its radio receiver, fault
/// schedule and gain edits; None for a follower whose law runs inside the world (sumo_cc).
pub fn onboard(s: &Scenario) -> Vec<Option<Onboard>> {
    controllers(s)
        .into_iter()
        .enumerate()
        .map(|(i, c)| {
            c.map(|c| {
                let reception = reception(s, i + 1, c.v2v_use());
                Onboard::new(
                    c,
                    reception,
                    s.realism.faults[i].clone(),
                    s.vehicles.nominal,
                )
                .with_estimator(estimator(s, i + 1))
                .with_supervisor(
                    s.realism
                        .supervisor
                        .map(|p| Supervisor::new(p, s.control_period_s)),
                )
                .with_tuning(Tuner::new(s, i + 1), s.scheduled_edits(i + 1))
            })
        })
        .collect()
}

/// Follower `i`'s `[estimator]`, fed its law's commands after the law's own input delay.
pub fn estimator(s: &Scenario, i: usize) -> Option<Estimator> {
    let spec = s.realism.estimator.as_ref()?;
    let input_delay_s = s.followers[i - 1].law.law().input_delay_s();
    let input_delay_steps = (input_delay_s / s.control_period_s).round() as usize;
    Some(Estimator::new(
        spec,
        &s.realism.sensors,
        s.vehicles.nominal,
        s.control_period_s,
        input_delay_steps,
    ))
}

/// Follower `i`'s radio receiver for a law reading `v2v`.
pub fn reception(s: &Scenario, i: usize, v2v: V2vUse) -> Reception {
    Reception::new(s.realism.radio.as_ref(), s.run.seed, i as u32, v2v)
}

/// The receivers of the hosted followers, as `onboard` builds them, replayed for the recorder.
pub fn radio_monitor(s: &Scenario) -> RadioMonitor {
    let receivers = controllers(s)
        .iter()
        .enumerate()
        .map(|(i, c)| c.as_ref().map(|c| reception(s, i + 1, c.v2v_use())))
        .collect();
    RadioMonitor::new(receivers, s.leader_broadcasts, s.radio_on())
}

/// What the recorder needs of each follower.
pub fn recorded(s: &Scenario) -> Vec<FollowerRecord> {
    let controllers = controllers(s);
    let in_world = cc_followers(s);
    s.followers
        .iter()
        .enumerate()
        .map(|(i, f)| FollowerRecord {
            law: LawName::of(&f.law),
            b_hat: f.law.law().b_hat(),
            constant_gap_m: f.spacing_m - s.vehicles.length_m,
            spacing: controllers[i].as_ref().map_or_else(
                || {
                    let cc = in_world.iter().find(|c| c.follower == i + 1);
                    cc.expect("a follower without a controller runs inside the world")
                        .spacing
                },
                |c| c.spacing(),
            ),
            law_limits: controllers[i]
                .as_ref()
                .and_then(AnyController::force_limits),
        })
        .collect()
}
