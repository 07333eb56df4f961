//! The HTTP/1.1 connections, served with hyper directly so that each one is watched:
//! a request head must arrive within `--header-timeout-s` of its first byte (408 JSON
//! otherwise), a connection idle for `--idle-timeout-s` is closed, and at most
//! `--max-connections` are open: past it the oldest connection that is not in a request
//! is closed to make room, so a new client (a health probe) is served even while idle
//! or slow clients hold every slot. hyper's own answers to a malformed head (400, 414,
//! 431), which have no body, are replaced on the way out by JSON errors that say what
//! was wrong (`wire`).

use std::collections::BTreeMap;
use std::future::Future;
use std::sync::atomic::{AtomicU64, AtomicU8, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use axum::http::StatusCode;
use axum::Router;
use hyper::body::Incoming;
use hyper_util::rt::TokioIo;
use tokio::io::AsyncWriteExt;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{watch, Notify};
use tokio::task::JoinSet;
use tokio::time::Instant;

use super::json_errors::raw_response;
use super::wire::Watched;

/// How the connections are bounded.
#[derive(Debug, Clone, Copy)]
pub struct ConnectionLimits {
    pub header_timeout: Duration,
    pub idle_timeout: Duration,
    pub max_connections: usize,
}

/// Longest a connection is given to finish after the server is asked to stop.
const DRAIN_FOR: Duration = Duration::from_secs(30);
/// Longest a closing answer (408, 503) may take to be written.
const CLOSING_WRITE: Duration = Duration::from_secs(1);

/// Where a connection is: waiting for a request, receiving a request head, or in a
/// request (the handler runs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Idle = 0,
    Head = 1,
    Busy = 2,
}

/// What the accept loop and a connection's watcher share about it.
pub struct ConnState {
    phase: AtomicU8,
    /// Milliseconds since `epoch` of the phase's start or the last byte written.
    since_ms: AtomicU64,
    epoch: Instant,
    evict: Notify,
}

impl ConnState {
    fn new(epoch: Instant) -> ConnState {
        let state = ConnState {
            phase: AtomicU8::new(Phase::Idle as u8),
            since_ms: AtomicU64::new(0),
            epoch,
            evict: Notify::new(),
        };
        state.touch();
        state
    }

    pub fn phase(&self) -> Phase {
        match self.phase.load(Ordering::Relaxed) {
            0 => Phase::Idle,
            1 => Phase::Head,
            _ => Phase::Busy,
        }
    }

    /// Moves to `phase`, its clock starting now.
    pub fn enter(&self, phase: Phase) {
        self.phase.store(phase as u8, Ordering::Relaxed);
        self.touch();
    }

    /// Restarts the clock of the current phase (bytes went out).
    pub fn touch(&self) {
        let ms = self.epoch.elapsed().as_millis() as u64;
        self.since_ms.store(ms, Ordering::Relaxed);
    }

    fn since(&self) -> Instant {
        self.epoch + Duration::from_millis(self.since_ms.load(Ordering::Relaxed))
    }
}

/// The open connections, oldest first.
#[derive(Default)]
struct Registry {
    open: Mutex<BTreeMap<u64, Arc<ConnState>>>,
}

impl Registry {
    fn open(&self) -> MutexGuard<'_, BTreeMap<u64, Arc<ConnState>>> {
        self.open.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Asks the oldest connection not in a request to close; false when every one is.
    fn evict_oldest_idle(&self) -> bool {
        let open = self.open();
        let victim = open.values().find(|c| c.phase() != Phase::Busy);
        match victim {
            Some(c) => {
                // Busy from here on, so it is not chosen twice.
                c.enter(Phase::Busy);
                c.evict.notify_one();
                true
            }
            None => false,
        }
    }
}

