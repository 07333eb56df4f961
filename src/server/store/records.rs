//! What the store keeps about volumes and jobs.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::geometry::Affine;
use crate::volume::synthetic::SyntheticSpec;

/// A job's life: queued → running → succeeded | failed | canceled (a restart puts
/// running jobs back to queued).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum JobStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Canceled,
}

impl JobStatus {
    pub const ALL: [JobStatus; 5] = [
        JobStatus::Queued,
        JobStatus::Running,
        JobStatus::Succeeded,
        JobStatus::Failed,
        JobStatus::Canceled,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Succeeded => "succeeded",
            JobStatus::Failed => "failed",
            JobStatus::Canceled => "canceled",
        }
    }

    pub fn parse(s: &str) -> Option<JobStatus> {
        Self::ALL.into_iter().find(|st| st.as_str() == s)
    }
}

/// Where a stored volume's samples come from.
#[derive(Debug, Clone, PartialEq)]
pub enum VolumeSource {
    /// f32 little-endian samples, x fastest, in the blob `samples_key(id)`.
    Samples,
    /// An analytic volume: nothing stored but its description.
    Synthetic(SyntheticSpec),
}

#[derive(Debug, Clone, PartialEq)]
pub struct VolumeRecord {
    pub id: String,
    pub dims: [usize; 3],
    pub spacing: [f64; 3],
    /// Bytes of stored samples (0 for synthetic volumes).
    pub bytes: u64,
    pub source: VolumeSource,
    pub created_ms: i64,
    /// World → scanner RAS, as the uploaded file placed its samples.
    pub to_scanner: Affine,
}

impl VolumeRecord {
    /// The record of a synthetic volume: its description only, sampled when a job runs.
    pub fn synthetic(id: String, spec: SyntheticSpec, created_ms: i64) -> Self {
        VolumeRecord {
            id,
            dims: spec.size(),
            spacing: [1.0; 3],
            bytes: 0,
            source: VolumeSource::Synthetic(spec),
            created_ms,
            to_scanner: Affine::IDENTITY,
        }
    }

    /// The blob holding a sampled volume's samples.
    pub fn samples_key(id: &str) -> String {
        format!("volumes/{id}.f32")
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct JobRecord {
    pub id: String,
    pub status: JobStatus,
    /// The scene JSON as accepted.
    pub scene: String,
    pub error: Option<String>,
    /// stats.json, once succeeded.
    pub stats: Option<String>,
    pub created_ms: i64,
}

impl JobRecord {
    /// The blob of one of a job's result files.
    pub fn result_key(id: &str, file: &str) -> String {
        format!("jobs/{id}/{file}")
    }

    /// Where all of a job's result files are.
    pub fn result_dir(id: &str) -> String {
        format!("jobs/{id}")
    }
}
