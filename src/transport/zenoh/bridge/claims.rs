//! Who claims which follower: the claim tokens the bridge has seen, the secret that matches each
//! claim, and why the run is refused once a claim cannot be honoured. No I/O.

use std::collections::BTreeMap;
use std::path::PathBuf;

use crate::scenario::Scenario;
use crate::transport::zenoh::keys::{self, Claim};
use crate::InputError;

/// A claim's secret as a command carries it: 32 hex characters.
pub(super) type Secret = [u8; 32];

/// Per follower, the sessions that claim it and the secret that proved one of them.
pub(super) struct Claims {
    /// Whether follower i (index i - 1) has a controller of ours; the others are driven inside the world.
    hosted: Vec<bool>,
    /// Per follower, whether a controller holds it now (always, for one driven in the world).
    alive: Vec<bool>,
    /// The scenario's fingerprint: a claim under another is refused.
    fingerprint: String,
    scenario_path: PathBuf,
    /// Per follower, the sessions that claim it and their claims.
    claimants: Vec<BTreeMap<String, Claim>>,
    /// Per follower, the secret whose digest matched its claim's.
    verified: Vec<Option<Secret>>,
    /// Why the run cannot start, once a claim was refused.
    refusal: Option<String>,
}

impl Claims {
    /// No claim yet on `scenario`'s followers, of which those `hosted` have a controller of ours.
    pub fn new(scenario: &Scenario, hosted: Vec<bool>) -> Self {
        let n = hosted.len();
        Self {
            alive: hosted.iter().map(|h| !h).collect(),
            hosted,
            fingerprint: scenario.fingerprint(),
            scenario_path: scenario.path.clone(),
            claimants: vec![BTreeMap::new(); n],
            verified: vec![None; n],
            refusal: None,
        }
    }

    /// Per follower (index i - 1), whether it has a controller of ours.
    pub fn hosted(&self) -> &[bool] {
        &self.hosted
    }

    /// Whether follower `vehicle` is one of the platoon's and has a controller of ours.
    pub fn is_hosted(&self, vehicle: usize) -> bool {
        vehicle >= 1 && self.hosted.get(vehicle - 1) == Some(&true)
    }

    /// Whether follower `vehicle` has a controller now.
    pub fn is_alive(&self, vehicle: usize) -> bool {
        self.alive[vehicle - 1]
    }

    /// Whether any follower's controller is still in.
    pub fn any_alive(&self) -> bool {
        self.alive.iter().any(|&a| a)
    }

    /// The followers without a controller.
    pub fn missing(&self) -> Vec<usize> {
        (1..=self.alive.len())
            .filter(|&i| !self.alive[i - 1])
            .collect()
    }

    /// Books a claim on follower `vehicle`; one that cannot be honoured sets the refusal.
    pub fn book(
        &mut self,
        key: &str,
        vehicle: usize,
        claim: Option<Claim>,
        alive: bool,
        started: bool,
    ) {
        let n = self.alive.len();
        let Some(claim) = claim else {
            return self.refuse(format!("a controller claims follower {vehicle} with the malformed token {key} (expected .../controller/<fingerprint>/<zenoh id>/<digest>/<verifying key>)"));
        };
        let zid = claim.zid.clone();
        if !self.is_hosted(vehicle) {
            if alive {
                self.refuse(format!("controller {zid} claims follower {vehicle}, which has no controller of ours (followers 1..={n}; sumo_cc followers run inside SUMO)"));
            }
            return;
        }
        let held = &mut self.claimants[vehicle - 1];
        if !alive {
            held.remove(&zid);
            self.alive[vehicle - 1] = !held.is_empty();
            self.verified[vehicle - 1] = None;
            return;
        }
        if held.contains_key(&zid) {
            return;
        }
        if claim.fingerprint != self.fingerprint {
            let fingerprint = claim.fingerprint.clone();
            held.insert(zid.clone(), claim);
            return self.refuse(format!(
                "controller {zid} claims follower {vehicle} with scenario fingerprint {fingerprint}, but this bridge runs {} (another scenario file, --law or program version)",
                self.fingerprint
            ));
        }
        let others: Vec<String> = held.keys().cloned().collect();
        held.insert(zid.clone(), claim);
        self.verified[vehicle - 1] = None;
        self.alive[vehicle - 1] = true;
        if let Some(first) = others.first() {
            let when = if started {
                "during the run"
            } else {
                "before step 0"
            };
            self.refuse(format!(
                "follower {vehicle} is claimed by two controllers {when}: {first} and {zid}"
            ));
        }
    }

    fn refuse(&mut self, reason: String) {
        if self.refusal.is_none() {
            self.refusal = Some(reason);
        }
    }

    /// Why the run is refused, once a claim was.
    pub fn refusal(&self) -> Option<&str> {
        self.refusal.as_deref()
    }

    /// The refusal as bad input: before step 0 it is the controllers' fault, not the run's.
    pub fn input_error(&self, reason: String) -> InputError {
        InputError::new(&self.scenario_path, "controllers", reason)
    }

    /// Whether `secret` is follower `vehicle`'s claimed one: its digest is the claim's.
    pub fn claimed(&mut self, vehicle: usize, secret: &Option<Secret>) -> bool {
        let Some(secret) = secret else {
            return false;
        };
        if self.verified[vehicle - 1].as_ref() == Some(secret) {
            return true;
        }
        let Ok(text) = std::str::from_utf8(secret) else {
            return false;
        };
        let digest = keys::digest(text);
        let held = &self.claimants[vehicle - 1];
        let ok = held.len() == 1 && held.values().all(|c| c.digest == digest);
        if ok {
            self.verified[vehicle - 1] = Some(*secret);
        }
        ok
    }

    /// Each vehicle's broadcasts' verifying key: the claim's for a hosted follower (one claim
    /// each by then), `own` (the bridge's) for the leader and the followers driven in the world.
    pub fn senders(&self, own: &str) -> Vec<String> {
        let claimed = |i: usize| {
            self.claimants[i - 1]
                .values()
                .next()
                .map(|c| c.broadcast_key.clone())
                .unwrap_or_default()
        };
        (0..=self.hosted.len())
            .map(|j| {
                if j > 0 && self.hosted[j - 1] {
                    claimed(j)
                } else {
                    own.to_string()
                }
            })
            .collect()
    }
}
