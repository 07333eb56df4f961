//! `latticeray serve`: the HTTP service (CONTRACT.md "HTTP").
//!
//! Requests are handled on tokio, each connection watched for slow or idle clients
//! (`connections`); jobs run on one rayon pool sized to the machine, taken
//! from a bounded queue by `concurrent_jobs` dispatcher threads (`worker`). Everything
//! accepted is durable in --data DIR before it is acknowledged: records in SQLite, bytes
//! as files written atomically (`store`). At start-up, jobs that were queued or running
//! when the previous process ended (kill -9 included) are queued again. Lattice volumes
//! and surfaces are cached by content key (`cache`, `runner`), so a job on a volume
//! already prepared goes straight to rendering.

mod body;
mod cache;
mod config;
mod connections;
mod error;
mod healthcheck;
mod ids;
mod json_errors;
mod live;
mod metrics;
mod openapi;
mod queue;
mod readiness;
mod routes;
mod runner;
mod scene_schema;
mod state;
mod store;
mod views;
mod wire;
mod worker;

use std::io::IsTerminal;
use std::net::SocketAddr;
use std::path::Path;
use std::sync::{Arc, Mutex};

use tokio::sync::oneshot;

pub use config::{Config, LogFormat, ServeArgs, TOKEN_ENV};
pub use error::ServerError;
pub use healthcheck::healthcheck;
pub use openapi::openapi_json;

use cache::StageCache;
use config::SharedDatabase;
use live::LiveJobs;
use metrics::Metrics;
use queue::{JobQueue, LocalQueue};
use state::AppState;
use store::{BlobStore, FileBlobs, JobStatus, PgClient, PgQueue, PgStore, SqliteStore, Store};

/// A service started by `start`; `stop` ends it.
pub struct RunningServer {
    addr: SocketAddr,
    shutdown: oneshot::Sender<()>,
    server: tokio::task::JoinHandle<std::io::Result<()>>,
    state: Arc<AppState>,
}

impl RunningServer {
    /// The address it listens on (the real port when asked for port 0).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Stops accepting requests, finishes the ones in flight and stops the dispatchers
    /// once their current job ends. Jobs still queued stay in the store for the next start.
    pub async fn stop(self) -> Result<(), ServerError> {
        // The server task may already have ended; then there is no one to tell.
        let _ = self.shutdown.send(());
        let served = self.server.await;
        self.state.queue.close();
        match served {
            Ok(result) => result.map_err(ServerError::Http),
            Err(e) => Err(ServerError::Runtime(e.to_string())),
        }
    }
}

fn io_error(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> ServerError + '_ {
    move |source| {
        ServerError::Store(error::StoreError::Io {
            what: path.display().to_string(),
            source,
        })
    }
}

/// Opens the store (SQLite in `config.data_dir`, or the shared database), queues the jobs
/// left unfinished and makes the job pool.
fn open(config: Config) -> Result<(Arc<AppState>, rayon::ThreadPool), ServerError> {
    let dir = config.data_dir.clone();
    std::fs::create_dir_all(&dir).map_err(io_error(&dir))?;
    // Each node spools its own uploads, even in a directory several nodes share.
    let spool_dir = match &config.database {
        None => dir.join("spool"),
        Some(db) => dir.join("spool").join(file_name_of(&db.node_id)),
    };
    // Uploads a previous process was receiving are incomplete: nothing refers to them.
    if spool_dir.exists() {
        std::fs::remove_dir_all(&spool_dir).map_err(io_error(&spool_dir))?;
    }
    std::fs::create_dir_all(&spool_dir).map_err(io_error(&spool_dir))?;
    let (store, blobs, queue) = match &config.database {
        None => open_local(&dir, config.queue_capacity)?,
        Some(db) => open_shared(&dir, db)?,
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("latticeray-job-{i}"))
        .build()
        .map_err(|e| ServerError::Runtime(e.to_string()))?;
    let config_decodes = config.concurrent_decodes;
    let state = Arc::new(AppState {
        cache: StageCache::new(config.cache_bytes),
        config,
        store,
        blobs,
        queue,
        live: LiveJobs::default(),
        metrics: Metrics::default(),
        spool_dir,
        submit: Mutex::new(()),
        decodes: tokio::sync::Semaphore::new(config_decodes),
        readiness: readiness::Readiness::default(),
    });
    Ok((state, pool))
}

