//! The manoeuvres' actions as platoon_bridge takes them: each kind of `Action` is one class of
//! platoon_bridge.actions, built here alone (`to_python`); Bridge.act carries each out by its
//! class. `ACTION_KINDS` is the schema both sides share, checked by a test.

use pyo3::prelude::*;

use crate::manoeuvre::{Action, Target};

/// platoon_bridge.actions' class for each kind of action, by `kind_of`'s index, with its
/// fields in order.
pub const ACTION_KINDS: [(&str, &[&str]); 5] = [
    ("Insert", &["car", "vtype", "lane", "ahead", "behind"]),
    ("ChangeLane", &["vehicle", "lane"]),
    ("Release", &["vehicle", "exit_edge"]),
    ("Drive", &["vehicle", "speed_mps"]),
    ("Capture", &["vehicle"]),
];

/// The index of an action's kind in `ACTION_KINDS`.
fn kind_of(a: &Action) -> usize {
    match a {
        Action::Insert { .. } => 0,
        Action::ChangeLane { .. } => 1,
        Action::Release { .. } => 2,
        Action::Drive { .. } => 3,
        Action::Capture { .. } => 4,
    }
}

/// platoon_bridge.actions' classes, looked up once when the world opens.
pub(super) struct ActionClasses(Vec<Py<PyAny>>);

impl ActionClasses {
    /// The classes of `ACTION_KINDS` in platoon_bridge (`module`).
    pub(super) fn load(module: &Bound<'_, PyModule>) -> anyhow::Result<Self> {
        let actions = module.getattr("actions")?;
        let classes = ACTION_KINDS
            .iter()
            .map(|(name, _)| Ok(actions.getattr(*name)?.unbind()))
            .collect::<PyResult<_>>()?;
        Ok(Self(classes))
    }
}

/// The one conversion: `a` as the platoon_bridge class of its kind, the platoon's vehicles
/// named by their SUMO ids `ids` (the leader, then followers), a none as Python's None.
pub(super) fn to_python<'py>(
    py: Python<'py>,
    classes: &ActionClasses,
    a: Action,
    ids: &[String],
) -> PyResult<Bound<'py, PyAny>> {
    let class = classes.0[kind_of(&a)].bind(py);
    let id = |i: usize| ids[i].clone();
    match a {
        Action::Insert {
            vehicle_id,
            vehicle_type,
            lane,
            ahead,
            behind,
        } => class.call1((vehicle_id, vehicle_type, lane, id(ahead), id(behind))),
        Action::ChangeLane { vehicle, lane } => {
            let vehicle = match vehicle {
                Target::Platoon(i) => id(i),
                Target::Car(c) => c,
            };
            class.call1((vehicle, lane))
        }
        Action::Release { vehicle, exit_edge } => class.call1((id(vehicle), exit_edge)),
        Action::Drive { vehicle, speed_mps } => class.call1((id(vehicle), speed_mps)),
        Action::Capture { vehicle } => class.call1((id(vehicle),)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::python::import_bridge;

    /// One action of each kind.
    fn one_of_each() -> Vec<Action> {
        vec![
            Action::Insert {
                vehicle_id: "car".into(),
                vehicle_type: "t".into(),
                lane: 2,
                ahead: 0,
                behind: 1,
            },
            Action::ChangeLane {
                vehicle: Target::Car("car".into()),
                lane: 1,
            },
            Action::Release {
                vehicle: 1,
                exit_edge: None,
            },
            Action::Drive {
                vehicle: 1,
                speed_mps: 20.5,
            },
            Action::Capture { vehicle: 1 },
        ]
    }

    #[test]
    fn both_sides_name_the_same_action_kinds_with_the_same_fields() {
        let all = one_of_each();
        let kinds: Vec<usize> = all.iter().map(kind_of).collect();
        assert_eq!(kinds, (0..ACTION_KINDS.len()).collect::<Vec<_>>());
        Python::attach(|py| {
            let module = import_bridge(py).expect("platoon_bridge (run `make venv`)");
            let actions = module.getattr("actions").unwrap();
            let names: Vec<String> = actions
                .getattr("KINDS")
                .unwrap()
                .try_iter()
                .unwrap()
                .map(|k| k.unwrap().getattr("__name__").unwrap().extract().unwrap())
                .collect();
            let rust: Vec<&str> = ACTION_KINDS.iter().map(|(n, _)| *n).collect();
            assert_eq!(names, rust, "platoon_bridge.actions.KINDS");
            let handled: usize = module.getattr("_ACTS").unwrap().len().unwrap();
            assert_eq!(handled, ACTION_KINDS.len(), "platoon_bridge._ACTS");
            let classes = ActionClasses::load(&module).unwrap();
            let ids = ["v0".to_string(), "v1".to_string()];
            for (a, (name, fields)) in all.into_iter().zip(ACTION_KINDS) {
                let obj = to_python(py, &classes, a, &ids).unwrap();
                let class: String = obj.get_type().name().unwrap().extract().unwrap();
                assert_eq!(class, name);
                let got: Vec<String> = obj.getattr("_fields").unwrap().extract().unwrap();
                assert_eq!(got, fields, "{name}'s fields");
                let known = module
                    .getattr("_ACTS")
                    .unwrap()
                    .contains(obj.get_type())
                    .unwrap();
                assert!(known, "platoon_bridge._ACTS has no handler for {name}");
            }
        });
    }
}
