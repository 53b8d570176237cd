//! The key space of one platoon: every key a bridge, a controller node or an observer uses.
//!
//! ```text
//! platoon/<platoon>/<i>/measurement   bridge -> controller of follower i (i = 1..=N), JSON Measurement
//! platoon/<platoon>/<i>/command       controller of follower i -> bridge, JSON Command
//! platoon/<platoon>/<j>/v2v           vehicle j's broadcast, j = 0..=N (the bridge publishes the leader's and sumo_cc followers'), JSON V2v
//! platoon/<platoon>/<i>/controller    liveliness token of follower i's controller
//! platoon/<platoon>/bridge            liveliness token of the bridge
//! platoon/<platoon>/observer/<id>     liveliness token of an observer (e.g. watch_platoon.py)
//! platoon/<platoon>/status            run status, JSON RunStatus
//! ```

/// Key builder for one platoon name.
#[derive(Clone, Debug)]
pub struct Keys {
    prefix: String,
}

/// Which per-vehicle topic a key names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topic {
    Measurement,
    Command,
    V2v,
    Controller,
}

impl Topic {
    fn as_str(self) -> &'static str {
        match self {
            Topic::Measurement => "measurement",
            Topic::Command => "command",
            Topic::V2v => "v2v",
            Topic::Controller => "controller",
        }
    }
}

impl Keys {
    /// Keys under `platoon/<name>`; the name must be one key chunk (no `/`, `*`, `$`, `?`, `#`).
    pub fn new(name: &str) -> anyhow::Result<Self> {
        anyhow::ensure!(
            !name.is_empty() && !name.contains(['/', '*', '$', '?', '#']),
            "platoon name {name:?} cannot be a Zenoh key chunk: it must be non-empty without '/', '*', '$', '?' or '#' (choose one with --platoon)"
        );
        Ok(Self {
            prefix: format!("platoon/{name}"),
        })
    }

    /// `platoon/<name>`.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The per-vehicle key of `topic` for vehicle `vehicle` (0 is the leader).
    pub fn vehicle(&self, vehicle: usize, topic: Topic) -> String {
        format!("{}/{vehicle}/{}", self.prefix, topic.as_str())
    }

    /// The wildcard over every vehicle's `topic`.
    pub fn every(&self, topic: Topic) -> String {
        format!("{}/*/{}", self.prefix, topic.as_str())
    }

    /// The run-status key.
    pub fn status(&self) -> String {
        format!("{}/status", self.prefix)
    }

    /// The bridge's liveliness key.
    pub fn bridge(&self) -> String {
        format!("{}/bridge", self.prefix)
    }

    /// The wildcard over observers' liveliness keys.
    pub fn observers(&self) -> String {
        format!("{}/observer/*", self.prefix)
    }

    /// The vehicle number in a per-vehicle key of `topic`, if the key is one.
    pub fn parse_vehicle(&self, key: &str, topic: Topic) -> Option<usize> {
        let rest = key.strip_prefix(&self.prefix)?.strip_prefix('/')?;
        let (num, t) = rest.split_once('/')?;
        if t != topic.as_str() || (num.len() > 1 && num.starts_with('0')) {
            return None;
        }
        num.parse().ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_round_trip() {
        let k = Keys::new("p1").unwrap();
        assert_eq!(k.vehicle(3, Topic::Command), "platoon/p1/3/command");
        assert_eq!(
            k.parse_vehicle("platoon/p1/3/command", Topic::Command),
            Some(3)
        );
        assert_eq!(
            k.parse_vehicle("platoon/p1/3/measurement", Topic::Command),
            None
        );
        assert_eq!(
            k.parse_vehicle("platoon/p1/03/command", Topic::Command),
            None
        );
        assert_eq!(
            k.parse_vehicle("platoon/p2/3/command", Topic::Command),
            None
        );
        assert!(Keys::new("a/b").is_err());
        assert!(Keys::new("").is_err());
    }
}
