//! The files of each frame of a job of several views (`/v1/jobs/{id}/frames/{k}/…`) and
//! the job's animation; frame 0 is also the job's own `image.png`, `depth.npy` and
//! `normal.npy`.

use std::sync::Arc;

use axum::extract::{FromRequestParts, Path, State};
use axum::http::request::Parts;
use axum::http::StatusCode;
use axum::response::Response;

use super::jobs::{result_file, ResultFile};
use super::IdPath;
use crate::job::files::ANIMATION_FILE;
use crate::render::outputs::{DEPTH_FILE, IMAGE_FILE, NORMAL_FILE};
use crate::server::error::{ApiError, ErrorBody};
use crate::server::state::AppState;

/// `{id}` and `{k}` of a frame's path; a `k` that is not a frame index is a JSON 404.
pub(crate) struct FramePath(String, usize);

impl<S: Send + Sync> FromRequestParts<S> for FramePath {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        let Path((id, k)) = Path::<(String, String)>::from_request_parts(parts, state)
            .await
            .map_err(|e| ApiError::bad_request("invalid_path", e.body_text()))?;
        match k.parse::<usize>() {
            Ok(k) => Ok(FramePath(id, k)),
            Err(_) => Err(ApiError::new(
                StatusCode::NOT_FOUND,
                "frame_not_found",
                format!(
                    "no frame '{}': frames are numbered 0, 1, … in the order of the cameras",
                    crate::server::ids::shown(&k)
                ),
            )),
        }
    }
}

/// Frame k's image (RGB8 PNG).
#[utoipa::path(get, path = "/v1/jobs/{id}/frames/{k}/image.png", tag = "jobs",
    params(("id" = String, Path, description = "Job id `job_…`."),
        ("k" = usize, Path, example = 0,
            description = "Frame index, 0 to the number of views − 1, in the order of the \
                           cameras (or of the orbit).")),
    responses(
        (status = 200, description = "PNG.", body = Vec<u8>, content_type = "image/png"),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 404, description = "No such job, or no such frame.", body = ErrorBody),
        (status = 409, description = "Not succeeded (yet).", body = ErrorBody)))]
pub async fn frame_image(
    State(state): State<Arc<AppState>>,
    FramePath(id, k): FramePath,
) -> Result<Response, ApiError> {
    result_file(
        state,
        id,
        ResultFile::Frame(k, IMAGE_FILE),
        "color",
        "image/png",
    )
    .await
}

/// Frame k's depth, float32 (H, W), +inf for a miss.
#[utoipa::path(get, path = "/v1/jobs/{id}/frames/{k}/depth.npy", tag = "jobs",
    params(("id" = String, Path, description = "Job id `job_…`."),
        ("k" = usize, Path, example = 0, description = "Frame index, from 0.")),
    responses(
        (status = 200, description = "NumPy .npy.", body = Vec<u8>,
            content_type = "application/octet-stream"),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 404, description = "No such job or frame, or depth not asked for.",
            body = ErrorBody),
        (status = 409, description = "Not succeeded (yet).", body = ErrorBody)))]
pub async fn frame_depth(
    State(state): State<Arc<AppState>>,
    FramePath(id, k): FramePath,
) -> Result<Response, ApiError> {
    let file = ResultFile::Frame(k, DEPTH_FILE);
    result_file(state, id, file, "depth", "application/octet-stream").await
}

/// Frame k's world-space unit normals, float32 (H, W, 3), 0 for a miss.
#[utoipa::path(get, path = "/v1/jobs/{id}/frames/{k}/normal.npy", tag = "jobs",
    params(("id" = String, Path, description = "Job id `job_…`."),
        ("k" = usize, Path, example = 0, description = "Frame index, from 0.")),
    responses(
        (status = 200, description = "NumPy .npy.", body = Vec<u8>,
            content_type = "application/octet-stream"),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 404, description = "No such job or frame, or normal not asked for.",
            body = ErrorBody),
        (status = 409, description = "Not succeeded (yet).", body = ErrorBody)))]
pub async fn frame_normal(
    State(state): State<Arc<AppState>>,
    FramePath(id, k): FramePath,
) -> Result<Response, ApiError> {
    let file = ResultFile::Frame(k, NORMAL_FILE);
    result_file(state, id, file, "normal", "application/octet-stream").await
}

/// The colour frames as one animated PNG (APNG, looping, 1/10 s a frame), when the
/// scene's `outputs` asked for "animation".
#[utoipa::path(get, path = "/v1/jobs/{id}/animation.png", tag = "jobs",
    params(("id" = String, Path, description = "Job id `job_…`.")),
    responses(
        (status = 200, description = "Animated PNG.", body = Vec<u8>, content_type = "image/png"),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 404, description = "No such job, or animation not asked for.",
            body = ErrorBody),
        (status = 409, description = "Not succeeded (yet).", body = ErrorBody)))]
pub async fn job_animation(
    State(state): State<Arc<AppState>>,
    IdPath(id): IdPath,
) -> Result<Response, ApiError> {
    let file = ResultFile::Job(ANIMATION_FILE);
    result_file(state, id, file, "animation", "image/png").await
}
