//! The blocking face of the async PostgreSQL client: a small tokio runtime of its own
//! runs the pool's connections, and each store call blocks its caller (a request's
//! blocking task or a dispatcher thread, never an async worker) on one query's future.

use std::time::Duration;

use deadpool_postgres::{Manager, ManagerConfig, Pool, RecyclingMethod, Runtime};
use tokio_postgres::NoTls;

use crate::server::error::StoreError;

/// How long a query waits for a free connection, and a new connection for the server,
/// before the store reports the database unreachable.
const REACH_TIMEOUT: Duration = Duration::from_secs(5);

pub struct PgClient {
    /// Some until drop, which shuts it down without waiting (drop may run on a thread
    /// of another runtime, where a blocking shutdown is refused).
    runtime: Option<tokio::runtime::Runtime>,
    pool: Pool,
    config: tokio_postgres::Config,
}

/// The store error of a failed set-up. The messages never hold the URL (it may carry a
/// password).
pub fn shared(e: impl std::fmt::Display) -> StoreError {
    StoreError::Shared(e.to_string())
}

/// The store error of a failed query: refused by the database, or not reaching it (the
/// connection failed or closed: an outage).
fn query_error(e: tokio_postgres::Error) -> StoreError {
    if e.as_db_error().is_some() {
        StoreError::Shared(e.to_string())
    } else {
        StoreError::Unreachable(e.to_string())
    }
}

impl PgClient {
    /// A pool of at most `connections` connections to the database at `url`; nothing is
    /// connected yet.
    pub fn new(url: &str, connections: usize) -> Result<PgClient, StoreError> {
        let mut config: tokio_postgres::Config = url.parse().map_err(|e| {
            StoreError::Shared(format!(
                "the database URL is not a PostgreSQL URL (postgres://user@host:port/db): {e}"
            ))
        })?;
        config.connect_timeout(REACH_TIMEOUT);
        if config.get_application_name().is_none() {
            config.application_name("latticeray");
        }
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("latticeray-db")
            .enable_all()
            .build()
            .map_err(shared)?;
        let manager = Manager::from_config(
            config.clone(),
            NoTls,
            ManagerConfig {
                recycling_method: RecyclingMethod::Fast,
            },
        );
        let pool = Pool::builder(manager)
            .max_size(connections.max(1))
            .wait_timeout(Some(REACH_TIMEOUT))
            .create_timeout(Some(REACH_TIMEOUT))
            .runtime(Runtime::Tokio1)
            .build()
            .map_err(shared)?;
        Ok(PgClient {
            runtime: Some(runtime),
            pool,
            config,
        })
    }

    fn runtime(&self) -> &tokio::runtime::Runtime {
        self.runtime.as_ref().expect("the runtime lives until drop")
    }

    /// Runs `query` on a pooled connection, blocking until it ends.
    pub fn run<T>(
        &self,
        query: impl AsyncFnOnce(&mut deadpool_postgres::Client) -> Result<T, tokio_postgres::Error>,
    ) -> Result<T, StoreError> {
        self.runtime().block_on(async {
            let mut client = self
                .pool
                .get()
                .await
                .map_err(|e| StoreError::Unreachable(e.to_string()))?;
            query(&mut client).await.map_err(query_error)
        })
    }

    /// Runs `task` on the client's runtime in the background (a listener).
    pub fn spawn(&self, task: impl std::future::Future<Output = ()> + Send + 'static) {
        self.runtime().spawn(task);
    }

    /// The connection settings, for a connection outside the pool (a listener).
    pub fn config(&self) -> tokio_postgres::Config {
        self.config.clone()
    }
}

impl Drop for PgClient {
    fn drop(&mut self) {
        if let Some(runtime) = self.runtime.take() {
            runtime.shutdown_background();
        }
    }
}
