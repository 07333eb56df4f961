//! The JSON the API answers with (and documents in api/openapi.json).

use serde::Serialize;
use utoipa::ToSchema;

use super::live::LiveJobs;
use super::store::{JobRecord, JobStatus, VolumeRecord, VolumeSource};

/// A stored volume.
#[derive(Debug, Serialize, ToSchema)]
pub struct VolumeView {
    /// `vol_` + 32 hex digits of the SHA-256 of the upload (bytes and query) or of the
    /// synthetic description: the same input gives the same id.
    pub id: String,
    pub dims: [usize; 3],
    /// World units per sample step (1 for synthetic volumes).
    pub spacing: [f64; 3],
    pub samples: u64,
    /// Bytes of samples stored (f32); 0 for synthetic volumes (nothing but their
    /// description is stored).
    pub bytes: u64,
    /// `samples` or `synthetic`.
    pub kind: String,
    /// The synthetic description with every default filled in.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Object>)]
    pub synthetic: Option<serde_json::Value>,
    /// Milliseconds since the Unix epoch.
    pub created_ms: i64,
    /// The 4×4 matrix (row-major) from the world (index × spacing) to the scanner's RAS
    /// space in mm, as the file placed its samples; the identity when it names none.
    pub to_scanner: [[f64; 4]; 4],
}

impl VolumeView {
    pub fn of(v: &VolumeRecord) -> VolumeView {
        let (kind, synthetic) = match &v.source {
            VolumeSource::Samples => ("samples", None),
            VolumeSource::Synthetic(spec) => ("synthetic", serde_json::to_value(spec).ok()),
        };
        VolumeView {
            id: v.id.clone(),
            dims: v.dims,
            spacing: v.spacing,
            samples: v.dims.iter().map(|&n| n as u64).product(),
            bytes: v.bytes,
            kind: kind.to_string(),
            synthetic,
            created_ms: v.created_ms,
            to_scanner: v.to_scanner.rows4(),
        }
    }
}

/// The most progress a job that has not succeeded shows.
const UNFINISHED_MAX: f64 = 0.99;

/// A job and where it is.
#[derive(Debug, Serialize, ToSchema)]
pub struct JobView {
    /// `job_` + 32 random hex digits.
    pub id: String,
    pub status: JobStatus,
    /// 0..1; 1 once succeeded and only then (at most 0.99 before).
    pub progress: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// stats.json (timings, cached and skipped stages, counts), once succeeded.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Object>)]
    pub stats: Option<serde_json::Value>,
    /// The scene as accepted (what the page turns to submit the next view).
    #[schema(value_type = Object)]
    pub scene: serde_json::Value,
    /// Milliseconds since the Unix epoch.
    pub created_ms: i64,
}

impl JobView {
    pub fn of(job: &JobRecord, live: &LiveJobs) -> JobView {
        let progress = match job.status {
            JobStatus::Succeeded => 1.0,
            JobStatus::Queued => 0.0,
            // Storing the results is still work: 1 means succeeded and nothing else.
            _ => live
                .get(&job.id)
                .map_or(job.progress, |c| c.progress())
                .min(UNFINISHED_MAX),
        };
        JobView {
            id: job.id.clone(),
            status: job.status,
            progress,
            error: job.error.clone(),
            stats: job
                .stats
                .as_deref()
                .and_then(|s| serde_json::from_str(s).ok()),
            scene: serde_json::from_str(&job.scene).unwrap_or(serde_json::Value::Null),
            created_ms: job.created_ms,
        }
    }
}

/// `GET /v1/volumes`.
#[derive(Debug, Serialize, ToSchema)]
pub struct VolumeList {
    pub volumes: Vec<VolumeView>,
}

/// `GET /v1/jobs`.
#[derive(Debug, Serialize, ToSchema)]
pub struct JobList {
    pub jobs: Vec<JobView>,
}

/// `GET /healthz`.
#[derive(Debug, Serialize, ToSchema)]
pub struct Health {
    /// `ok`.
    pub status: String,
    /// On `/readyz`: the database the records are in, `sqlite` (one machine) or
    /// `postgresql` (shared by several nodes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub database: Option<String>,
}
