//! Zenoh access control for a platoon, enforced by the hub its clients reach (the bridge, or a
//! `platoon router` between hosts) on what its clients send: only the bridge publishes measurements
//! and the run status, a controller publishes only its followers' commands, V2V, claims and gain
//! replies, an operator only gain requests, and observers only subscribe. Everything the hub forwards to its clients is allowed.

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
pub fn access_control(keys: &Keys, subjects: &[(Identity, Grant)]) -> Value {
    let prefix = keys.prefix();
    let mut rules = vec![
        rule("read", vec![format!("{prefix}/**")], &READ, "ingress"),
        rule("forwarded", vec!["**".into()], &EVERY_MESSAGE, "egress"),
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
        let mut granted = vec!["read".to_string(), "forwarded".to_string()];
        let controller = match grant {
            Grant::Controller(followers) => Some(followers.as_ref()),
            Grant::Router => Some(None),
            Grant::Observer | Grant::Operator | Grant::Bridge => None,
        };
        if matches!(grant, Grant::Observer | Grant::Operator | Grant::Router) {
            granted.push("observer-token".into());
        }
        if matches!(grant, Grant::Operator | Grant::Router) {
            let edit = format!("{id}-edit");
            rules.push(rule(&edit, vec![keys.every_gain()], &["put"], "ingress"));
            granted.push(edit);
        }
        if *grant == Grant::Bridge {
            let (publish, token) = (format!("{id}-publish"), format!("{id}-token"));
            let out = vec![
                keys.every(Topic::Measurement),
                keys.every(Topic::V2v),
                keys.status(),
                keys.live(),
                keys.every_gain_reply(),
            ];
            rules.push(rule(&publish, out, &["put"], "ingress"));
            rules.push(rule(
                &token,
                vec![keys.bridge()],
                &["liveliness_token"],
                "ingress",
            ));
            granted.extend([publish, token]);
        }
        if let Some(followers) = controller {
            let per = |topic: Topic| match followers {
                None => vec![keys.every(topic)],
                Some(f) => f.iter().map(|&i| keys.vehicle(i, topic)).collect(),
            };
            let (publish, claim) = (format!("{id}-publish"), format!("{id}-claim"));
            let mut out = per(Topic::Command);
            out.extend(per(Topic::V2v));
            out.extend(match followers {
                None => vec![keys.every_gain_reply()],
                Some(f) => f.iter().map(|&i| keys.gain_reply(i)).collect(),
            });
            rules.push(rule(&publish, out, &["put"], "ingress"));
            let claims = per(Topic::Controller)
                .into_iter()
                .map(|k| format!("{k}/**"))
                .collect();
            rules.push(rule(&claim, claims, &["liveliness_token"], "ingress"));
            granted.extend([publish, claim]);
        }
        policies.push(json!({"rules": granted, "subjects": [id]}));
    }
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subject_list,
        "policies": policies,
    })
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
        assert!(text.contains("platoon/p/2/command"), "{text}");
        assert!(text.contains("platoon/p/2/controller/**"), "{text}");
        assert!(!text.contains("platoon/p/1/command"), "{text}");
        assert!(!text.contains("measurement"), "{text}");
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
        assert!(rule("subject-0-edit").contains("\"platoon/p/*/gain\""));
        let operator = acl["policies"][0]["rules"].to_string();
        assert!(operator.contains("subject-0-edit") && !operator.contains("publish"));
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
            "platoon/p/*/measurement",
            "platoon/p/status",
            "platoon/p/bridge",
            "platoon/p/*/command",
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
}
