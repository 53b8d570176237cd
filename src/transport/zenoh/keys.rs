//! The key space of one platoon: every key a bridge, a controller node or an observer uses.
//!
//! Two spaces. The lock-step exchange lives under the verbatim chunk `@lockstep`, which no
//! wildcard matches (`platoon/<p>/**` does not reach it) and the access control opens only to the
//! bridge, the controllers and the router: reliable, blocking, real-time. Everything observers
//! read is a copy under `platoon/<p>/...`, put at low priority and dropped rather than queued, so a
//! slow or stalled observer never pushes back on the exchange.
//!
//! ```text
//! platoon/<p>/@lockstep/<i>/measurement      bridge -> controller of follower i (i = 1..=N), JSON Measurement
//! platoon/<p>/@lockstep/<i>/command         controller of follower i -> bridge, JSON Command, with the
//!                                            claim's secret as attachment (its digest is in the claim token)
//! platoon/<p>/@lockstep/<j>/v2v              vehicle j's broadcast, j = 0..=N, JSON V2v
//! platoon/<p>/@lockstep/status               bridge -> controllers, JSON RunStatus
//! platoon/<p>/@lockstep/<i>/gain             operator -> controller of follower i, JSON GainRequest
//!
//! platoon/<p>/<i>/measurement, <i>/command, <j>/v2v, status   the observers' copies (dropped when congested)
//! platoon/<p>/live                           bridge -> watchers, every 20 ms of simulated time, JSON LiveFrame
//! platoon/<p>/<i>/gain/reply                 controller of follower i -> operator, JSON GainReply
//! platoon/<p>/<i>/controller/<fingerprint>/<zid>/<digest>   liveliness token: session <zid> claims
//!                                            follower i, running the scenario with that fingerprint
//! platoon/<p>/bridge                         liveliness token of the bridge
//! platoon/<p>/observer/<id>                  liveliness token of an observer (e.g. watch_platoon.py)
//! ```

use sha2::Digest;

/// The verbatim chunk of the lock-step space.
pub const LOCKSTEP: &str = "@lockstep";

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

/// A well-formed claim: the scenario's fingerprint, the claiming session and its secret's digest.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Claim {
    pub fingerprint: String,
    pub zid: String,
    pub digest: String,
    /// The verifying key of the session's V2V signatures, hex (`signing`).
    pub broadcast_key: String,
}

/// The digest a claim token carries for the secret its commands carry (hex, 128 bits of SHA-256).
pub fn digest(secret: &str) -> String {
    hex::encode(&sha2::Sha256::digest(secret.as_bytes())[..16])
}

