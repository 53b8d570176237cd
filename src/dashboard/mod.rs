//! `platoon dashboard`: a live web page of a run over Zenoh (spacing errors, forces, triggers,
//! V2V age, saturation, status) with a panel to edit followers' gains while it runs.
//!
//! `feed` is the Zenoh client, `history` what it keeps (bounded) and fans out, `server` the HTTP
//! side; the page (`assets/`, uPlot vendored) is compiled into the binary.

pub mod feed;
pub mod history;
pub mod server;

use std::io::Write;
use std::net::SocketAddr;
use std::sync::Arc;

use anyhow::Context;
use rand::Rng;

use crate::transport::zenoh::{Keys, ZenohArgs};
use crate::transport::RunState;

/// What `platoon dashboard` was asked for.
#[derive(Debug, Clone)]
pub struct Options {
    /// How to reach the run (connect endpoints, credentials or security).
    pub zenoh: ZenohArgs,
    /// The platoon name: keys under platoon/<name>/.
    pub platoon: String,
    /// Where to serve the page.
    pub http: SocketAddr,
    /// Stop once the run's status is final.
    pub exit_when_done: bool,
}

fn token() -> String {
    hex::encode(rand::rng().random::<[u8; 16]>())
}

/// Serves until Ctrl-C or SIGTERM (or the run's end, with `exit_when_done`): exit 0, or 1 when
/// the run it waited for failed.
pub fn run(opts: &Options) -> anyhow::Result<i32> {
    let keys = Keys::new(&opts.platoon).map_err(|e| {
        crate::InputError::new(
            std::path::Path::new("(command line)"),
            "--platoon",
            format!("{e:#}"),
        )
    })?;
    let hub = Arc::new(history::Hub::new());
    let feed = Arc::new(feed::Feed::open(&opts.zenoh, &keys, hub.clone())?);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the dashboard's runtime")?;
    runtime.block_on(serve(opts, &keys, hub, feed))
}

async fn serve(
    opts: &Options,
    keys: &Keys,
    hub: Arc<history::Hub>,
    feed: Arc<feed::Feed>,
) -> anyhow::Result<i32> {
    let listener = tokio::net::TcpListener::bind(opts.http)
        .await
        .map_err(|e| {
            crate::InputError::new(
                std::path::Path::new("(command line)"),
                "--http",
                format!("cannot listen on {}: {e}", opts.http),
            )
        })?;
    let addr = listener.local_addr()?;
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let app = server::App {
        hub: hub.clone(),
        gain: Arc::new(move |v, r| feed.put_gain(v, r)),
        token: token(),
        prefix: keys.prefix().to_string(),
        stop: stop_rx,
    };
    println!("dashboard: http://{addr}/ ({})", keys.prefix());
    std::io::stdout().flush()?;
    let mut done = hub.done();
    let exit_when_done = opts.exit_when_done;
    let until = async move {
        let finished = async {
            if exit_when_done {
                let _ = done.wait_for(|d| d.is_some()).await;
            } else {
                std::future::pending::<()>().await;
            }
        };
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
            .expect("a SIGTERM handler");
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {},
            _ = term.recv() => {},
            _ = finished => {},
        }
        let _ = stop_tx.send(true);
    };
    axum::serve(listener, server::router(app))
        .with_graceful_shutdown(until)
        .await
        .context("serving the dashboard")?;
    let end = *hub.done().borrow();
    Ok(match end {
        Some(RunState::Failed | RunState::Refused) => 1,
        _ => 0,
    })
}
