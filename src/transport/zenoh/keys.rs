//! The key space of one platoon: every key a bridge, a controller node or an observer uses.
//!
//! ```text
//! platoon/<platoon>/<i>/measurement   bridge -> controller of follower i (i = 1..=N), JSON Measurement
//! platoon/<platoon>/<i>/command       controller of follower i -> bridge, JSON Command
//! platoon/<platoon>/<j>/v2v           vehicle j's broadcast, j = 0..=N (the bridge publishes the leader's and sumo_cc followers'), JSON V2v
//! platoon/<platoon>/<i>/controller/<fingerprint>/<zid>   liveliness token: session <zid> claims
//!                                     follower i, running the scenario with that fingerprint
//! platoon/<platoon>/bridge            liveliness token of the bridge
//! platoon/<platoon>/observer/<id>     liveliness token of an observer (e.g. watch_platoon.py)
//! platoon/<platoon>/status            run status, JSON RunStatus
//! platoon/<platoon>/live              bridge -> watchers, every 20 ms of simulated time, JSON LiveFrame
//! platoon/<platoon>/<i>/gain          operator -> controller of follower i, JSON GainRequest
//! platoon/<platoon>/<i>/gain/reply    controller of follower i -> operator, JSON GainReply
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

    /// The name after `platoon/`.
    pub fn name(&self) -> &str {
        self.prefix.trim_start_matches("platoon/")
    }

    /// The liveliness key by which session `zid` claims follower `vehicle` under scenario `fingerprint`.
    pub fn claim(&self, vehicle: usize, fingerprint: &str, zid: &str) -> String {
        format!(
            "{}/{fingerprint}/{zid}",
            self.vehicle(vehicle, Topic::Controller)
        )
    }

    /// The wildcard over every follower's claims.
    pub fn every_claim(&self) -> String {
        format!("{}/**", self.every(Topic::Controller))
    }

    /// The follower, fingerprint and session of a claim key; the fingerprint and session are
    /// `None` when the key under `<i>/controller` is not `<fingerprint>/<zid>`.
    pub fn parse_claim(&self, key: &str) -> Option<(usize, Option<(String, String)>)> {
        let rest = key.strip_prefix(&self.prefix)?.strip_prefix('/')?;
        let (num, rest) = rest.split_once('/')?;
        let claim = rest.strip_prefix(Topic::Controller.as_str())?;
        if num.len() > 1 && num.starts_with('0') {
            return None;
        }
        let vehicle = num.parse().ok()?;
        let parts: Vec<&str> = claim.strip_prefix('/').unwrap_or("").split('/').collect();
        Some((
            vehicle,
            match parts[..] {
                [fp, zid] if !fp.is_empty() && !zid.is_empty() => Some((fp.into(), zid.into())),
                _ => None,
            },
        ))
    }

    /// The run-status key.
    pub fn status(&self) -> String {
        format!("{}/status", self.prefix)
    }

    /// The live-frame key.
    pub fn live(&self) -> String {
        format!("{}/live", self.prefix)
    }

    /// Follower `vehicle`'s gain-request key.
    pub fn gain(&self, vehicle: usize) -> String {
        format!("{}/{vehicle}/gain", self.prefix)
    }

    /// Follower `vehicle`'s gain-reply key.
    pub fn gain_reply(&self, vehicle: usize) -> String {
        format!("{}/reply", self.gain(vehicle))
    }

    /// The vehicle number in a gain-request key, if the key is one (a number without leading zeros).
    pub fn parse_gain(&self, key: &str) -> Option<usize> {
        // Read off `gain` itself, so that the two cannot disagree.
        let probe = self.gain(usize::MAX);
        let (head, tail) = probe.split_once(&usize::MAX.to_string())?;
        let num = key.strip_prefix(head)?.strip_suffix(tail)?;
        if num.contains('/') || (num.len() > 1 && num.starts_with('0')) {
            return None;
        }
        num.parse().ok()
    }

    /// The wildcard over every follower's gain requests.
    pub fn every_gain(&self) -> String {
        format!("{}/*/gain", self.prefix)
    }

    /// The wildcard over every follower's gain replies.
    pub fn every_gain_reply(&self) -> String {
        format!("{}/reply", self.every_gain())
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
        assert_eq!(
            k.parse_claim(&k.claim(3, "ab12", "z9")),
            Some((3, Some(("ab12".into(), "z9".into()))))
        );
        assert_eq!(k.parse_claim("platoon/p1/3/controller"), Some((3, None)));
        assert_eq!(k.parse_claim("platoon/p1/3/command"), None);
        assert!(Keys::new("a/b").is_err());
        assert!(Keys::new("").is_err());
    }
}
