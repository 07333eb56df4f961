//! What the store keeps about volumes and jobs.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::geometry::Affine;
use crate::server::error::StoreError;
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

    /// The record's text columns, as every store keeps them.
    pub fn columns(&self) -> Result<VolumeColumns, StoreError> {
        let id = &self.id;
        Ok(VolumeColumns {
            dims: json(id, &self.dims)?,
            spacing: json(id, &self.spacing)?,
            synthetic: match &self.source {
                VolumeSource::Samples => None,
                VolumeSource::Synthetic(spec) => Some(json(id, spec)?),
            },
            to_scanner: Some(json(id, &self.to_scanner)?),
        })
    }

    /// The record of a stored row; a row that does not decode is corrupt. A missing
    /// placement (a store written without it) is the identity.
    pub fn from_columns(
        id: String,
        c: VolumeColumns,
        bytes: i64,
        created_ms: i64,
    ) -> Result<VolumeRecord, StoreError> {
        let source = match c.synthetic {
            None => VolumeSource::Samples,
            Some(json) => VolumeSource::Synthetic(
                SyntheticSpec::from_json(&json).map_err(|e| corrupt(&id, e))?,
            ),
        };
        Ok(VolumeRecord {
            dims: serde_json::from_str(&c.dims).map_err(|e| corrupt(&id, e))?,
            spacing: serde_json::from_str(&c.spacing).map_err(|e| corrupt(&id, e))?,
            bytes: bytes.max(0) as u64,
            source,
            created_ms,
            to_scanner: match c.to_scanner {
                None => Affine::IDENTITY,
                Some(json) => serde_json::from_str(&json).map_err(|e| corrupt(&id, e))?,
            },
            id,
        })
    }
}

/// A volume's columns kept as JSON text.
pub struct VolumeColumns {
    pub dims: String,
    pub spacing: String,
    pub synthetic: Option<String>,
    pub to_scanner: Option<String>,
}

/// A field of record `id` as JSON text.
fn json(id: &str, value: &impl Serialize) -> Result<String, StoreError> {
    serde_json::to_string(value).map_err(|e| corrupt(id, e))
}

/// The error of a stored record that does not decode.
pub fn corrupt(id: &str, problem: impl ToString) -> StoreError {
    StoreError::Corrupt {
        id: id.to_string(),
        problem: problem.to_string(),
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
    /// The claim the job runs or ran under: 0 on a single machine, else the count of
    /// claims so far in a shared database, whose run writes its results apart from the
    /// others' (a node that lost its claim cannot touch the winner's files).
    pub claim: u32,
    /// How far the run had come when its holder last said (0..1): a node shows it for a
    /// job another node runs.
    pub progress: f64,
}

impl JobRecord {
    /// The blob of one of the job's result files, of its current claim.
    pub fn result_key(&self, file: &str) -> String {
        format!("{}/{file}", self.result_dir())
    }

    /// Where the result files of the job's current claim are.
    pub fn result_dir(&self) -> String {
        Self::claim_dir(&self.id, self.claim)
    }

    /// Where the result files of job `id` under `claim` are.
    pub fn claim_dir(id: &str, claim: u32) -> String {
        match claim {
            0 => format!("jobs/{id}"),
            c => format!("jobs/{id}/c{c}"),
        }
    }
}
