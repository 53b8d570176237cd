//! What the dashboard remembers of a run, bounded: the last minute of live frames, the latest
//! status and the last gain replies; and the fan-out of each new message to the open pages.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use serde::Deserialize;
use tokio::sync::{broadcast, watch};

use crate::transport::RunState;

/// Simulated seconds of frames a page that connects late receives.
pub const HISTORY_S: f64 = 60.0;
/// At most this many frames are kept, whatever their times say (3000 frames make 60 s at 20 ms).
pub const MAX_FRAMES: usize = 4000;
/// Gain replies kept for a late page.
pub const MAX_REPLIES: usize = 100;
/// Messages queued per page; a page further behind skips the oldest (it is told how many).
pub const QUEUE: usize = 1024;

/// Which key a message came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Frame,
    Status,
    Reply,
    /// The frames this dashboard missed so far (dropped while it lagged), made here.
    Gaps,
}

impl Kind {
    /// The server-sent event name.
    pub fn event(self) -> &'static str {
        match self {
            Kind::Frame => "frame",
            Kind::Status => "status",
            Kind::Reply => "reply",
            Kind::Gaps => "gaps",
        }
    }
}

/// One message as JSON text, shared by every page.
#[derive(Clone, Debug)]
pub struct Message {
    pub kind: Kind,
    pub json: Arc<str>,
}

/// What a page that connects now is sent before the live messages.
#[derive(Debug, Default)]
pub struct Snapshot {
    pub frames: Vec<Arc<str>>,
    pub status: Option<Arc<str>>,
    pub replies: Vec<Arc<str>>,
    pub gaps: Option<Arc<str>>,
}

/// The fields of a live frame the history needs.
#[derive(Deserialize)]
struct Stamp {
    step: u64,
    time_s: Option<f64>,
    #[serde(default)]
    every_steps: u64,
    followers: Vec<serde_json::Value>,
}

/// The frames missed, from the step numbers: `missed_frames` in `gaps` runs, the last one
/// between `last_gap_steps`.
#[derive(Default, serde::Serialize)]
struct Gaps {
    missed_frames: u64,
    gaps: u64,
    last_gap_steps: Option<[u64; 2]>,
}

/// The fields of a run status the history needs.
#[derive(Deserialize)]
struct State {
    state: RunState,
    followers: usize,
}

#[derive(Default)]
struct Kept {
    frames: VecDeque<(f64, Arc<str>)>,
    status: Option<Arc<str>>,
    replies: VecDeque<Arc<str>>,
    followers: usize,
    last_step: Option<u64>,
    gaps: Gaps,
}

/// The run's recent messages and their subscribers.
pub struct Hub {
    kept: Mutex<Kept>,
    tx: broadcast::Sender<Message>,
    done: watch::Sender<Option<RunState>>,
}

impl Default for Hub {
    fn default() -> Self {
        Self::new()
    }
}

impl Hub {
    pub fn new() -> Self {
        Self {
            kept: Mutex::new(Kept::default()),
            tx: broadcast::channel(QUEUE).0,
            done: watch::channel(None).0,
        }
    }

    /// Takes in one payload from `kind`'s key; a payload that is not that message is refused with the reason.
    pub fn push(&self, kind: Kind, bytes: &[u8]) -> Result<(), String> {
        let text = std::str::from_utf8(bytes).map_err(|e| e.to_string())?;
        let json: Arc<str> = Arc::from(text.trim());
        let mut kept = self.kept.lock().expect("history lock");
        match kind {
            Kind::Frame => {
                let s: Stamp = serde_json::from_str(&json).map_err(|e| e.to_string())?;
                let t = s.time_s.unwrap_or(f64::NAN);
                kept.followers = kept.followers.max(s.followers.len());
                if let Some(g) = kept.missed(s.step, s.every_steps) {
                    let _ = self.tx.send(g);
                }
                kept.frames.push_back((t, json.clone()));
                let newest = kept
                    .frames
                    .iter()
                    .rev()
                    .find_map(|(t, _)| t.is_finite().then_some(*t));
                while kept.frames.len() > MAX_FRAMES
                    || newest
                        .zip(kept.frames.front())
                        .is_some_and(|(n, (t, _))| *t < n - HISTORY_S)
                {
                    kept.frames.pop_front();
                }
            }
            Kind::Status => {
                let s: State = serde_json::from_str(&json).map_err(|e| e.to_string())?;
                kept.followers = kept.followers.max(s.followers);
                kept.status = Some(json.clone());
                if s.state.is_final() {
                    self.done.send_replace(Some(s.state));
                }
            }
            Kind::Gaps => return Err("gap counts are the dashboard's own, not a key's".into()),
            Kind::Reply => {
                serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(&json)
                    .map_err(|e| e.to_string())?;
                kept.replies.push_back(json.clone());
                if kept.replies.len() > MAX_REPLIES {
                    kept.replies.pop_front();
                }
            }
        }
        // Sent under the lock: a page subscribing now gets each message once, in the snapshot or live.
        let _ = self.tx.send(Message { kind, json });
        Ok(())
    }

