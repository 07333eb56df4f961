//! The service's settings: command-line flags (`latticeray serve --help`), each also an
//! environment variable (`--queue-capacity` is `LATTICERAY_QUEUE_CAPACITY`), with the
//! bearer token from the environment only so it never shows in a process list.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use clap::Args;

use super::body::BodyPace;
use super::connections::ConnectionLimits;

/// Environment variable holding the bearer token; when set, every endpoint but
/// `/healthz` needs `Authorization: Bearer <token>`.
pub const TOKEN_ENV: &str = "LATTICERAY_TOKEN";

/// `latticeray serve` flags.
#[derive(Debug, Clone, Args)]
pub struct ServeArgs {
    /// Address to listen on.
    #[arg(long, env = "LATTICERAY_ADDR", default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    /// Directory of the durable store (volumes, jobs, results); created if missing.
    #[arg(long, env = "LATTICERAY_DATA", default_value = "latticeray-data")]
    pub data: PathBuf,
    /// Largest upload body, in MiB.
    #[arg(long, env = "LATTICERAY_MAX_BODY_MIB", default_value_t = 1024)]
    pub max_body_mib: u64,
    /// Largest JSON body (scenes, synthetic descriptions), in KiB.
    #[arg(long, env = "LATTICERAY_MAX_JSON_KIB", default_value_t = 1024)]
    pub max_json_kib: u64,
    /// Jobs waiting at most; past it POST /v1/jobs answers 503 with Retry-After.
    #[arg(long, env = "LATTICERAY_QUEUE_CAPACITY", default_value_t = 256)]
    pub queue_capacity: usize,
    /// Jobs rendering at the same time (they share one rayon pool sized to the machine).
    #[arg(long, env = "LATTICERAY_CONCURRENT_JOBS", default_value_t = 2)]
    pub concurrent_jobs: usize,
    /// A job running longer fails, in seconds.
    #[arg(long, env = "LATTICERAY_JOB_TIME_LIMIT_S", default_value_t = 600)]
    pub job_time_limit_s: u64,
    /// Memory for cached lattice volumes and surfaces, in MiB.
    #[arg(long, env = "LATTICERAY_CACHE_MIB", default_value_t = 1024)]
    pub cache_mib: u64,
    /// Largest image, in pixels (width × height).
    #[arg(long, env = "LATTICERAY_MAX_IMAGE_PIXELS", default_value_t = 4096 * 4096)]
    pub max_image_pixels: u64,
    /// Largest volume, in samples; an upload's header is checked against it before its
    /// samples are decoded.
    #[arg(long, env = "LATTICERAY_MAX_VOLUME_SAMPLES", default_value_t = 1 << 28)]
    pub max_volume_samples: u64,
    /// Seconds a request head may take from its first byte; a slower one gets 408.
    #[arg(long, env = "LATTICERAY_HEADER_TIMEOUT_S", default_value_t = 10)]
    pub header_timeout_s: u64,
    /// Seconds a connection may wait for its next request before it is closed.
    #[arg(long, env = "LATTICERAY_IDLE_TIMEOUT_S", default_value_t = 60)]
    pub idle_timeout_s: u64,
    /// Seconds a request body may pause; past it, or below --body-min-rate-kib on average
    /// once that long has passed, the request gets 408.
    #[arg(long, env = "LATTICERAY_BODY_TIMEOUT_S", default_value_t = 30)]
    pub body_timeout_s: u64,
    /// Least average rate of a request body, in KiB/s (see --body-timeout-s).
    #[arg(long, env = "LATTICERAY_BODY_MIN_RATE_KIB", default_value_t = 1)]
    pub body_min_rate_kib: u64,
    /// Connections open at once; past it the oldest one not in a request is closed to
    /// make room (keep it below `ulimit -n`).
    #[arg(long, env = "LATTICERAY_MAX_CONNECTIONS", default_value_t = 512)]
    pub max_connections: usize,
    /// Uploads decoded at the same time (each holds up to its decoded size in memory);
    /// more wait their turn.
    #[arg(long, env = "LATTICERAY_CONCURRENT_DECODES", default_value_t = 2)]
    pub concurrent_decodes: usize,
    /// Origins a browser page may call the API from (CORS), comma-separated, e.g.
    /// `https://viewer.example.org`; none by default, and `*` allows any.
    #[arg(long, env = "LATTICERAY_CORS_ORIGINS", value_delimiter = ',')]
    pub cors_origins: Vec<String>,
    /// Log lines as text or as one JSON object each (with the request id of the request
    /// they belong to).
    #[arg(long, env = "LATTICERAY_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
    /// PostgreSQL shared by several nodes (postgres://user@host:port/db): volumes, jobs
    /// and the queue live there, and --data is then a directory every node shares (its
    /// blobs). Without it, the embedded SQLite in --data serves one machine.
    #[arg(long, env = "LATTICERAY_DATABASE_URL", hide_env_values = true)]
    pub database_url: Option<String>,
    /// Seconds a node's claim on a job lasts unless renewed: after a node dies, its jobs
    /// run again elsewhere this long after its last renewal.
    #[arg(long, env = "LATTICERAY_LEASE_S", default_value_t = 30)]
    pub lease_s: u64,
    /// Connections to the database this node keeps at most.
    #[arg(long, env = "LATTICERAY_DATABASE_CONNECTIONS", default_value_t = 8)]
    pub database_connections: usize,
    /// This node's name in the database and its logs (default: host name and process id).
    #[arg(long, env = "LATTICERAY_NODE_ID")]
    pub node_id: Option<String>,
}

