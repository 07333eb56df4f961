use thiserror::Error;

use crate::render::RenderError;
use crate::surface::SurfaceError;
use crate::volume::VolumeError;

use super::scene::SceneError;

/// Why a job failed. Each names the stage and what was wrong.
#[derive(Debug, Error)]
pub enum JobError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("volume: {0}")]
    Volume(VolumeError),
    #[error("surface: {0}")]
    Surface(SurfaceError),
    #[error("render: {0}")]
    Render(#[from] RenderError),
    #[error("{0}")]
    Unsupported(String),
    #[error("the job was cancelled")]
    Cancelled,
}

/// A stage stopped by its cancellation check is the job's cancellation, not a failure.
impl From<VolumeError> for JobError {
    fn from(e: VolumeError) -> Self {
        match e {
            VolumeError::Cancelled(_) => JobError::Cancelled,
            e => JobError::Volume(e),
        }
    }
}

impl From<SurfaceError> for JobError {
    fn from(e: SurfaceError) -> Self {
        match e {
            SurfaceError::Cancelled(_) => JobError::Cancelled,
            e => JobError::Surface(e),
        }
    }
}