    /// The kept messages and a receiver of every later one.
    pub fn subscribe(&self) -> (Snapshot, broadcast::Receiver<Message>) {
        let kept = self.kept.lock().expect("history lock");
        let snap = Snapshot {
            frames: kept.frames.iter().map(|(_, j)| j.clone()).collect(),
            status: kept.status.clone(),
            replies: kept.replies.iter().cloned().collect(),
            gaps: (kept.gaps.gaps > 0).then(|| kept.gaps_json()),
        };
        (snap, self.tx.subscribe())
    }

    /// The number of followers the run has said it has (0 before its first frame or status).
    pub fn followers(&self) -> usize {
        self.kept.lock().expect("history lock").followers
    }

    /// Becomes the run's final state once its status says so.
    pub fn done(&self) -> watch::Receiver<Option<RunState>> {
        self.done.subscribe()
    }
}

impl Kept {
    /// Books a frame at `step`; the gaps message when frames before it are missing.
    fn missed(&mut self, step: u64, every: u64) -> Option<Message> {
        let last = self.last_step.replace(step)?;
        if every == 0 || step <= last + every {
            return None;
        }
        self.gaps.missed_frames += (step - last) / every - 1;
        self.gaps.gaps += 1;
        self.gaps.last_gap_steps = Some([last, step]);
        Some(Message {
            kind: Kind::Gaps,
            json: self.gaps_json(),
        })
    }

    fn gaps_json(&self) -> Arc<str> {
        serde_json::to_string(&self.gaps)
            .expect("counts serialise")
            .into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(step: u64) -> String {
        format!(
            r#"{{"step":{step},"time_s":{},"steps_planned":1,"followers":[{{"vehicle":1}}]}}"#,
            step as f64 * 0.25
        )
    }

    #[test]
    fn keeps_the_last_minute_of_frames_and_nothing_more() {
        let hub = Hub::new();
        for step in 0..10_000 {
            hub.push(Kind::Frame, frame(step).as_bytes()).unwrap();
        }
        let (snap, _) = hub.subscribe();
        // 60 s at 0.25 s (exact in binary): 241 frames, the newest at 2499.75 s.
        assert_eq!(snap.frames.len(), 241);
        assert!(snap.frames.last().unwrap().contains("\"step\":9999"));
        assert!(snap.frames[0].contains("\"step\":9759"));
        assert_eq!(hub.followers(), 1);
    }

    #[test]
    fn frames_without_times_are_still_bounded() {
        let hub = Hub::new();
        let f = r#"{"step":1,"time_s":null,"steps_planned":1,"followers":[]}"#;
        for _ in 0..(MAX_FRAMES + 10) {
            hub.push(Kind::Frame, f.as_bytes()).unwrap();
        }
        assert_eq!(hub.subscribe().0.frames.len(), MAX_FRAMES);
    }

    #[test]
    fn a_subscriber_sees_later_messages_and_the_final_state() {
        let hub = Hub::new();
        let (_, mut rx) = hub.subscribe();
        let done = hub.done();
        hub.push(Kind::Reply, br#"{"vehicle":3,"accepted":true}"#)
            .unwrap();
        let status = r#"{"state":"finished","steps_run":3,"steps_planned":2,"followers":8}"#;
        hub.push(Kind::Status, status.as_bytes()).unwrap();
        assert_eq!(rx.try_recv().unwrap().kind, Kind::Reply);
        assert_eq!(&*rx.try_recv().unwrap().json, status);
        assert_eq!(*done.borrow(), Some(RunState::Finished));
        assert_eq!(hub.followers(), 8);
        assert_eq!(hub.subscribe().0.replies.len(), 1);
    }

    #[test]
    fn payloads_that_are_not_their_message_are_refused() {
        let hub = Hub::new();
        assert!(hub.push(Kind::Frame, b"not json").is_err());
        assert!(hub.push(Kind::Status, br#"{"state":"running"}"#).is_err());
        assert!(hub.push(Kind::Reply, b"[1]").is_err());
        assert!(hub.subscribe().0.frames.is_empty());
    }

    #[test]
    fn missing_frames_are_counted_from_the_step_numbers() {
        let hub = Hub::new();
        let (_, mut rx) = hub.subscribe();
        let f = |step: u64| {
            format!(
                r#"{{"step":{step},"time_s":0.0,"steps_planned":1,"every_steps":20,"followers":[]}}"#
            )
        };
        for step in [0, 20, 40, 100, 120, 200] {
            hub.push(Kind::Frame, f(step).as_bytes()).unwrap();
        }
        let gaps: Vec<String> = std::iter::from_fn(|| rx.try_recv().ok())
            .filter(|m| m.kind == Kind::Gaps)
            .map(|m| m.json.to_string())
            .collect();
        assert_eq!(
            gaps,
            [
                r#"{"missed_frames":2,"gaps":1,"last_gap_steps":[40,100]}"#,
                r#"{"missed_frames":5,"gaps":2,"last_gap_steps":[120,200]}"#
            ]
        );
        assert_eq!(hub.subscribe().0.gaps.as_deref(), Some(gaps[1].as_str()));
    }
}
