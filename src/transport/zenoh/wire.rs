//! The JSON encoding of every payload (serde_json with float_roundtrip: each f64 comes back bit for bit).
//!
//! JSON has no NaN or infinity: serde_json writes a non-finite number as `null`. A measurement or V2V
//! field that arrives as `null` decodes as NaN, so the controller sees a non-finite input and holds its
//! force exactly as it would in process. A command whose force is not a finite number is rejected.

use serde::{Deserialize, Serialize};

use crate::core::{Command, CommandStatus, Gain, GainEdit, Link, Measurement, Missing, Mode, V2v};
use crate::transport::RunState;

/// The run-status message on `platoon/<platoon>/status`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunStatus {
    pub state: RunState,
    /// Steps recorded so far (the last one is `steps_run - 1`).
    pub steps_run: u64,
    /// Steps the scenario plans (0..=steps_planned).
    pub steps_planned: u64,
    /// Number of followers.
    pub followers: usize,
    /// Why the run was refused or failed, when the bridge knows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// In the "running" status, with the radio on: vehicle j's broadcasts' verifying key (index
    /// j, hex; see `signing`), its claim's for a hosted follower, the bridge's for the rest.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub senders: Vec<String>,
}

/// An operator's request on `platoon/<platoon>/<i>/gain`: follower i's gain to a new value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainRequest {
    pub gain: Gain,
    pub value: f64,
}

/// A controller's answer on `platoon/<platoon>/<i>/gain/reply`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainReply {
    pub vehicle: usize,
    /// None when the request could not be read.
    pub gain: Option<Gain>,
    pub value: Option<f64>,
    /// The step from which the gain is in force, or at which it was refused.
    pub step: Option<u64>,
    pub accepted: bool,
    pub reason: Option<String>,
}

/// What the wire may carry for a Measurement: nulls stand for non-finite numbers.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MeasurementWire {
    seq: u64,
    time_s: Option<f64>,
    speed_mps: Option<f64>,
    accel_mps2: Option<f64>,
    preceding_speed_mps: Option<f64>,
    gap_m: Option<f64>,
    #[serde(default)]
    missing: Missing,
    #[serde(default)]
    link: Option<Link>,
}

/// A follower's step-k message: its measurement and, when manoeuvres change the platoon, its
/// place in it at that step (the step stamp is the measurement's `seq`).
#[derive(Serialize)]
struct StepOut<'a> {
    #[serde(flatten)]
    measurement: &'a Measurement,
    link: &'a Link,
}

