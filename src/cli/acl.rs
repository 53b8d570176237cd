//! `platoon zenoh-acl`: the access-control section of a secured multi-host bridge's or router's Zenoh configuration.

use std::path::PathBuf;

use crate::transport::zenoh::acl::{self, Grant, Identity};
use crate::transport::zenoh::Keys;
use crate::InputError;

/// Arguments of `platoon zenoh-acl`.
#[derive(clap::Args, Debug, Clone)]
pub struct AclArgs {
    /// Scenario file (TOML): gives the platoon name and its followers
    pub scenario: PathBuf,
    /// Key prefix: keys are platoon/<PLATOON>/... [default: the scenario name]
    #[arg(long, value_name = "NAME")]
    pub platoon: Option<String>,
    /// A controller host's certificate common name and the followers it may command, e.g. node-a=1,2,3 (repeatable)
    #[arg(long, value_name = "CN=LIST")]
    pub controller: Vec<String>,
    /// An observer's certificate common name: it may only subscribe (repeatable)
    #[arg(long, value_name = "CN")]
    pub observer: Vec<String>,
    /// An operator's certificate common name: it may subscribe and request gain changes (repeatable)
    #[arg(long, value_name = "CN")]
    pub operator: Vec<String>,
    /// For a router's configuration: the bridge's certificate common name; it may publish measurements, V2V and the run status
    #[arg(long, value_name = "CN")]
    pub bridge: Option<String>,
    /// For the configuration of a bridge behind a router: the router's common name; it forwards every controller's and observer's messages
    #[arg(long, value_name = "CN")]
    pub router: Option<String>,
}

fn bad(args: &AclArgs, key: &str, reason: String) -> anyhow::Error {
    InputError::new(&args.scenario, key, reason).into()
}

/// Prints `{"access_control": {...}}` for the bridge's or the router's configuration file.
pub fn zenoh_acl(args: &AclArgs) -> anyhow::Result<i32> {
    let scenario = crate::scenario::Scenario::load(&args.scenario)?;
    let n = scenario.follower_count();
    let keys = Keys::new(args.platoon.as_deref().unwrap_or(&scenario.name))?;
    let mut subjects = Vec::new();
    let mut held = vec![None::<String>; n + 1];
    for c in &args.controller {
        let Some((cn, list)) = c.split_once('=') else {
            return Err(bad(args, "--controller", format!("{c:?} is not CN=LIST")));
        };
        let mut followers = Vec::new();
        for f in list.split(',') {
            let i: usize = f
                .trim()
                .parse()
                .ok()
                .filter(|i| (1..=n).contains(i))
                .ok_or_else(|| {
                    bad(
                        args,
                        "--controller",
                        format!("{cn}: {f:?} is not a follower 1..={n}"),
                    )
                })?;
            if let Some(other) = held[i].replace(cn.to_string()) {
                return Err(bad(
                    args,
                    "--controller",
                    format!("follower {i} is given to both {other} and {cn}"),
                ));
            }
            followers.push(i);
        }
        subjects.push((
            Identity::CertCommonName(cn.into()),
            Grant::Controller(Some(followers)),
        ));
    }
    for cn in &args.observer {
        subjects.push((Identity::CertCommonName(cn.clone()), Grant::Observer));
    }
    for cn in &args.operator {
        subjects.push((Identity::CertCommonName(cn.clone()), Grant::Operator));
    }
    if let Some(cn) = &args.bridge {
        subjects.push((Identity::CertCommonName(cn.clone()), Grant::Bridge));
    }
    if let Some(cn) = &args.router {
        subjects.push((Identity::CertCommonName(cn.clone()), Grant::Router));
    }
    if subjects.is_empty() {
        return Err(bad(
            args,
            "--controller",
            "name at least one controller, observer, bridge or router".into(),
        ));
    }
    let section = serde_json::json!({ "access_control": acl::access_control(&keys, &subjects) });
    println!("{}", serde_json::to_string_pretty(&section)?);
    Ok(0)
}
