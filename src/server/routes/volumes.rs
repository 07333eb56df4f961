//! `/v1/volumes`: uploads (raw with a query; NIfTI, NRRD, MetaImage, VTK and DICOM zips by
//! their first bytes) and synthetic volumes, both content-addressed; lookup and deletion.

use std::io::Write;
use std::sync::Arc;

use axum::body::Body;
use axum::extract::{Query, State};
use axum::http::{header, HeaderMap, StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Deserialize;
use utoipa::IntoParams;

use super::{blocking, checked_id, IdPath};
use crate::server::body::{content_length, read_text, spool, Spooled};
use crate::server::error::{ApiError, ErrorBody};
use crate::server::ids::{self, now_ms, VOLUME_ID_PREFIX};
use crate::server::state::AppState;
use crate::server::store::{VolumeRecord, VolumeSource};
use crate::server::views::{VolumeList, VolumeView};
use crate::volume::ingest::{read_stream, DType, Endian, RawSpec};
use crate::volume::synthetic::SyntheticSpec;
use crate::volume::CubicVolume;

/// How a raw body is laid out. NIfTI, NRRD, MetaImage and VTK bodies need none of it.
#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct UploadQuery {
    /// `X,Y,Z` samples per axis (x fastest in the body).
    #[param(example = "64,64,64")]
    pub dims: Option<String>,
    /// `u8`, `i8`, `u16`, `i16`, `u32`, `i32`, `f32` or `f64`.
    #[param(value_type = Option<String>, example = "u8")]
    pub dtype: Option<DType>,
    /// `SX,SY,SZ` world units per sample step (default 1,1,1).
    #[param(example = "1,1,1")]
    pub spacing: Option<String>,
    /// `little` (default) or `big`.
    #[param(value_type = Option<String>, example = "little")]
    pub endian: Option<Endian>,
}

fn three<T: std::str::FromStr>(field: &str, text: &str, what: &str) -> Result<[T; 3], ApiError> {
    let parts: Vec<Result<T, _>> = text.split(',').map(|p| p.trim().parse::<T>()).collect();
    match parts.as_slice() {
        [Ok(_), Ok(_), Ok(_)] => {
            let mut it = parts.into_iter().flatten();
            match (it.next(), it.next(), it.next()) {
                (Some(a), Some(b), Some(c)) => Ok([a, b, c]),
                _ => Err(bad_three(field, text, what)),
            }
        }
        _ => Err(bad_three(field, text, what)),
    }
}

fn bad_three(field: &str, text: &str, what: &str) -> ApiError {
    ApiError::bad_request(
        "invalid_query",
        format!("query `{field}`: expected three {what} separated by commas, got '{text}'"),
    )
}

/// The raw layout from the query; None when the query says nothing (a headed format).
fn raw_spec(q: &UploadQuery) -> Result<Option<RawSpec>, ApiError> {
    let (dims, dtype) = match (&q.dims, q.dtype) {
        (None, None) if q.spacing.is_none() && q.endian.is_none() => return Ok(None),
        (Some(d), Some(t)) => (three::<usize>("dims", d, "integers")?, t),
        _ => {
            return Err(ApiError::bad_request(
                "invalid_query",
                "a raw body needs both `dims=X,Y,Z` and `dtype=…` in the query \
                 (NIfTI, NRRD, MetaImage and VTK bodies need no query)",
            ))
        }
    };
    let spacing = match &q.spacing {
        Some(s) => three::<f64>("spacing", s, "numbers")?,
        None => [1.0; 3],
    };
    Ok(Some(RawSpec {
        dims,
        dtype,
        endian: q.endian.unwrap_or(Endian::Little),
        spacing,
    }))
}

fn check_samples(samples: u64, limit: u64) -> Result<(), ApiError> {
    if samples > limit {
        return Err(ApiError::bad_request(
            "volume_too_large",
            format!("the volume has {samples} samples; this service takes at most {limit}"),
        ));
    }
    Ok(())
}

fn created(view: VolumeView) -> Response {
    let location = format!("/v1/volumes/{}", view.id);
    (
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        Json(view),
    )
        .into_response()
}

