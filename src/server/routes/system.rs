//! Liveness and metrics.

use std::sync::Arc;

use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::IntoResponse;
use axum::Json;

use super::blocking;
use crate::server::error::{ApiError, ErrorBody};
use crate::server::metrics::Snapshot;
use crate::server::state::AppState;
use crate::server::views::Health;

/// Liveness: answers without a token.
#[utoipa::path(get, path = "/healthz", tag = "system",
    responses((status = 200, description = "The service is up.", body = Health)))]
pub async fn healthz() -> Json<Health> {
    Json(Health {
        status: "ok".into(),
        database: None,
    })
}

/// Readiness: 200 when the store, the blob directory and the upload spool take writes
/// (a real write, its answer reused for a second), 503 otherwise. Answers without a token.
#[utoipa::path(get, path = "/readyz", tag = "system",
    responses(
        (status = 200, description = "The service can take work.", body = Health),
        (status = 503, description = "The store or the data directory cannot be written.",
            body = ErrorBody)))]
pub async fn readyz(State(state): State<Arc<AppState>>) -> Result<Json<Health>, ApiError> {
    blocking(&state, |s| {
        s.readiness.check(s).map_err(|message| {
            let mut e = ApiError::new(StatusCode::SERVICE_UNAVAILABLE, "not_ready", message);
            e.retry_after = Some(1);
            e
        })
    })
    .await?;
    Ok(Json(Health {
        status: "ready".into(),
        database: Some(state.store.engine().into()),
    }))
}

/// This document: the OpenAPI 3.1 description of the API the server implements (the
/// same as api/openapi.json). Answers without a token.
#[utoipa::path(get, path = "/openapi.json", tag = "system",
    responses((status = 200, description = "OpenAPI 3.1 JSON.", body = Object)))]
pub async fn openapi_document() -> impl IntoResponse {
    static DOCUMENT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    let text = DOCUMENT.get_or_init(crate::server::openapi_json).clone();
    ([(header::CONTENT_TYPE, "application/json")], text)
}

/// Prometheus text: queue depth, jobs by state, stage timings, cache use.
#[utoipa::path(get, path = "/metrics", tag = "system",
    responses(
        (status = 200, description = "Prometheus text format 0.0.4.", body = String,
            content_type = "text/plain"),
        (status = 401, description = "Token missing or wrong.", body = ErrorBody)))]
pub async fn metrics(State(state): State<Arc<AppState>>) -> Result<impl IntoResponse, ApiError> {
    let text = blocking(&state, |s| {
        let snapshot = Snapshot {
            // The node's own counters stay readable while the database is unreachable.
            queue_depth: s.queue.len().ok(),
            jobs: s.store.count_jobs().ok(),
            cache_bytes: s.cache.bytes(),
            cache_entries: s.cache.len(),
            claims: s.queue.claim_stats(),
        };
        Ok(s.metrics.render(&snapshot))
    })
    .await?;
    Ok(([(header::CONTENT_TYPE, "text/plain; version=0.0.4")], text))
}
