//! Liveness and metrics.

use std::sync::Arc;

use axum::extract::State;
use axum::http::header;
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
    })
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
            queue_depth: s.queue.len(),
            jobs: s.store.count_jobs()?,
            cache_bytes: s.cache.bytes(),
            cache_entries: s.cache.len(),
        };
        Ok(s.metrics.render(&snapshot))
    })
    .await?;
    Ok(([(header::CONTENT_TYPE, "text/plain; version=0.0.4")], text))
}