/// Upload a volume. The body streams to a file in the data directory; its SHA-256 (with
/// the query) is the id, so the same upload twice gives the same volume.
#[utoipa::path(post, path = "/v1/volumes", tag = "volumes", params(UploadQuery),
    request_body(content = Vec<u8>, content_type = "application/octet-stream",
        description = "Raw samples (x fastest, exactly dims × sample size bytes), or a \
                       NIfTI-1 (.nii, .nii.gz), NRRD, MetaImage (.mha: the samples after \
                       the header, ElementDataFile = LOCAL) or VTK image data (.vti) file, \
                       or a zip of DICOM slices."),
    responses(
        (status = 201, description = "Stored (or already stored).", body = VolumeView),
        (status = 400, description = "Bad query, wrong byte count, unreadable file, too \
                                      many samples.", body = ErrorBody),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 413, description = "Body over the limit, or a header whose samples \
                                      decode past --max-volume-samples.", body = ErrorBody)))]
pub async fn upload_volume(
    State(state): State<Arc<AppState>>,
    uri: Uri,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let query = Query::<UploadQuery>::try_from_uri(&uri)
        .map_err(|e| ApiError::bad_request("invalid_query", e.body_text()))?
        .0;
    let raw = raw_spec(&query)?;
    let limits = &state.config;
    let prefix = match &raw {
        Some(spec) => {
            let samples = spec.sample_count().map_err(ApiError::from_volume)? as u64;
            check_samples(samples, limits.max_volume_samples)?;
            let expected = spec.byte_count().map_err(ApiError::from_volume)?;
            if let Some(got) = content_length(&headers) {
                if got != expected && got <= limits.max_body_bytes {
                    return Err(wrong_size(spec, expected, got));
                }
            }
            format!(
                "raw dims={:?} dtype={:?} endian={:?} spacing={:?}\n",
                spec.dims, spec.dtype, spec.endian, spec.spacing
            )
        }
        None => "headed\n".to_string(),
    };
    let spooled = spool(
        &headers,
        body,
        &state.spool_dir,
        limits.max_body_bytes,
        limits.body_pace,
        prefix.as_bytes(),
    )
    .await?;
    if let Some(spec) = &raw {
        let expected = spec.byte_count().map_err(ApiError::from_volume)?;
        if spooled.bytes != expected {
            return Err(wrong_size(spec, expected, spooled.bytes));
        }
    }
    // Decoding holds up to the decoded size in memory: only so many at once.
    let _decoding = state
        .decodes
        .acquire()
        .await
        .map_err(|e| ApiError::internal(format!("the decode limiter is closed: {e}")))?;
    let view = blocking(&state, move |s| {
        let _counted = s.metrics.decoding();
        store_upload(s, spooled, raw)
    })
    .await?;
    Ok(created(view))
}

fn wrong_size(spec: &RawSpec, expected: u64, got: u64) -> ApiError {
    ApiError::bad_request(
        "wrong_size",
        format!(
            "the body has {got} bytes; dims {:?} of {:?} need exactly {expected} bytes",
            spec.dims, spec.dtype
        ),
    )
}

/// Parses the spooled upload and stores its samples as f32 (unless already stored).
fn store_upload(
    state: &AppState,
    spooled: Spooled,
    raw: Option<RawSpec>,
) -> Result<VolumeView, ApiError> {
    let id = ids::from_digest(VOLUME_ID_PREFIX, spooled.digest.clone());
    if let Some(existing) = state.store.volume(&id)? {
        return Ok(VolumeView::of(&existing));
    }
    let file = std::fs::File::open(&spooled.path)
        .map_err(|e| ApiError::internal(format!("cannot reopen the spooled upload: {e}")))?;
    let volume = read_stream(
        file,
        raw.as_ref(),
        state.config.max_volume_samples,
        "the upload",
    )
    .map_err(ApiError::from_volume)?;
    drop(spooled);
    check_samples(volume.len() as u64, state.config.max_volume_samples)?;
    state
        .blobs
        .put_with(&VolumeRecord::samples_key(&id), &mut |w| {
            write_f32(w, &volume)
        })?;
    let record = VolumeRecord {
        id,
        dims: volume.dims,
        spacing: volume.spacing,
        bytes: volume.len() as u64 * 4,
        source: VolumeSource::Samples,
        created_ms: now_ms(),
        to_scanner: volume.to_scanner,
    };
    state.store.put_volume(&record)?;
    Ok(VolumeView::of(&record))
}

fn write_f32(w: &mut dyn Write, volume: &CubicVolume) -> std::io::Result<()> {
    for chunk in volume.data.chunks(1 << 16) {
        let bytes: Vec<u8> = chunk.iter().flat_map(|v| v.to_le_bytes()).collect();
        w.write_all(&bytes)?;
    }
    Ok(())
}

