//! `/v1/jobs`: submit a scene, follow it, fetch its results, cancel it.

use std::sync::Arc;

use axum::body::Body;
use axum::extract::{Query, State};
use axum::http::{header, HeaderMap, StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Deserialize;
use utoipa::IntoParams;

use super::volumes::parse_synthetic;
use super::{blocking, checked_id, IdPath};
use crate::job::files::frame_file;
use crate::job::scene::{OutputKind, VolumeSpec};
use crate::job::Scene;
use crate::render::outputs::{DEPTH_FILE, IMAGE_FILE, NORMAL_FILE};
use crate::render::Antialias;
use crate::server::body::read_text;
use crate::server::error::{ApiError, ErrorBody};
use crate::server::ids::{self, now_ms, JOB_ID_PREFIX, VOLUME_ID_PREFIX};
use crate::server::state::AppState;
use crate::server::store::{JobRecord, JobStatus, VolumeSource};
use crate::server::views::{JobList, JobView};

/// Longest Idempotency-Key accepted.
const MAX_IDEMPOTENCY_KEY: usize = 200;
/// Seconds a client is told to wait when the queue is full.
const RETRY_AFTER_S: u64 = 5;

/// Checks what can be checked before the job is queued: the scene, its volume, the limits.
fn check_scene(state: &AppState, scene: &Scene) -> Result<(), ApiError> {
    let mut synthetic = matches!(scene.volume, VolumeSpec::Synthetic(_));
    let input_samples = match &scene.volume {
        VolumeSpec::Id(id) => {
            if !ids::is_valid(id, VOLUME_ID_PREFIX) {
                return Err(ApiError::bad_request(
                    "invalid_scene",
                    format!(
                        "`volume`: '{}' is not a volume id (\"vol_\" followed by [a-z0-9_])",
                        ids::shown(id)
                    ),
                ));
            }
            let volume = state.store.volume(id)?.ok_or_else(|| {
                ApiError::new(
                    StatusCode::NOT_FOUND,
                    "volume_not_found",
                    format!("`volume`: no volume with id '{id}'; upload it with POST /v1/volumes"),
                )
            })?;
            synthetic = matches!(volume.source, VolumeSource::Synthetic(_));
            volume.dims.iter().map(|&n| n as u64).product::<u64>()
        }
        VolumeSpec::Synthetic(v) => parse_synthetic(&v.to_string())?.sample_count() as u64,
        VolumeSpec::File(_) => {
            return Err(ApiError::bad_request(
                "file_volume_refused",
                "`volume`: {\"file\": …} names a path on the server's machine and is for the \
                 command line only; upload the volume with POST /v1/volumes and give its id",
            ))
        }
    };
    if scene.outputs.contains(&OutputKind::Errors) && !synthetic {
        return Err(ApiError::bad_request(
            "invalid_scene",
            "`outputs`: \"errors\" compares with a synthetic volume's analytic surface, and \
             this volume is samples; ask for color, depth or normal",
        ));
    }
    let lattice_samples = input_samples as f64 * scene.lattice.density;
    let limit = state.config.max_volume_samples;
    if lattice_samples > limit as f64 {
        return Err(ApiError::bad_request(
            "volume_too_large",
            format!(
                "`lattice.density`: {input_samples} samples × {} = {lattice_samples:.0} lattice \
                 samples; this service takes at most {limit}",
                scene.lattice.density
            ),
        ));
    }
    let (w, h) = (scene.image.width as u64, scene.image.height as u64);
    let per_pixel = match scene.image.antialias {
        Antialias::Grid(n) => (n as u64).pow(2),
        Antialias::Adaptive => 1,
    };
    let max = state.config.max_image_pixels;
    if w * h > max || w * h * per_pixel > max.saturating_mul(16) {
        return Err(ApiError::bad_request(
            "image_too_large",
            format!(
                "`image`: {w}×{h} pixels ({per_pixel} samples each); this service renders at \
                 most {max} pixels and 16 × that many samples"
            ),
        ));
    }
    Ok(())
}

fn idempotency_key(headers: &HeaderMap) -> Result<Option<String>, ApiError> {
    let Some(value) = headers.get("idempotency-key") else {
        return Ok(None);
    };
    let bytes = value.as_bytes();
    let visible = bytes.iter().all(|b| (0x21..=0x7e).contains(b));
    if visible && !bytes.is_empty() && bytes.len() <= MAX_IDEMPOTENCY_KEY {
        return Ok(Some(String::from_utf8_lossy(bytes).into_owned()));
    }
    Err(ApiError::bad_request(
        "invalid_idempotency_key",
        format!(
            "header Idempotency-Key: {} bytes{}; expected 1 to {MAX_IDEMPOTENCY_KEY} visible \
             ASCII characters (! to ~, no spaces)",
            bytes.len(),
            if visible {
                ""
            } else {
                " with a space or a character that is not visible ASCII"
            }
        ),
    ))
}

fn accepted(view: JobView) -> Response {
    let location = format!("/v1/jobs/{}", view.id);
    (
        StatusCode::ACCEPTED,
        [(header::LOCATION, location)],
        Json(view),
    )
        .into_response()
}

/// Queue a render job. With an Idempotency-Key already used, answers that key's job.
#[utoipa::path(post, path = "/v1/jobs", tag = "jobs",
    params(("Idempotency-Key" = Option<String>, Header, pattern = r"^[!-~]{1,200}$",
        example = "render-0001",
        max_length = 200, min_length = 1,
        description = "1 to 200 visible ASCII characters; a repeated key returns the first \
                       job submitted with it (even while the queue is full).")),
    request_body(content = Object, content_type = "application/json",
        description = "The scene to render (schema Scene); `volume` is a volume id or \
                       {\"synthetic\": {…}}; `camera` (one view), `cameras` or `camera` with \
                       `orbit` (several). Unknown fields are errors naming the field.",
        example = json!({
            "volume": {"synthetic": {"kind": "sphere", "size": [32, 32, 32], "radius": 10.0}},
            "lattice": {"kind": "bcc", "density": 1.0},
            "camera": {"eye": [60, 40, 30], "target": [15.5, 15.5, 15.5]},
            "orbit": {"frames": 4, "degrees": 360},
            "image": {"width": 32, "height": 32},
            "outputs": ["color", "depth", "normal", "animation"]
        })),
    responses(
        (status = 202, description = "Queued; Location is the job.", body = JobView),
        (status = 400, description = "Malformed scene, unknown field, bad value, file volume, \
                                      over a limit.", body = ErrorBody),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 404, description = "The scene's volume id is unknown.", body = ErrorBody),
        (status = 413, description = "Body over the limit.", body = ErrorBody),
        (status = 503, description = "Queue full; see Retry-After.", body = ErrorBody)))]