/// Encodes follower i's step message into `buf`: the bare measurement without a link.
pub fn encode_step(m: &Measurement, link: Option<&Link>, buf: &mut Vec<u8>) {
    match link {
        Some(link) => encode(
            &StepOut {
                measurement: m,
                link,
            },
            buf,
        ),
        None => encode(m, buf),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct V2vWire {
    vehicle: u32,
    seq: u64,
    speed_mps: Option<f64>,
    accel_mps2: Option<f64>,
    desired_accel_mps2: Option<f64>,
}

/// What the wire may carry for a Command: the spacing error may be null (a held command on bad input).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CommandWire {
    seq: u64,
    force_n: f64,
    desired_accel_mps2: f64,
    spacing_error_m: Option<f64>,
    unmodelled_estimate_mps3: Option<f64>,
    triggered: bool,
    status: CommandStatus,
    #[serde(default)]
    mode: Option<Mode>,
    #[serde(default)]
    predecessor_v2v_seq: Option<u64>,
    #[serde(default)]
    gain_edit: Option<GainEdit>,
    #[serde(default)]
    gain_requests_overflowed: u32,
    #[serde(default)]
    supervised_from_n: Option<f64>,
}

fn nan(x: Option<f64>) -> f64 {
    x.unwrap_or(f64::NAN)
}

/// Appends the JSON of any message to `buf` (cleared first).
pub fn encode<T: Serialize>(msg: &T, buf: &mut Vec<u8>) {
    buf.clear();
    serde_json::to_writer(&mut *buf, msg).expect("serialising a plain struct cannot fail");
}

/// Decodes a measurement; nulls become NaN.
pub fn decode_measurement(bytes: &[u8]) -> Result<Measurement, String> {
    decode_step(bytes).map(|(m, _)| m)
}

/// Decodes a follower's step message: its measurement (nulls become NaN) and its link, if any.
pub fn decode_step(bytes: &[u8]) -> Result<(Measurement, Option<Link>), String> {
    let w: MeasurementWire = serde_json::from_slice(bytes).map_err(|e| e.to_string())?;
    let m = Measurement {
        seq: w.seq,
        time_s: nan(w.time_s),
        speed_mps: nan(w.speed_mps),
        accel_mps2: nan(w.accel_mps2),
        preceding_speed_mps: nan(w.preceding_speed_mps),
        gap_m: nan(w.gap_m),
        missing: w.missing,
    };
    Ok((m, w.link))
}

/// Decodes a V2V broadcast; null numbers become NaN.
pub fn decode_v2v(bytes: &[u8]) -> Result<V2v, String> {
    let w: V2vWire = serde_json::from_slice(bytes).map_err(|e| e.to_string())?;
    Ok(V2v {
        vehicle: w.vehicle,
        seq: w.seq,
        speed_mps: nan(w.speed_mps),
        accel_mps2: nan(w.accel_mps2),
        desired_accel_mps2: nan(w.desired_accel_mps2),
    })
}

/// Decodes a command and checks it can be applied: a finite force and desired acceleration, and
/// a status a controller may claim.
pub fn decode_command(bytes: &[u8]) -> Result<Command, String> {
    let w: CommandWire = serde_json::from_slice(bytes).map_err(|e| e.to_string())?;
    let c = Command {
        seq: w.seq,
        force_n: w.force_n,
        desired_accel_mps2: w.desired_accel_mps2,
        spacing_error_m: nan(w.spacing_error_m),
        unmodelled_estimate_mps3: w.unmodelled_estimate_mps3,
        triggered: w.triggered,
        status: w.status,
        mode: w.mode,
        predecessor_v2v_seq: w.predecessor_v2v_seq,
        gain_edit: w.gain_edit,
        gain_requests_overflowed: w.gain_requests_overflowed,
        supervised_from_n: w.supervised_from_n,
    };
    if !c.force_n.is_finite() {
        return Err(format!("force_n {} is not finite", c.force_n));
    }
    if !c.desired_accel_mps2.is_finite() {
        return Err(format!(
            "desired_accel_mps2 {} is not finite",
            c.desired_accel_mps2
        ));
    }
    if c.status == CommandStatus::HeldLate {
        return Err("status held_late is the bridge's fallback, not a controller's".into());
    }
    Ok(c)
}

/// Decodes a gain request.
pub fn decode_gain_request(bytes: &[u8]) -> Result<GainRequest, String> {
    serde_json::from_slice(bytes)
        .map_err(|e| format!("not a gain request {{\"gain\": ..., \"value\": ...}}: {e}"))
}

/// Decodes a run status.
pub fn decode_status(bytes: &[u8]) -> Result<RunStatus, String> {
    serde_json::from_slice(bytes).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_states_travel_as_the_strings_they_always_had() {
        let names = ["running", "finished", "failed", "refused"];
        let states = [
            RunState::Running,
            RunState::Finished,
            RunState::Failed,
            RunState::Refused,
        ];
        for (name, state) in names.into_iter().zip(states) {
            let text =
                format!(r#"{{"state":"{name}","steps_run":3,"steps_planned":9,"followers":2}}"#);
            let status = decode_status(text.as_bytes()).unwrap();
            assert_eq!((status.state, state.as_str()), (state, name));
            let mut buf = Vec::new();
            encode(&status, &mut buf);
            assert_eq!(String::from_utf8(buf).unwrap(), text);
        }
        assert!(decode_status(
            br#"{"state":"stopped","steps_run":0,"steps_planned":0,"followers":1}"#
        )
        .is_err());
    }

    #[test]
    fn non_finite_measurement_fields_travel_as_null_and_come_back_non_finite() {
        let m = Measurement {
            seq: 7,
            time_s: 0.007,
            speed_mps: f64::NAN,
            accel_mps2: f64::INFINITY,
            preceding_speed_mps: 1.0,
            gap_m: 4.0,
            missing: Missing::NONE,
        };
        let mut buf = Vec::new();
        encode(&m, &mut buf);
        let back = decode_measurement(&buf).unwrap();
        assert!(!back.is_finite());
        assert_eq!(back.gap_m, 4.0);
    }

    #[test]
    fn held_late_and_nan_commands_are_rejected() {
        let c = Command {
            status: CommandStatus::HeldLate,
            ..Command::INITIAL
        };
        let mut buf = Vec::new();
        encode(&c, &mut buf);
        assert!(decode_command(&buf).is_err());
        encode(
            &Command {
                force_n: f64::NAN,
                status: CommandStatus::Ok,
                ..c
            },
            &mut buf,
        );
        assert!(decode_command(&buf).is_err());
        assert!(decode_command(b"{\"seq\":1}").is_err());
        assert!(decode_command(b"not json").is_err());
    }
}
