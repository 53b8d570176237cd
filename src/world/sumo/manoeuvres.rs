//! A platoon's manoeuvres in the SUMO world: what the network shows them after a step (the
//! bridge's manoeuvre view), and their actions carried out before the next.

use anyhow::{anyhow, Context};
use pyo3::prelude::*;

use super::act::to_python;
use super::shapes::{ManoeuvreView, VehicleRow, ViewArgs};
use super::SumoWorld;
use crate::manoeuvre::View;

/// What the view reads as a follower's radar target speed with nothing ahead (or a watched
/// vehicle of another platoon), m/s, as the bridge has it: the links time a switch from it as
/// from any other value.
const NO_TARGET_SPEED_MPS: f64 = -1.0;

impl SumoWorld {
    /// Platoon p's manoeuvres after a step: what the network shows them, and their state.
    pub(super) fn conduct(&mut self, p: usize, t: f64, all: &[VehicleRow]) -> anyhow::Result<()> {
        let m = &mut self.platoons[p];
        let Some(c) = &mut m.conductor else {
            return Ok(());
        };
        let ahead: Vec<Option<String>> = m.rows[1..]
            .iter()
            .map(|&r| all[r].leader_id().map(str::to_string))
            .collect();
        let probe = c
            .probe()
            .map(|(lane, who)| (lane, who.iter().map(|&i| m.ids[i].clone()).collect()));
        let cars = c.cars();
        let args: ViewArgs = (m.ids.clone(), ahead.clone(), cars.clone(), probe);
        let (lanes, speeds, car_lanes, lane_clear) =
            manoeuvre_view(&self.bridge, &mut self.python_s, args)?;
        let rows = || m.rows.iter().map(|&r| &all[r]);
        let gaps_m: Vec<f64> = rows().skip(1).map(VehicleRow::gap_m).collect();
        let positions_m: Vec<f64> = rows()
            .zip(&m.initial_position_m)
            .map(|(r, p0)| p0 + r.odometer_m)
            .collect();
        let speeds_mps: Vec<f64> = rows().map(|r| r.speed_mps).collect();
        let accels_mps2: Vec<f64> = rows().map(|r| r.accel_mps2).collect();
        let target_speeds_mps: Vec<f64> = ahead
            .iter()
            .zip(&speeds)
            .map(|(a, &foreign)| {
                let watched = a.as_ref().and_then(|a| m.ids.iter().position(|id| id == a));
                match watched {
                    Some(j) => all[m.rows[j]].speed_mps,
                    None => foreign.unwrap_or(NO_TARGET_SPEED_MPS),
                }
            })
            .collect();
        m.foreign_speed_mps = speeds;
        c.observe(&View {
            time_s: t,
            ahead: &ahead,
            gaps_m: &gaps_m,
            target_speeds_mps: &target_speeds_mps,
            lanes: &lanes,
            positions_m: &positions_m,
            speeds_mps: &speeds_mps,
            accels_mps2: &accels_mps2,
            cars: &cars,
            car_lanes: &car_lanes,
            lane_clear,
        });
        // A joiner that is in: its plant starts where SUMO's driver left the car, and its
        // actuator's delay line holds the force that keeps the car's acceleration (eq. Model).
        for i in c.captured() {
            let r = &all[m.rows[i]];
            let plant = &mut m.plants.followers[i - 1];
            plant.state = [positions_m[i], r.speed_mps, r.accel_mps2].into();
            let hidden = plant.hidden(t);
            m.commands
                .hold(i - 1, -hidden.drift_mps3 / hidden.input_gain);
        }
        Ok(())
    }

    /// Carries out every platoon's manoeuvre actions before the next step.
    pub(super) fn act(&mut self) -> anyhow::Result<()> {
        let mut todo = Vec::new();
        for (p, m) in self.platoons.iter_mut().enumerate() {
            let Some(c) = &mut m.conductor else { continue };
            todo.extend(c.take_actions().into_iter().map(|a| (p, a)));
        }
        if todo.is_empty() {
            return Ok(());
        }
        let start = std::time::Instant::now();
        let done = Python::attach(|py| -> anyhow::Result<()> {
            let list = pyo3::types::PyList::empty(py);
            for (p, a) in todo {
                list.append(to_python(py, &self.actions, a, &self.platoons[p].ids)?)?;
            }
            self.bridge
                .bind(py)
                .call_method1("act", (list,))
                .map_err(|e| anyhow!("SUMO bridge act: {e}"))?;
            Ok(())
        });
        self.python_s += start.elapsed().as_secs_f64();
        done
    }
}

/// The bridge's manoeuvre view for `args`; the time in Python is added to `python_s`.
fn manoeuvre_view(
    bridge: &Py<PyAny>,
    python_s: &mut f64,
    args: ViewArgs,
) -> anyhow::Result<ManoeuvreView> {
    let start = std::time::Instant::now();
    let seen = Python::attach(|py| -> anyhow::Result<ManoeuvreView> {
        let out = bridge
            .bind(py)
            .call_method1("manoeuvre_view", args)
            .context("SUMO bridge manoeuvre_view")?;
        Ok(out.extract()?)
    });
    *python_s += start.elapsed().as_secs_f64();
    seen
}