pub async fn submit_job(
    State(state): State<Arc<AppState>>,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let key = idempotency_key(&headers)?;
    let text = read_text(
        &headers,
        body,
        state.config.max_json_bytes,
        state.config.body_pace,
    )
    .await?;
    let scene = Scene::from_json(&text)
        .map_err(|e| ApiError::bad_request("invalid_scene", e.to_string()))?;
    let view = blocking(&state, move |s| {
        // A replay answers the job it first made, whatever the queue or the scene's
        // volume are now.
        if let Some(k) = key.as_deref() {
            if let Some(job) = s.store.job_by_idempotency_key(k)? {
                return Ok(JobView::of(&job, &s.live));
            }
        }
        check_scene(s, &scene)?;
        let scene_json =
            serde_json::to_string(&scene).map_err(|e| ApiError::internal(e.to_string()))?;
        let record = JobRecord {
            id: ids::new_job_id(),
            status: JobStatus::Queued,
            scene: scene_json,
            error: None,
            stats: None,
            created_ms: now_ms(),
            claim: 0,
            progress: 0.0,
        };
        let _submitting = s.submit.lock().unwrap_or_else(|e| e.into_inner());
        if s.queue.len()? >= s.config.queue_capacity {
            return Err(queue_full(s));
        }
        let (job, inserted) = s.store.insert_job(&record, key.as_deref())?;
        if !inserted {
            return Ok(JobView::of(&job, &s.live));
        }
        s.metrics.overload_ended();
        if s.queue.push(job.id.clone()).is_err() {
            // Not reached while submissions hold the lock; a job is never left queued
            // outside the queue all the same.
            s.store.transition(
                &job.id,
                JobStatus::Queued,
                JobStatus::Failed,
                Some("refused: the queue was full"),
                None,
            )?;
            return Err(queue_full(s));
        }
        Ok(JobView::of(&job, &s.live))
    })
    .await?;
    Ok(accepted(view))
}

fn queue_full(state: &AppState) -> ApiError {
    let queued = state.config.queue_capacity;
    state.metrics.overload_refused(queued);
    let mut e = ApiError::new(
        StatusCode::SERVICE_UNAVAILABLE,
        "queue_full",
        format!("{queued} jobs are waiting, the most this service queues; retry later"),
    );
    e.retry_after = Some(RETRY_AFTER_S);
    e
}

/// `?status=` of `GET /v1/jobs`.
#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct ListQuery {
    /// Only jobs in this state.
    pub status: Option<JobStatus>,
}