/// The id a synthetic description gets: the hash of it with every default filled in.
pub fn synthetic_volume_id(spec: &SyntheticSpec) -> Result<String, ApiError> {
    crate::server::runner::synthetic_key(spec).map_err(|e| ApiError::internal(e.to_string()))
}

/// Parses a synthetic description, bare or wrapped as `{"synthetic": {…}}`.
pub fn parse_synthetic(text: &str) -> Result<SyntheticSpec, ApiError> {
    let value: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| ApiError::bad_request("invalid_json", format!("the body is not JSON: {e}")))?;
    let inner = match &value {
        serde_json::Value::Object(m) if m.len() == 1 && m.contains_key("synthetic") => {
            &m["synthetic"]
        }
        other => other,
    };
    SyntheticSpec::from_json(&inner.to_string())
        .map_err(|e| ApiError::bad_request("invalid_synthetic", e.to_string()))
}

/// Store a synthetic volume (its description only: it is sampled on the lattice when a
/// job renders it).
#[utoipa::path(post, path = "/v1/volumes/synthetic", tag = "volumes",
    request_body(content = Object, content_type = "application/json",
        description = "A synthetic object (schema Synthetic), bare or as \
                       {\"synthetic\": {…}}.",
        example = json!({"kind": "sphere", "size": [32, 32, 32], "radius": 10.0})),
    responses(
        (status = 201, description = "Stored (or already stored).", body = VolumeView),
        (status = 400, description = "Not JSON, an unknown field or a bad value.",
            body = ErrorBody),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 413, description = "Body over the JSON limit.", body = ErrorBody)))]
pub async fn create_synthetic(
    State(state): State<Arc<AppState>>,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let text = read_text(
        &headers,
        body,
        state.config.max_json_bytes,
        state.config.body_pace,
    )
    .await?;
    let spec = parse_synthetic(&text)?;
    check_samples(spec.sample_count() as u64, state.config.max_volume_samples)?;
    let id = synthetic_volume_id(&spec)?;
    let view = blocking(&state, move |s| {
        let record = VolumeRecord::synthetic(id.clone(), spec, now_ms());
        s.store.put_volume(&record)?;
        let stored = s.store.volume(&id)?.unwrap_or(record);
        Ok(VolumeView::of(&stored))
    })
    .await?;
    Ok(created(view))
}

/// Every stored volume, oldest first.
#[utoipa::path(get, path = "/v1/volumes", tag = "volumes",
    responses(
        (status = 200, description = "The volumes.", body = VolumeList),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody)))]
pub async fn list_volumes(
    State(state): State<Arc<AppState>>,
) -> Result<Json<VolumeList>, ApiError> {
    let list = blocking(&state, |s| {
        Ok(VolumeList {
            volumes: s.store.volumes()?.iter().map(VolumeView::of).collect(),
        })
    })
    .await?;
    Ok(Json(list))
}

/// A stored volume's description.
#[utoipa::path(get, path = "/v1/volumes/{id}", tag = "volumes",
    params(("id" = String, Path, description = "Volume id `vol_…`.")),
    responses(
        (status = 200, description = "The volume.", body = VolumeView),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 404, description = "No such volume.", body = ErrorBody)))]
pub async fn get_volume(
    State(state): State<Arc<AppState>>,
    IdPath(id): IdPath,
) -> Result<Json<VolumeView>, ApiError> {
    checked_id(&id, VOLUME_ID_PREFIX, "volume")?;
    let view = blocking(&state, move |s| match s.store.volume(&id)? {
        Some(v) => Ok(VolumeView::of(&v)),
        None => Err(ApiError::not_found("volume", &id)),
    })
    .await?;
    Ok(Json(view))
}

/// Deletes a volume and its samples. Jobs already queued on it then fail.
#[utoipa::path(delete, path = "/v1/volumes/{id}", tag = "volumes",
    params(("id" = String, Path, description = "Volume id `vol_…`.")),
    responses(
        (status = 204, description = "Deleted."),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody),
        (status = 404, description = "No such volume.", body = ErrorBody)))]
pub async fn delete_volume(
    State(state): State<Arc<AppState>>,
    IdPath(id): IdPath,
) -> Result<StatusCode, ApiError> {
    checked_id(&id, VOLUME_ID_PREFIX, "volume")?;
    blocking(&state, move |s| {
        if !s.store.delete_volume(&id)? {
            return Err(ApiError::not_found("volume", &id));
        }
        s.blobs.delete(&VolumeRecord::samples_key(&id))?;
        Ok(StatusCode::NO_CONTENT)
    })
    .await
}