/// Serves `app` on `listener` until `stop` resolves, then lets the open connections
/// finish their requests (up to 30 s).
pub async fn serve(
    listener: TcpListener,
    app: Router,
    limits: ConnectionLimits,
    stop: impl Future<Output = ()>,
) -> std::io::Result<()> {
    let registry = Arc::new(Registry::default());
    let (stopping, stopped) = watch::channel(false);
    let epoch = Instant::now();
    let mut tasks = JoinSet::new();
    let mut next_id = 0u64;
    let mut fd_warned: Option<Instant> = None;
    tokio::pin!(stop);
    loop {
        tokio::select! {
            () = &mut stop => break,
            Some(_) = tasks.join_next() => {}
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => {
                    let full = registry.open().len() >= limits.max_connections;
                    if full && !registry.evict_oldest_idle() {
                        tasks.spawn(refuse(stream));
                        continue;
                    }
                    next_id += 1;
                    let state = Arc::new(ConnState::new(epoch));
                    registry.open().insert(next_id, state.clone());
                    let watch = Watch {
                        id: next_id,
                        state,
                        registry: registry.clone(),
                        limits,
                        stopped: stopped.clone(),
                    };
                    tasks.spawn(connection(stream, app.clone(), watch));
                }
                Err(e) => {
                    // Out of file descriptors: make room and retry, warning once a minute.
                    let now = Instant::now();
                    if fd_warned.is_none_or(|t| now - t > Duration::from_secs(60)) {
                        tracing::warn!(error = %e, open = registry.open().len(),
                            "cannot accept a connection; closing an idle one");
                        fd_warned = Some(now);
                    }
                    registry.evict_oldest_idle();
                    tokio::time::sleep(Duration::from_millis(10)).await;
                }
            }
        }
    }
    drop(listener);
    let _ = stopping.send(true);
    let drained = tokio::time::timeout(DRAIN_FOR, async {
        while tasks.join_next().await.is_some() {}
    })
    .await;
    if drained.is_err() {
        tracing::warn!(
            open = tasks.len(),
            "connections still open after 30 s: closed"
        );
        tasks.abort_all();
    }
    Ok(())
}

/// Every connection is in a request: this one gets a 503 and is closed.
async fn refuse(mut stream: TcpStream) {
    let answer = raw_response(
        StatusCode::SERVICE_UNAVAILABLE,
        "the service has as many connections as it serves, all of them in a request; \
         retry later",
    );
    let _ = tokio::time::timeout(CLOSING_WRITE, stream.write_all(&answer)).await;
    let _ = stream.shutdown().await;
}

/// One connection's place in the registry and its limits; it leaves the registry when
/// dropped.
struct Watch {
    id: u64,
    state: Arc<ConnState>,
    registry: Arc<Registry>,
    limits: ConnectionLimits,
    stopped: watch::Receiver<bool>,
}

impl Drop for Watch {
    fn drop(&mut self) {
        self.registry.open().remove(&self.id);
    }
}

/// In a request from the service's call until its response is handed to hyper.
struct InRequest(Arc<ConnState>);

impl InRequest {
    fn new(state: Arc<ConnState>) -> InRequest {
        state.enter(Phase::Busy);
        InRequest(state)
    }
}

impl Drop for InRequest {
    fn drop(&mut self) {
        self.0.enter(Phase::Idle);
    }
}

async fn connection(stream: TcpStream, app: Router, mut watch: Watch) {
    let io = TokioIo::new(Watched::new(stream, watch.state.clone()));
    let state = watch.state.clone();
    let service = hyper::service::service_fn(move |req: hyper::Request<Incoming>| {
        let mut app = app.clone();
        let in_request = InRequest::new(state.clone());
        async move {
            let response =
                tower_service::Service::call(&mut app, req.map(axum::body::Body::new)).await;
            drop(in_request);
            response
        }
    });
    let mut conn = hyper::server::conn::http1::Builder::new()
        .keep_alive(true)
        .header_read_timeout(None)
        .serve_connection(io, service);
    let mut draining = *watch.stopped.borrow();
    if draining {
        std::pin::Pin::new(&mut conn).graceful_shutdown();
    }
    loop {
        let deadline = match watch.state.phase() {
            Phase::Idle => watch.state.since() + watch.limits.idle_timeout,
            Phase::Head => watch.state.since() + watch.limits.header_timeout,
            Phase::Busy => Instant::now() + watch.limits.idle_timeout,
        };
        tokio::select! {
            result = &mut conn => {
                if let Err(e) = result {
                    tracing::debug!(error = %e, "connection ended with an error");
                }
                return;
            }
            () = watch.state.evict.notified() => return,
            changed = watch.stopped.changed(), if !draining => {
                draining = true;
                if changed.is_ok() {
                    std::pin::Pin::new(&mut conn).graceful_shutdown();
                }
            }
            () = tokio::time::sleep_until(deadline) => {
                let late = Instant::now() >= deadline;
                match watch.state.phase() {
                    Phase::Idle if late => return,
                    Phase::Head if late => break,
                    _ => {}
                }
            }
        }
    }
    // The head did not arrive in time: say so, then close.
    let mut io = conn.into_parts().io.into_inner();
    let answer = raw_response(
        StatusCode::REQUEST_TIMEOUT,
        &format!(
            "the request head (request line and header fields) did not arrive within {} s \
             of its first byte",
            watch.limits.header_timeout.as_secs_f64()
        ),
    );
    let _ = tokio::time::timeout(CLOSING_WRITE, async {
        io.write_all(&answer).await?;
        io.shutdown().await
    })
    .await;
    watch.state.enter(Phase::Busy);
}
