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
    Volume(#[from] VolumeError),
    #[error("surface: {0}")]
    Surface(#[from] SurfaceError),
    #[error("render: {0}")]
    Render(#[from] RenderError),
    #[error("{0}")]
    Unsupported(String),
    #[error("the job was cancelled")]
    Cancelled,
}