/// A fresh per-claim secret: 128 random bits, hex.
pub fn new_secret() -> String {
    hex::encode(rand::random::<[u8; 16]>())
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
            !name.is_empty() && !name.starts_with('@') && !name.contains(['/', '*', '$', '?', '#']),
            "platoon name {name:?} cannot be a Zenoh key chunk: it must be non-empty, not start with '@', and have no '/', '*', '$', '?' or '#' (choose one with --platoon)"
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

    /// Follower `vehicle`'s (or vehicle j's) key of `topic` in the lock-step space.
    pub fn lockstep(&self, vehicle: usize, topic: Topic) -> String {
        format!("{}/{LOCKSTEP}/{vehicle}/{}", self.prefix, topic.as_str())
    }

    /// The wildcard over every vehicle's lock-step `topic`.
    pub fn every_lockstep(&self, topic: Topic) -> String {
        format!("{}/{LOCKSTEP}/*/{}", self.prefix, topic.as_str())
    }

    /// The whole lock-step space.
    pub fn lockstep_space(&self) -> String {
        format!("{}/{LOCKSTEP}/**", self.prefix)
    }

    /// The lock-step run-status key (the controllers').
    pub fn lockstep_status(&self) -> String {
        format!("{}/{LOCKSTEP}/status", self.prefix)
    }

    /// The liveliness key by which a session claims follower `vehicle`: `claim`'s scenario
    /// fingerprint, session id, the digest of the secret its commands carry and the verifying key
    /// of its broadcasts' signatures.
    pub fn claim(&self, vehicle: usize, claim: &Claim) -> String {
        let Claim {
            fingerprint,
            zid,
            digest,
            broadcast_key,
        } = claim;
        format!(
            "{}/{fingerprint}/{zid}/{digest}/{broadcast_key}",
            self.vehicle(vehicle, Topic::Controller)
        )
    }

    /// The wildcard over every follower's claims.
    pub fn every_claim(&self) -> String {
        format!("{}/**", self.every(Topic::Controller))
    }

    /// The follower and claim of a claim key; the claim is `None` when the key under
    /// `<i>/controller` is not `<fingerprint>/<zid>/<digest>/<broadcast key>`.
    pub fn parse_claim(&self, key: &str) -> Option<(usize, Option<Claim>)> {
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
                [fp, zid, digest, key] if [fp, zid, digest, key].iter().all(|p| !p.is_empty()) => {
                    Some(Claim {
                        fingerprint: fp.into(),
                        zid: zid.into(),
                        digest: digest.into(),
                        broadcast_key: key.into(),
                    })
                }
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

    /// Follower `vehicle`'s gain-request key (lock-step space: only controllers read it).
    pub fn gain(&self, vehicle: usize) -> String {
        format!("{}/{LOCKSTEP}/{vehicle}/gain", self.prefix)
    }

    /// Follower `vehicle`'s gain-reply key (an observers' key: the operator reads it).
    pub fn gain_reply(&self, vehicle: usize) -> String {
        format!("{}/{vehicle}/gain/reply", self.prefix)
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
        format!("{}/{LOCKSTEP}/*/gain", self.prefix)
    }

    /// The wildcard over every follower's gain replies.
    pub fn every_gain_reply(&self) -> String {
        format!("{}/*/gain/reply", self.prefix)
    }

    /// The bridge's liveliness key.
    pub fn bridge(&self) -> String {
        format!("{}/bridge", self.prefix)
    }

    /// The wildcard over observers' liveliness keys.
    pub fn observers(&self) -> String {
        format!("{}/observer/*", self.prefix)
    }

    /// The vehicle number in an observers' per-vehicle key of `topic`, if the key is one.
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
        let claim = Claim {
            fingerprint: "ab12".into(),
            zid: "z9".into(),
            digest: "d0".into(),
            broadcast_key: "k1".into(),
        };
        assert_eq!(k.parse_claim(&k.claim(3, &claim)), Some((3, Some(claim))));
        assert_eq!(k.parse_claim("platoon/p1/3/controller"), Some((3, None)));
        assert_eq!(
            k.parse_claim("platoon/p1/3/controller/ab12/z9"),
            Some((3, None))
        );
        assert_eq!(
            k.parse_claim("platoon/p1/3/controller/ab12/z9/d0"),
            Some((3, None))
        );
        assert_eq!(
            k.lockstep(3, Topic::Command),
            "platoon/p1/@lockstep/3/command"
        );
        assert_eq!(digest("s3").len(), 32);
        assert_ne!(new_secret(), new_secret());
        assert_eq!(k.parse_claim("platoon/p1/3/command"), None);
        assert!(Keys::new("a/b").is_err());
        assert!(Keys::new("").is_err());
        assert!(Keys::new("@p").is_err());
    }

    #[test]
    fn no_wildcard_under_the_prefix_reaches_the_lock_step_space() {
        use zenoh::key_expr::KeyExpr;
        let k = Keys::new("p").unwrap();
        let everything = KeyExpr::new(format!("{}/**", k.prefix())).unwrap();
        for key in [
            k.lockstep(3, Topic::Measurement),
            k.lockstep(3, Topic::Command),
            k.lockstep(0, Topic::V2v),
            k.lockstep_status(),
            k.gain(3),
        ] {
            let key = KeyExpr::new(key).unwrap();
            assert!(!everything.intersects(&key), "{key}");
            assert!(KeyExpr::new(k.lockstep_space()).unwrap().intersects(&key));
        }
        for key in [k.vehicle(3, Topic::Command), k.status(), k.gain_reply(3)] {
            assert!(everything.intersects(&KeyExpr::new(key).unwrap()));
        }
    }
}
