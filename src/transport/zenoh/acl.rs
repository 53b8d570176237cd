//! Zenoh access control for a platoon, enforced by the hub its clients reach (the bridge, or a
//! `platoon router` between hosts) on what its clients send: only the bridge publishes measurements
//! and the run status, a controller publishes only its followers' commands, V2V, claims and gain
//! replies, an operator only gain requests, and observers only subscribe. The hub forwards the
//! lock-step space only to the bridge, controllers and routers (see `keys`).

use serde_json::{json, Value};

use super::keys::{Keys, Topic};

/// Who a subject is, by its Zenoh identity (a user name or a TLS certificate's common name).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Identity {
    User(String),
    CertCommonName(String),
}

/// What a subject may do.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Grant {
    /// A controller node for these followers (None: any follower).
    Controller(Option<Vec<usize>>),
    Observer,
    /// An observer that may also change gains (`platoon dashboard`'s gain panel).
    Operator,
    /// The bridge, as a client of a router: publishes measurements, V2V and the run status.
    Bridge,
    /// The router a bridge connects to: forwards what any controller or observer sends.
    Router,
}

const READ: [&str; 3] = [
    "declare_subscriber",
    "declare_liveliness_subscriber",
    "liveliness_query",
];
const EVERY_MESSAGE: [&str; 9] = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
];

fn rule(id: &str, keys: Vec<String>, messages: &[&str], flow: &str) -> Value {
    json!({"id": id, "key_exprs": keys, "messages": messages, "flows": [flow], "permission": "allow"})
}

fn subject(id: &str, who: &Identity) -> Value {
    match who {
        Identity::User(u) => json!({"id": id, "usernames": [u]}),
        Identity::CertCommonName(cn) => json!({"id": id, "cert_common_names": [cn]}),
    }
}

/// The `access_control` section for `subjects` of platoon `keys`; default deny.
///
/// Observers and operators get nothing of the lock-step space, neither to read nor forwarded:
/// what they see are the copies under `platoon/<p>/...`, and a controller may not read commands,
/// so no login but the bridge's side learns a claim's command key.
pub fn access_control(keys: &Keys, subjects: &[(Identity, Grant)]) -> Value {
    let prefix = keys.prefix();
    let mut rules = vec![
        rule("read", vec![format!("{prefix}/**")], &READ, "ingress"),
        rule("forwarded", vec!["**".into()], &EVERY_MESSAGE, "egress"),
        rule(
            "forwarded-lockstep",
            vec![keys.lockstep_space()],
            &EVERY_MESSAGE,
            "egress",
        ),
        rule(
            "observer-token",
            vec![keys.observers()],
            &["liveliness_token"],
            "ingress",
        ),
    ];
    let (mut subject_list, mut policies) = (Vec::new(), Vec::new());
    for (n, (who, grant)) in subjects.iter().enumerate() {
        let id = format!("subject-{n}");
        subject_list.push(subject(&id, who));
        let mut policy = Policy {
            id: &id,
            rules: &mut rules,
            granted: vec!["read".to_string(), "forwarded".to_string()],
        };
        policy.grant(keys, grant);
        policies.push(json!({"rules": policy.granted, "subjects": [id]}));
    }
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subject_list,
        "policies": policies,
    })
}

/// One subject's policy as it is drawn up: each rule it is granted joins the section's rules.
struct Policy<'a> {
    id: &'a str,
    rules: &'a mut Vec<Value>,
    /// The rules' ids, the shared ones included.
    granted: Vec<String>,
}