/// Jobs in submission order.
#[utoipa::path(get, path = "/v1/jobs", tag = "jobs", params(ListQuery),
    responses(
        (status = 200, description = "The jobs.", body = JobList),
        (status = 400, description = "Unknown status.", body = ErrorBody),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody)))]
pub async fn list_jobs(
    State(state): State<Arc<AppState>>,
    uri: Uri,
) -> Result<Json<JobList>, ApiError> {
    let query = Query::<ListQuery>::try_from_uri(&uri)
        .map_err(|e| {
            ApiError::bad_request(
                "invalid_query",
                format!(
                    "{}; `status` is one of queued, running, succeeded, failed, canceled",
                    e.body_text()
                ),
            )
        })?
        .0;
    let list = blocking(&state, move |s| {
        let jobs = s.store.jobs(query.status)?;
        Ok(JobList {
            jobs: jobs.iter().map(|j| JobView::of(j, &s.live)).collect(),
        })
    })
    .await?;
    Ok(Json(list))
}

async fn find_job(state: &Arc<AppState>, id: String) -> Result<JobRecord, ApiError> {
    checked_id(&id, JOB_ID_PREFIX, "job")?;
    blocking(state, move |s| {
        s.store
            .job(&id)?
            .ok_or_else(|| ApiError::not_found("job", &id))
    })
    .await
}

/// A job's status, progress, error and stats.
#[utoipa::path(get, path = "/v1/jobs/{id}", tag = "jobs",
    params(("id" = String, Path, description = "Job id `job_…`.")),
    responses(
        (status = 200, description = "The job.", body = JobView),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 404, description = "No such job.", body = ErrorBody)))]
pub async fn get_job(
    State(state): State<Arc<AppState>>,
    IdPath(id): IdPath,
) -> Result<Json<JobView>, ApiError> {
    let job = find_job(&state, id).await?;
    Ok(Json(JobView::of(&job, &state.live)))
}

/// Cancels a queued or running job (a running one stops at its next progress check).
#[utoipa::path(delete, path = "/v1/jobs/{id}", tag = "jobs",
    params(("id" = String, Path, description = "Job id `job_…`.")),
    responses(
        (status = 200, description = "Cancelled.", body = JobView),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 404, description = "No such job.", body = ErrorBody),
        (status = 409, description = "The job had already finished.", body = ErrorBody)))]
pub async fn cancel_job(
    State(state): State<Arc<AppState>>,
    IdPath(id): IdPath,
) -> Result<Json<JobView>, ApiError> {
    checked_id(&id, JOB_ID_PREFIX, "job")?;
    let view = blocking(&state, move |s| {
        let cancel = |from| {
            s.store
                .transition(&id, from, JobStatus::Canceled, None, None)
        };
        if cancel(JobStatus::Queued)? {
            s.queue.remove(&id);
        } else if cancel(JobStatus::Running)? {
            if let Some(control) = s.live.get(&id) {
                control.cancel();
            }
        }
        let job = s
            .store
            .job(&id)?
            .ok_or_else(|| ApiError::not_found("job", &id))?;
        if job.status != JobStatus::Canceled {
            return Err(ApiError::new(
                StatusCode::CONFLICT,
                "already_finished",
                format!("job {id} has already finished: it {}", job.status.as_str()),
            ));
        }
        Ok(JobView::of(&job, &s.live))
    })
    .await?;
    Ok(Json(view))
}

/// A finished job, or 409 with its status.
async fn succeeded_job(state: &Arc<AppState>, id: String) -> Result<JobRecord, ApiError> {
    let job = find_job(state, id).await?;
    if job.status != JobStatus::Succeeded {
        let why = job
            .error
            .as_deref()
            .map(|e| format!(": {e}"))
            .unwrap_or_default();
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            "not_finished",
            format!(
                "job {} is {}{why}; results exist once it has succeeded",
                job.id,
                job.status.as_str()
            ),
        ));
    }
    Ok(job)
}

