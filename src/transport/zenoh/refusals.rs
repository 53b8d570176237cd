//! Refused Zenoh logins made visible. Zenoh reports them only through `tracing`, and nothing of
//! ours listens to it, so a refused client saw a timeout and the bridge said nothing.
//!
//! A tracing layer that records only a few of Zenoh's handshake events (every other event stays
//! disabled, as without it):
//! - accepting side: the link of each handshake (`Establishment Accept InitSyn/OpenSyn: <local> =>
//!   <peer>`, trace level), then a usrpwd failure (`UsrPwd extension - ...`, debug level, in
//!   `accept_link`'s task) becomes one stderr line naming the peer and the reason: the first
//!   [`PRINTED`], then only counted ([`summary`] gives the total);
//! - connecting side: the last reason a connection attempt failed, for the client's error.
//!
//! Memory is bounded: at most [`PENDING`] handshakes remembered, messages cut at [`MESSAGE_BYTES`].

use std::collections::VecDeque;
use std::fmt::{self, Write as _};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};

use tracing::level_filters::LevelFilter;
use tracing::subscriber::Interest;
use tracing::{Level, Metadata};
use tracing_subscriber::layer::{Context, SubscriberExt};

const ACCEPT: &str = "zenoh_transport::unicast::establishment::accept";
const OPEN: &str = "zenoh_transport::unicast::establishment::open";
const ORCHESTRATOR: &str = "zenoh::net::runtime::orchestrator";

/// Refusals printed one line each; later ones are only counted.
pub const PRINTED: u64 = 10;
/// Handshakes whose peer is remembered until they end in a refusal (oldest dropped first).
pub const PENDING: usize = 64;
/// How much of one Zenoh message is kept.
pub const MESSAGE_BYTES: usize = 512;

/// Who prints the refusal lines ("bridge", "router"), set by the first [`install`].
static WHO: OnceLock<&'static str> = OnceLock::new();
static REFUSED: AtomicU64 = AtomicU64::new(0);

#[derive(Clone, Copy, PartialEq, Eq)]
enum Key {
    Task(tokio::task::Id),
    Thread(std::thread::ThreadId),
}

fn key() -> Key {
    tokio::task::try_id().map_or_else(|| Key::Thread(std::thread::current().id()), Key::Task)
}

/// Handshakes in progress: who is on the other end.
static PEERS: Mutex<VecDeque<(Key, String)>> = Mutex::new(VecDeque::new());
/// Why the last outgoing connection attempt failed.
static LAST_FAILURE: Mutex<Option<String>> = Mutex::new(None);

/// Installs the layer once for the process; `who` names the lines a hub prints.
pub fn install(who: &'static str) {
    let _ = WHO.set(who);
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let subscriber = tracing_subscriber::registry().with(Refusals);
        // Fails only when another subscriber is installed; it then keeps Zenoh's events.
        let _ = tracing::subscriber::set_global_default(subscriber);
    });
}

/// The events this layer reads.
fn wanted(m: &Metadata<'_>) -> bool {
    m.is_event()
        && match m.target() {
            ACCEPT => *m.level() >= Level::DEBUG, // DEBUG and TRACE
            OPEN => *m.level() == Level::ERROR,
            ORCHESTRATOR => matches!(*m.level(), Level::DEBUG | Level::WARN),
            _ => false,
        }
}

struct Refusals;

impl<S: tracing::Subscriber> tracing_subscriber::Layer<S> for Refusals {
    fn register_callsite(&self, m: &'static Metadata<'static>) -> Interest {
        if wanted(m) {
            Interest::always()
        } else {
            Interest::never()
        }
    }

    fn enabled(&self, m: &Metadata<'_>, _: Context<'_, S>) -> bool {
        wanted(m)
    }

    fn max_level_hint(&self) -> Option<LevelFilter> {
        Some(LevelFilter::TRACE)
    }

    fn on_event(&self, event: &tracing::Event<'_>, _: Context<'_, S>) {
        let mut v = Message(Bounded(String::new()));
        event.record(&mut v);
        let text = v.0 .0;
        match event.metadata().target() {
            ACCEPT => accepted(*event.metadata().level(), &text),
            _ => connect_failed(&text),
        }
    }
}

/// A string that stops growing at MESSAGE_BYTES (formatting then stops too).
struct Bounded(String);

impl fmt::Write for Bounded {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let room = MESSAGE_BYTES.saturating_sub(self.0.len());
        if s.len() <= room {
            self.0.push_str(s);
            return Ok(());
        }
        let cut = (0..=room)
            .rev()
            .find(|&i| s.is_char_boundary(i))
            .unwrap_or(0);
        self.0.push_str(&s[..cut]);
        Err(fmt::Error)
    }
}

struct Message(Bounded);

impl tracing::field::Visit for Message {
    fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.0, "{value:?}");
        }
    }
}

/// The peer of a handshake line `Establishment Accept ...: <local> => <peer>. Received: ...`.
fn peer_of(text: &str) -> Option<&str> {
    let link = text.split_once(": ")?.1;
    let link = link.split(". Received").next()?;
    Some(link.rsplit_once(" => ")?.1.trim())
}