impl Policy<'_> {
    /// Grants the subject `messages` on `keys`, as its own rule `name`.
    fn add(&mut self, name: &str, keys: Vec<String>, messages: &[&str]) {
        let name = format!("{}-{name}", self.id);
        self.rules.push(rule(&name, keys, messages, "ingress"));
        self.granted.push(name);
    }

    /// What `grant` allows on platoon `keys`.
    fn grant(&mut self, keys: &Keys, grant: &Grant) {
        if matches!(grant, Grant::Operator | Grant::Router) {
            self.add("edit", vec![keys.every_gain()], &["put"]);
        }
        match grant {
            Grant::Router => self.add("lockstep-read", vec![keys.lockstep_space()], &READ),
            Grant::Bridge => self.bridge(keys),
            _ => {}
        }
        match grant {
            Grant::Controller(followers) => self.controller(keys, followers.as_deref(), true),
            Grant::Router => self.controller(keys, None, false),
            _ => {}
        }
        if matches!(grant, Grant::Observer | Grant::Operator | Grant::Router) {
            self.granted.push("observer-token".into());
        }
        if !matches!(grant, Grant::Observer | Grant::Operator) {
            self.granted.push("forwarded-lockstep".into());
        }
    }

    /// The bridge's: it publishes the measurements, V2V, status and copies, and reads commands.
    fn bridge(&mut self, keys: &Keys) {
        self.add(
            "publish",
            vec![
                keys.every_lockstep(Topic::Measurement),
                keys.every_lockstep(Topic::V2v),
                keys.lockstep_status(),
                keys.every(Topic::Measurement),
                keys.every(Topic::Command),
                keys.every(Topic::V2v),
                keys.status(),
                keys.live(),
                keys.every_gain_reply(),
            ],
            &["put"],
        );
        // Commands, and the gain requests no controller of ours takes (sumo_cc followers).
        self.add(
            "lockstep-read",
            vec![keys.every_lockstep(Topic::Command), keys.every_gain()],
            &READ,
        );
        self.add("token", vec![keys.bridge()], &["liveliness_token"]);
    }

    /// A controller's for `followers` (None: any), or a router's: what a controller publishes and
    /// claims, and, when `reads`, what it subscribes to.
    fn controller(&mut self, keys: &Keys, followers: Option<&[usize]>, reads: bool) {
        let per = |f: &dyn Fn(usize) -> String, every: String| match followers {
            None => vec![every],
            Some(v) => v.iter().map(|&i| f(i)).collect::<Vec<_>>(),
        };
        let mut out = per(
            &|i| keys.lockstep(i, Topic::Command),
            keys.every_lockstep(Topic::Command),
        );
        out.extend(per(
            &|i| keys.lockstep(i, Topic::V2v),
            keys.every_lockstep(Topic::V2v),
        ));
        out.extend(per(
            &|i| keys.vehicle(i, Topic::V2v),
            keys.every(Topic::V2v),
        ));
        out.extend(per(&|i| keys.gain_reply(i), keys.every_gain_reply()));
        self.add("publish", out, &["put"]);
        if reads {
            let mut read = per(
                &|i| keys.lockstep(i, Topic::Measurement),
                keys.every_lockstep(Topic::Measurement),
            );
            read.extend(per(&|i| keys.gain(i), keys.every_gain()));
            read.extend([keys.every_lockstep(Topic::V2v), keys.lockstep_status()]);
            self.add("lockstep-read", read, &READ);
        }
        let claims = per(
            &|i| format!("{}/**", keys.vehicle(i, Topic::Controller)),
            format!("{}/**", keys.every(Topic::Controller)),
        );
        self.add("claim", claims, &["liveliness_token"]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_controller_is_granted_only_its_followers_keys() {
        let keys = Keys::new("p").unwrap();
        let acl = access_control(
            &keys,
            &[(
                Identity::CertCommonName("node-a".into()),
                Grant::Controller(Some(vec![2])),
            )],
        );
        let text = acl.to_string();
        assert!(text.contains("\"platoon/p/@lockstep/2/command\""), "{text}");
        assert!(
            text.contains("\"platoon/p/@lockstep/2/measurement\""),
            "{text}"
        );
        assert!(text.contains("platoon/p/2/controller/**"), "{text}");
        assert!(!text.contains("platoon/p/@lockstep/1/"), "{text}");
        let rules = acl["rules"].as_array().unwrap();
        let read = rules.iter().find(|r| r["id"] == "subject-0-lockstep-read");
        assert!(!read.unwrap().to_string().contains("command"), "{text}");
        let mut c = zenoh::Config::default();
        c.insert_json5("access_control", &text)
            .expect("Zenoh accepts the section");
    }

    #[test]
    fn an_operator_may_request_gains_and_nothing_else_a_controller_answers_only_its_own() {
        let keys = Keys::new("p").unwrap();
        let acl = access_control(
            &keys,
            &[
                (Identity::User("operator".into()), Grant::Operator),
                (
                    Identity::CertCommonName("node-a".into()),
                    Grant::Controller(Some(vec![2])),
                ),
            ],
        );
        let rules = acl["rules"].as_array().unwrap();
        let rule = |id: &str| rules.iter().find(|r| r["id"] == id).unwrap().to_string();
        assert!(rule("subject-0-edit").contains("\"platoon/p/@lockstep/*/gain\""));
        let operator = acl["policies"][0]["rules"].to_string();
        assert!(operator.contains("subject-0-edit") && !operator.contains("publish"));
        assert!(!operator.contains("lockstep"), "{operator}");
        let node = rule("subject-1-publish");
        assert!(node.contains("platoon/p/2/gain/reply") && !node.contains("platoon/p/1/gain"));
        let mut c = zenoh::Config::default();
        c.insert_json5("access_control", &acl.to_string())
            .expect("Zenoh accepts the section");
    }

    #[test]
    fn a_bridge_behind_a_router_may_publish_measurements_and_a_router_forwards_controllers() {
        let keys = Keys::new("p").unwrap();
        let acl = access_control(
            &keys,
            &[
                (Identity::CertCommonName("bridge".into()), Grant::Bridge),
                (Identity::CertCommonName("router".into()), Grant::Router),
            ],
        );
        let text = acl.to_string();
        for key in [
            "platoon/p/@lockstep/*/measurement",
            "platoon/p/@lockstep/status",
            "platoon/p/*/measurement",
            "platoon/p/status",
            "platoon/p/bridge",
            "platoon/p/@lockstep/*/command",
            "platoon/p/*/controller/**",
        ] {
            assert!(text.contains(&format!("\"{key}\"")), "{key}: {text}");
        }
        let policies = acl["policies"].as_array().unwrap();
        let bridge = policies[0]["rules"].to_string();
        assert!(bridge.contains("subject-0-publish") && !bridge.contains("observer-token"));
        let router = policies[1]["rules"].to_string();
        assert!(router.contains("subject-1-claim") && router.contains("observer-token"));
        let mut c = zenoh::Config::default();
        c.insert_json5("access_control", &text)
            .expect("Zenoh accepts the section");
    }

    #[test]
    fn an_observer_is_neither_granted_nor_forwarded_the_lock_step_space() {
        let keys = Keys::new("p").unwrap();
        let acl = access_control(
            &keys,
            &[(Identity::User("observer".into()), Grant::Observer)],
        );
        let observer = acl["policies"][0]["rules"].to_string();
        assert_eq!(observer, r#"["read","forwarded","observer-token"]"#);
        let rules = acl["rules"].as_array().unwrap();
        let read = rules.iter().find(|r| r["id"] == "read").unwrap();
        assert_eq!(read["key_exprs"].to_string(), r#"["platoon/p/**"]"#);
    }
}