/// Which of a job's result files a route serves: a file of frame k (`image.png`,
/// `depth.npy`, `normal.npy`), or one of the whole job (`animation.png`).
#[derive(Debug, Clone, Copy)]
pub(super) enum ResultFile {
    Frame(usize, &'static str),
    Job(&'static str),
}

/// A succeeded job's result file; 404 for a frame the job does not have, or an output
/// its scene did not ask for (`output` names it).
pub(super) async fn result_file(
    state: Arc<AppState>,
    id: String,
    file: ResultFile,
    output: &'static str,
    content_type: &'static str,
) -> Result<Response, ApiError> {
    let job = succeeded_job(&state, id).await?;
    let scene = Scene::from_json(&job.scene).map_err(|e| {
        ApiError::internal(format!(
            "job {} has a stored scene that does not parse: {e}",
            job.id
        ))
    })?;
    let name = match file {
        ResultFile::Frame(k, name) => {
            let count = scene.views().len();
            if k >= count {
                return Err(ApiError::new(
                    StatusCode::NOT_FOUND,
                    "frame_not_found",
                    format!(
                        "job {} has {count} frame{} (0 to {}); there is no frame {k}",
                        job.id,
                        if count == 1 { "" } else { "s" },
                        count.saturating_sub(1)
                    ),
                ));
            }
            frame_file(name, k, scene.numbered_frames())
        }
        ResultFile::Job(name) => name.to_string(),
    };
    let bytes = blocking(&state, move |s| {
        s.blobs.get(&job.result_key(&name))?.ok_or_else(|| {
            ApiError::new(
                StatusCode::NOT_FOUND,
                "not_asked",
                format!(
                    "job {} has no {name}: its scene's `outputs` did not ask for \"{output}\"",
                    job.id
                ),
            )
        })
    })
    .await?;
    Ok(([(header::CONTENT_TYPE, content_type)], Body::from(bytes)).into_response())
}

/// The rendered image (RGB8 PNG); of frame 0 in a job of several views.
#[utoipa::path(get, path = "/v1/jobs/{id}/image.png", tag = "jobs",
    params(("id" = String, Path, description = "Job id `job_…`.")),
    responses(
        (status = 200, description = "PNG.", body = Vec<u8>, content_type = "image/png"),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 404, description = "No such job.", body = ErrorBody),
        (status = 409, description = "Not succeeded (yet).", body = ErrorBody)))]
pub async fn job_image(
    State(state): State<Arc<AppState>>,
    IdPath(id): IdPath,
) -> Result<Response, ApiError> {
    result_file(
        state,
        id,
        ResultFile::Frame(0, IMAGE_FILE),
        "color",
        "image/png",
    )
    .await
}

/// Depth of the centre ray's first hit, float32 (H, W), +inf for a miss; of frame 0 in a
/// job of several views.
#[utoipa::path(get, path = "/v1/jobs/{id}/depth.npy", tag = "jobs",
    params(("id" = String, Path, description = "Job id `job_…`.")),
    responses(
        (status = 200, description = "NumPy .npy.", body = Vec<u8>,
            content_type = "application/octet-stream"),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 404, description = "No such job, or depth not asked for.", body = ErrorBody),
        (status = 409, description = "Not succeeded (yet).", body = ErrorBody)))]
pub async fn job_depth(
    State(state): State<Arc<AppState>>,
    IdPath(id): IdPath,
) -> Result<Response, ApiError> {
    result_file(
        state,
        id,
        ResultFile::Frame(0, DEPTH_FILE),
        "depth",
        "application/octet-stream",
    )
    .await
}

/// World-space unit normal at the centre ray's hit, float32 (H, W, 3), 0 for a miss; of
/// frame 0 in a job of several views.
#[utoipa::path(get, path = "/v1/jobs/{id}/normal.npy", tag = "jobs",
    params(("id" = String, Path, description = "Job id `job_…`.")),
    responses(
        (status = 200, description = "NumPy .npy.", body = Vec<u8>,
            content_type = "application/octet-stream"),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 404, description = "No such job, or normal not asked for.", body = ErrorBody),
        (status = 409, description = "Not succeeded (yet).", body = ErrorBody)))]
pub async fn job_normal(
    State(state): State<Arc<AppState>>,
    IdPath(id): IdPath,
) -> Result<Response, ApiError> {
    result_file(
        state,
        id,
        ResultFile::Frame(0, NORMAL_FILE),
        "normal",
        "application/octet-stream",
    )
    .await
}

/// stats.json: timings, cached stages, skipped stages, counts, errors against the
/// analytic truth for synthetic volumes.
#[utoipa::path(get, path = "/v1/jobs/{id}/stats", tag = "jobs",
    params(("id" = String, Path, description = "Job id `job_…`.")),
    responses(
        (status = 200, description = "stats.json.", body = Object),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 404, description = "No such job.", body = ErrorBody),
        (status = 409, description = "Not succeeded (yet).", body = ErrorBody)))]
pub async fn job_stats(
    State(state): State<Arc<AppState>>,
    IdPath(id): IdPath,
) -> Result<Response, ApiError> {
    let job = succeeded_job(&state, id).await?;
    let stats = job.stats.unwrap_or_else(|| "{}".into());
    Ok(([(header::CONTENT_TYPE, "application/json")], stats).into_response())
}