/// How `serve` writes its log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    Text,
    Json,
}

/// Everything the service runs with.
#[derive(Debug, Clone)]
pub struct Config {
    pub addr: SocketAddr,
    pub data_dir: PathBuf,
    pub max_body_bytes: u64,
    pub max_json_bytes: u64,
    pub queue_capacity: usize,
    pub concurrent_jobs: usize,
    pub job_time_limit: Duration,
    pub cache_bytes: usize,
    pub max_image_pixels: u64,
    pub max_volume_samples: u64,
    pub concurrent_decodes: usize,
    pub connections: ConnectionLimits,
    pub body_pace: BodyPace,
    /// The bearer token every endpoint but /healthz asks for, when set.
    pub token: Option<String>,
    /// Origins allowed to call the API from a browser (CORS): empty for none, `*` for any.
    pub cors_origins: Vec<String>,
    /// The shared database, when several nodes serve together.
    pub database: Option<SharedDatabase>,
}

/// How a node joins the others on a shared database.
#[derive(Clone)]
pub struct SharedDatabase {
    pub url: String,
    pub lease: Duration,
    pub connections: usize,
    pub node_id: String,
}

impl std::fmt::Debug for SharedDatabase {
    /// Without the URL, which may hold a password.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SharedDatabase")
            .field("lease", &self.lease)
            .field("connections", &self.connections)
            .field("node_id", &self.node_id)
            .finish_non_exhaustive()
    }
}

/// A node's default name: the host's and the process's.
fn default_node_id() -> String {
    let host = std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "node".into());
    format!("{host}-{}", std::process::id())
}

const MIB: u64 = 1 << 20;

impl Config {
    /// The flags, with the token read from `LATTICERAY_TOKEN` (empty means none).
    pub fn from_args(args: &ServeArgs) -> Config {
        let token = std::env::var(TOKEN_ENV).ok().filter(|t| !t.is_empty());
        Config {
            addr: args.addr,
            data_dir: args.data.clone(),
            max_body_bytes: args.max_body_mib.saturating_mul(MIB),
            max_json_bytes: args.max_json_kib.saturating_mul(1024),
            queue_capacity: args.queue_capacity.max(1),
            concurrent_jobs: args.concurrent_jobs.max(1),
            job_time_limit: Duration::from_secs(args.job_time_limit_s.max(1)),
            cache_bytes: usize::try_from(args.cache_mib.saturating_mul(MIB)).unwrap_or(usize::MAX),
            max_image_pixels: args.max_image_pixels,
            max_volume_samples: args.max_volume_samples,
            concurrent_decodes: args.concurrent_decodes.max(1),
            connections: ConnectionLimits {
                header_timeout: Duration::from_secs(args.header_timeout_s.max(1)),
                idle_timeout: Duration::from_secs(args.idle_timeout_s.max(1)),
                max_connections: args.max_connections.max(1),
            },
            body_pace: BodyPace {
                gap: Duration::from_secs(args.body_timeout_s.max(1)),
                min_rate: args.body_min_rate_kib.saturating_mul(1024),
            },
            token,
            cors_origins: args.cors_origins.clone(),
            database: args
                .database_url
                .clone()
                .filter(|u| !u.is_empty())
                .map(|url| SharedDatabase {
                    url,
                    lease: Duration::from_secs(args.lease_s.max(1)),
                    connections: args.database_connections.max(2),
                    node_id: args.node_id.clone().unwrap_or_else(default_node_id),
                }),
        }
    }

    /// The defaults of the flags for `data_dir`, no token (tests and embedding).
    pub fn new(addr: SocketAddr, data_dir: PathBuf) -> Config {
        let args = ServeArgs {
            addr,
            data: data_dir,
            max_body_mib: 1024,
            max_json_kib: 1024,
            queue_capacity: 256,
            concurrent_jobs: 2,
            job_time_limit_s: 600,
            cache_mib: 1024,
            max_image_pixels: 4096 * 4096,
            max_volume_samples: 1 << 28,
            concurrent_decodes: 2,
            header_timeout_s: 10,
            idle_timeout_s: 60,
            body_timeout_s: 30,
            body_min_rate_kib: 1,
            max_connections: 512,
            cors_origins: Vec::new(),
            log_format: LogFormat::Text,
            database_url: None,
            lease_s: 30,
            database_connections: 8,
            node_id: None,
        };
        let mut config = Config::from_args(&args);
        config.token = None;
        config
    }
}