/// Our words for Zenoh's usrpwd failure messages.
pub fn reason_of(text: &str) -> &'static str {
    if text.contains("Invalid user.") {
        "unknown user"
    } else if text.contains("Invalid password.") {
        "wrong password"
    } else if text.contains("Expected extension.") {
        "no user/password login offered"
    } else {
        "user/password authentication failed"
    }
}

fn accepted(level: Level, text: &str) {
    let mut peers = PEERS.lock().unwrap_or_else(|p| p.into_inner());
    if level == Level::TRACE {
        if text.starts_with("Establishment Accept ") {
            if let Some(peer) = peer_of(text) {
                let k = key();
                peers.retain(|(q, _)| *q != k);
                if peers.len() >= PENDING {
                    peers.pop_front();
                }
                peers.push_back((k, peer.to_string()));
            }
        }
        return;
    }
    let k = key();
    let at = peers.iter().position(|(q, _)| *q == k);
    if !text.contains("UsrPwd") {
        return;
    }
    let peer = at.and_then(|i| peers.remove(i)).map(|(_, p)| p);
    drop(peers);
    let n = REFUSED.fetch_add(1, Ordering::Relaxed) + 1;
    let who = WHO.get().copied().unwrap_or("platoon");
    if n <= PRINTED {
        eprintln!(
            "{who}: refused a Zenoh login from {}: {}",
            peer.as_deref().unwrap_or("an unknown address"),
            reason_of(text)
        );
    }
    if n == PRINTED {
        eprintln!("{who}: further refused Zenoh logins are counted, not printed");
    }
}

fn connect_failed(text: &str) {
    let failure = text.starts_with("Received a close message")
        || text.starts_with("Unable to connect to configured peer")
        || (text.starts_with("Unable to connect to ") && !text.contains("Timeout"));
    if failure {
        let mut last = LAST_FAILURE.lock().unwrap_or_else(|p| p.into_inner());
        // A closed handshake explains more than the retry's summary of it.
        let closed = last.as_deref().is_some_and(|l| l.contains("close message"));
        if !closed || text.contains("close message") {
            *last = Some(text.to_string());
        }
    }
}

/// Refused logins so far in this process.
pub fn refused() -> u64 {
    REFUSED.load(Ordering::Relaxed)
}

/// The closing line when more logins were refused than printed.
pub fn summary() -> Option<String> {
    let n = refused();
    (n > PRINTED).then(|| {
        format!(
            "{}: {n} Zenoh logins refused in all ({PRINTED} printed)",
            WHO.get().copied().unwrap_or("platoon")
        )
    })
}

/// Forgets the last connection failure: call before opening a session.
pub fn begin_open() {
    *LAST_FAILURE.lock().unwrap_or_else(|p| p.into_inner()) = None;
}

/// How the last connection attempt failed, if Zenoh said.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OpenFailure {
    /// A TCP/unix connect that nobody accepted: no hub listens there.
    NobodyListens,
    /// The hub accepted the connection and closed it during the handshake: it refused the login.
    ClosedInHandshake,
    /// Anything else, in Zenoh's words.
    Other(String),
}

/// What Zenoh reported about the last failed connection attempt since [`begin_open`].
pub fn open_failure() -> Option<OpenFailure> {
    let last = LAST_FAILURE
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .clone()?;
    Some(if last.contains("close message") {
        OpenFailure::ClosedInHandshake
    } else if last.contains("Connection refused") || last.contains("No such file or directory") {
        OpenFailure::NobodyListens
    } else {
        OpenFailure::Other(last)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_peer_is_the_far_end_of_the_link() {
        let t = "Establishment Accept OpenSyn: tcp/127.0.0.1:7447 => tcp/127.0.0.1:51234. Received: TransportMessage { .. }";
        assert_eq!(peer_of(t), Some("tcp/127.0.0.1:51234"));
        assert_eq!(peer_of("Establishment Accept OpenSyn: nothing"), None);
    }

    #[test]
    fn usrpwd_messages_map_to_reasons() {
        let at = " at /x/usrpwd.rs:424.";
        assert_eq!(
            reason_of(&format!(
                "UsrPwd extension - Recv OpenSyn. Invalid password.{at}"
            )),
            "wrong password"
        );
        assert_eq!(
            reason_of(&format!(
                "UsrPwd extension - Recv OpenSyn. Invalid user.{at}"
            )),
            "unknown user"
        );
        assert_eq!(
            reason_of(&format!(
                "UsrPwd extension - Recv InitSyn. Expected extension.{at}"
            )),
            "no user/password login offered"
        );
    }

    #[test]
    fn a_long_message_is_cut() {
        let mut b = Bounded(String::new());
        let _ = write!(b, "{}", "é".repeat(MESSAGE_BYTES));
        assert!(b.0.len() <= MESSAGE_BYTES && b.0.len() > MESSAGE_BYTES - 2);
    }
}
