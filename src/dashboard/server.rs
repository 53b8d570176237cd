//! The dashboard's web server: the page and its assets (compiled in), the run's messages pushed as
//! server-sent events, and the gain edits operators post.

use std::convert::Infallible;
use std::sync::Arc;

use axum::body::Bytes;
use axum::extract::State;
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{get, post};
use axum::Router;
use futures::stream::{self, Stream, StreamExt};
use serde::Deserialize;
use tokio::sync::{broadcast, watch};

use super::history::{Hub, Message};
use crate::core::Gain;
use crate::transport::zenoh::wire::GainRequest;

/// The header that must carry the page's token on POST /gain.
pub const TOKEN_HEADER: &str = "x-platoon-token";

/// Puts one gain edit (follower, gain, value) on the run and names the key it went to.
pub type GainSink = Arc<dyn Fn(usize, GainRequest) -> anyhow::Result<String> + Send + Sync>;

/// Everything a request may need.
#[derive(Clone)]
pub struct App {
    pub hub: Arc<Hub>,
    pub gain: GainSink,
    /// Random per process; only pages this server served know it.
    pub token: String,
    /// `platoon/<name>`, shown on the page.
    pub prefix: String,
    /// Becomes true when the server stops: open event streams end.
    pub stop: watch::Receiver<bool>,
}

/// The routes.
pub fn router(app: App) -> Router {
    Router::new()
        .route("/", get(page))
        .route(
            "/app.js",
            get(|| asset("text/javascript", include_str!("assets/app.js"))),
        )
        .route(
            "/style.css",
            get(|| asset("text/css", include_str!("assets/style.css"))),
        )
        .route(
            "/vendor/uPlot.iife.min.js",
            get(|| {
                asset(
                    "text/javascript",
                    include_str!("assets/vendor/uPlot.iife.min.js"),
                )
            }),
        )
        .route(
            "/vendor/uPlot.min.css",
            get(|| asset("text/css", include_str!("assets/vendor/uPlot.min.css"))),
        )
        .route("/events", get(events))
        .route("/gain", post(gain))
        .with_state(app)
}

async fn asset(kind: &'static str, body: &'static str) -> Response {
    ([(header::CONTENT_TYPE, kind)], body).into_response()
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&#39;")
}

async fn page(State(app): State<App>) -> Html<String> {
    Html(
        include_str!("assets/index.html")
            .replace("{{TOKEN}}", &app.token)
            .replace("{{PLATOON}}", &escape(&app.prefix)),
    )
}

fn sse(m: &Message) -> Result<Event, Infallible> {
    Ok(Event::default().event(m.kind.event()).data(&*m.json))
}

/// The kept messages first (the frames as one array), then every new one until the server stops;
/// a page that falls more than a queue behind skips messages and gets a `lagged` event.
async fn events(State(app): State<App>) -> Sse<impl Stream<Item = Result<Event, Infallible>>> {
    let (snap, rx) = app.hub.subscribe();
    let mut first = vec![Ok(Event::default()
        .event("frames")
        .data(format!("[{}]", snap.frames.join(","))))];
    first.extend(
        snap.status
            .iter()
            .map(|s| Ok(Event::default().event("status").data(&**s))),
    );
    first.extend(
        snap.replies
            .iter()
            .map(|r| Ok(Event::default().event("reply").data(&**r))),
    );
    first.extend(
        snap.gaps
            .iter()
            .map(|g| Ok(Event::default().event("gaps").data(&**g))),
    );
    let live = stream::unfold((rx, app.stop), |(mut rx, mut stop)| async move {
        if *stop.borrow() {
            return None;
        }
        let next = tokio::select! {
            r = rx.recv() => r,
            _ = stop.changed() => return None,
        };
        let event = match next {
            Ok(m) => sse(&m),
            Err(broadcast::error::RecvError::Lagged(n)) => {
                Ok(Event::default().event("lagged").data(n.to_string()))
            }
            Err(broadcast::error::RecvError::Closed) => return None,
        };
        Some((event, (rx, stop)))
    });
    Sse::new(stream::iter(first).chain(live)).keep_alive(KeepAlive::default())
}

/// POST /gain's body.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GainPost {
    vehicle: usize,
    gain: Gain,
    value: f64,
}

fn refuse(code: StatusCode, reason: impl Into<String>) -> Response {
    (
        code,
        axum::Json(serde_json::json!({"error": reason.into()})),
    )
        .into_response()
}

/// Checks the page's token, then puts the edit on the follower's gain key: 202, the reply follows on /events.
async fn gain(State(app): State<App>, headers: HeaderMap, body: Bytes) -> Response {
    let token = headers.get(TOKEN_HEADER).and_then(|v| v.to_str().ok());
    if token != Some(app.token.as_str()) {
        return refuse(
            StatusCode::FORBIDDEN,
            format!("missing or wrong {TOKEN_HEADER}: post gain edits from this dashboard's page"),
        );
    }
    let req: GainPost = match serde_json::from_slice(&body) {
        Ok(r) => r,
        Err(e) => {
            return refuse(
                StatusCode::BAD_REQUEST,
                format!("the body must be {{\"vehicle\": N, \"gain\": \"k3\", \"value\": X}}: {e}"),
            )
        }
    };
    let n = app.hub.followers();
    if req.vehicle == 0 || (n > 0 && req.vehicle > n) {
        return refuse(
            StatusCode::BAD_REQUEST,
            format!("vehicle {} is not a follower (1..={n})", req.vehicle),
        );
    }
    let sink = app.gain.clone();
    let request = GainRequest {
        gain: req.gain,
        value: req.value,
    };
    let put = tokio::task::spawn_blocking(move || sink(req.vehicle, request)).await;
    match put {
        Ok(Ok(key)) => (
            StatusCode::ACCEPTED,
            axum::Json(serde_json::json!({"key": key})),
        )
            .into_response(),
        Ok(Err(e)) => refuse(StatusCode::BAD_GATEWAY, format!("{e:#}")),
        Err(e) => refuse(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}