/// The store, blobs and queue of one machine, in `dir`: the queue refilled with the jobs
/// a previous process left queued or running.
fn open_local(dir: &Path, capacity: usize) -> Result<Parts, ServerError> {
    let store = Arc::new(SqliteStore::open(&dir.join("latticeray.sqlite3"))?);
    let requeued = store.requeue_interrupted()?;
    let blobs = FileBlobs::open(dir.join("blobs"))?;
    let queue = LocalQueue::new(capacity, store.clone());
    let pending = store.jobs(Some(JobStatus::Queued))?;
    for job in &pending {
        queue.push_recovered(job.id.clone());
    }
    if !pending.is_empty() {
        tracing::info!(
            queued = pending.len(),
            interrupted = requeued,
            "jobs from before the restart queued again"
        );
    }
    Ok((store, Arc::new(blobs), Arc::new(queue)))
}

/// The store and queue in the shared database and the blobs in the shared `dir`: jobs a
/// dead node held run again once their leases run out.
fn open_shared(dir: &Path, db: &SharedDatabase) -> Result<Parts, ServerError> {
    let client = Arc::new(PgClient::new(&db.url, db.connections)?);
    let store = PgStore::open(client.clone(), db.node_id.clone())?;
    let blobs = FileBlobs::open_shared(dir.join("blobs"))?;
    let queue = PgQueue::new(client, db.node_id.clone(), db.lease)?;
    tracing::info!(
        node = db.node_id,
        lease_s = db.lease.as_secs(),
        "joined the shared database"
    );
    Ok((Arc::new(store), Arc::new(blobs), Arc::new(queue)))
}

/// A node id as one safe file name: what is not [A-Za-z0-9_.-] becomes `_`.
fn file_name_of(node_id: &str) -> String {
    let name: String = node_id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_.-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("node_{name}")
}

/// What `open` opens: records, bytes and the queue.
type Parts = (Arc<dyn Store>, Arc<dyn BlobStore>, Arc<dyn JobQueue>);

/// Opens the store in `config.data_dir`, queues the jobs left unfinished, starts the
/// workers and listens. Call on a tokio runtime.
pub async fn start(config: Config) -> Result<RunningServer, ServerError> {
    let listener = tokio::net::TcpListener::bind(config.addr)
        .await
        .map_err(|source| ServerError::Bind {
            addr: config.addr.to_string(),
            source,
        })?;
    // Opening blocks on the disk and maybe on the shared database.
    let (state, pool) = tokio::task::spawn_blocking(move || open(config))
        .await
        .map_err(|e| ServerError::Runtime(e.to_string()))??;
    worker::spawn(state.clone(), Arc::new(pool))
        .map_err(|e| ServerError::Runtime(format!("cannot start the dispatchers: {e}")))?;
    let addr = listener.local_addr().map_err(ServerError::Http)?;
    let (shutdown, stopped) = oneshot::channel::<()>();
    let app = routes::router(state.clone());
    let limits = state.config.connections;
    let server = tokio::spawn(connections::serve(listener, app, limits, async {
        // A dropped sender ends the server as well.
        let _ = stopped.await;
    }));
    tracing::info!(%addr, data = %state.config.data_dir.display(), "listening");
    Ok(RunningServer {
        addr,
        shutdown,
        server,
        state,
    })
}

/// Ctrl-C or SIGTERM.
async fn termination() {
    let ctrl_c = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = ctrl_c => {}
                    _ = term.recv() => {}
                }
            }
            Err(_) => {
                let _ = ctrl_c.await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = ctrl_c.await;
    }
}

/// `latticeray serve`: logs to stderr (RUST_LOG filters, default info), serves until
/// Ctrl-C or SIGTERM.
pub fn serve(args: &ServeArgs) -> Result<(), ServerError> {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let log = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    // Already set (embedding): keep that one.
    let _ = match args.log_format {
        LogFormat::Text => log.with_ansi(std::io::stderr().is_terminal()).try_init(),
        LogFormat::Json => log.json().with_current_span(true).try_init(),
    };
    let config = Config::from_args(args);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("latticeray-http")
        .build()
        .map_err(|e| ServerError::Runtime(e.to_string()))?;
    runtime.block_on(async {
        let running = start(config).await?;
        termination().await;
        tracing::info!("stopping");
        running.stop().await
    })
}
