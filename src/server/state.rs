//! What every request handler and job worker shares.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use super::cache::StageCache;
use super::config::Config;
use super::live::LiveJobs;
use super::metrics::Metrics;
use super::queue::JobQueue;
use super::readiness::Readiness;
use super::store::{BlobStore, Store};

pub struct AppState {
    pub config: Config,
    pub store: Arc<dyn Store>,
    pub blobs: Arc<dyn BlobStore>,
    pub queue: Arc<dyn JobQueue>,
    pub live: LiveJobs,
    pub cache: StageCache,
    pub metrics: Metrics,
    /// Where uploads are spooled before they are parsed.
    pub spool_dir: PathBuf,
    /// Held while a job is checked against the queue's room and enqueued.
    pub submit: Mutex<()>,
    /// One permit per upload being decoded (`--concurrent-decodes`).
    pub decodes: tokio::sync::Semaphore,
    /// The last readiness probe (`GET /readyz`).
    pub readiness: Readiness,
}
