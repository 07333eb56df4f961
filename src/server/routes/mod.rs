//! The HTTP API (CONTRACT.md "HTTP"): routes, bearer-token check, JSON errors for
//! unknown routes and methods, one tracing span per request (with its request id), CORS
//! for the configured origins.

mod frames;
mod jobs;
mod page;
mod system;
mod volumes;

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use axum::extract::{FromRequestParts, Path, Request, State};
use axum::http::request::Parts;
use axum::http::{header, HeaderName, HeaderValue, Method, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::Router;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::request_id::{
    MakeRequestId, PropagateRequestIdLayer, RequestId, SetRequestIdLayer,
};
use tower_http::trace::{DefaultOnResponse, TraceLayer};
use tracing::Level;

use super::error::ApiError;
use super::state::AppState;

pub use frames::__path_frame_depth;
pub use frames::__path_frame_image;
pub use frames::__path_frame_normal;
pub use frames::__path_job_animation;
pub use jobs::__path_cancel_job;
pub use jobs::__path_get_job;
pub use jobs::__path_job_depth;
pub use jobs::__path_job_image;
pub use jobs::__path_job_normal;
pub use jobs::__path_job_stats;
pub use jobs::__path_list_jobs;
pub use jobs::__path_submit_job;
pub use page::__path_page_index;
pub use system::__path_healthz;
pub use system::__path_metrics;
pub use system::__path_openapi_document;
pub use system::__path_readyz;
pub use volumes::__path_create_synthetic;
pub use volumes::__path_delete_volume;
pub use volumes::__path_get_volume;
pub use volumes::__path_list_volumes;
pub use volumes::__path_upload_volume;

pub fn router(state: Arc<AppState>) -> Router {
    let api = Router::new()
        .route(
            "/v1/volumes",
            post(volumes::upload_volume).get(volumes::list_volumes),
        )
        .route("/v1/volumes/synthetic", post(volumes::create_synthetic))
        .route(
            "/v1/volumes/{id}",
            get(volumes::get_volume).delete(volumes::delete_volume),
        )
        .route("/v1/jobs", post(jobs::submit_job).get(jobs::list_jobs))
        .route("/v1/jobs/{id}", get(jobs::get_job).delete(jobs::cancel_job))
        .route("/v1/jobs/{id}/image.png", get(jobs::job_image))
        .route("/v1/jobs/{id}/depth.npy", get(jobs::job_depth))
        .route("/v1/jobs/{id}/normal.npy", get(jobs::job_normal))
        .route("/v1/jobs/{id}/stats", get(jobs::job_stats))
        .route("/v1/jobs/{id}/animation.png", get(frames::job_animation))
        .route(
            "/v1/jobs/{id}/frames/{k}/image.png",
            get(frames::frame_image),
        )
        .route(
            "/v1/jobs/{id}/frames/{k}/depth.npy",
            get(frames::frame_depth),
        )
        .route(
            "/v1/jobs/{id}/frames/{k}/normal.npy",
            get(frames::frame_normal),
        )
        .route("/metrics", get(system::metrics))
        .route_layer(middleware::from_fn_with_state(state.clone(), require_token));
    Router::new()
        .route("/healthz", get(system::healthz))
        .route("/readyz", get(system::readyz))
        .route("/openapi.json", get(system::openapi_document))
        .route("/", get(page::page_index))
        .route("/page.js", get(page::page_script))
        .route("/page.css", get(page::page_style))
        .merge(api)
        .fallback(unknown_route)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(middleware::map_response(super::json_errors::ensure_json))
        .layer(cors(&state.config.cors_origins))
        .layer(
            TraceLayer::new_for_http()
                .make_span_with(request_span)
                .on_response(DefaultOnResponse::new().level(Level::INFO))
                // Errors are logged once where they happen (ApiError), not again here.
                .on_failure(()),
        )
        .layer(PropagateRequestIdLayer::x_request_id())
        .layer(SetRequestIdLayer::x_request_id(SequentialIds::default()))
        .with_state(state)
}

/// Each request's span, named by its request id so every log line of it can be found.
fn request_span(req: &Request) -> tracing::Span {
    let id = req
        .headers()
        .get(REQUEST_ID)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-");
    tracing::info_span!("request", id, method = %req.method(), uri = %req.uri())
}

const REQUEST_ID: &str = "x-request-id";

/// Request ids `req-1`, `req-2`, … for requests that bring none of their own.
#[derive(Clone, Default)]
struct SequentialIds(Arc<AtomicU64>);

impl MakeRequestId for SequentialIds {
    fn make_request_id<B>(&mut self, _: &axum::http::Request<B>) -> Option<RequestId> {
        let n = self.0.fetch_add(1, Ordering::Relaxed) + 1;
        HeaderValue::from_str(&format!("req-{n}"))
            .ok()
            .map(RequestId::new)
    }
}

/// CORS for the configured origins (`*`: any); without any, browsers on other origins
/// get no CORS headers and stay blocked.
fn cors(origins: &[String]) -> CorsLayer {
    if origins.is_empty() {
        return CorsLayer::new();
    }
    let allow = if origins.iter().any(|o| o == "*") {
        AllowOrigin::any()
    } else {
        AllowOrigin::list(
            origins
                .iter()
                .filter_map(|o| HeaderValue::from_str(o.trim()).ok()),
        )
    };
    CorsLayer::new()
        .allow_origin(allow)
        .allow_methods([Method::GET, Method::POST, Method::DELETE])
        .allow_headers([
            header::AUTHORIZATION,
            header::CONTENT_TYPE,
            HeaderName::from_static("idempotency-key"),
        ])
        .expose_headers([header::LOCATION, HeaderName::from_static(REQUEST_ID)])
}

async fn unknown_route(req: Request) -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        "not_found",
        format!(
            "no endpoint {} {}",
            req.method(),
            super::ids::shown(req.uri().path())
        ),
    )
}

async fn method_not_allowed(req: Request) -> ApiError {
    ApiError::new(
        StatusCode::METHOD_NOT_ALLOWED,
        "method_not_allowed",
        format!(
            "{} is not allowed on {}",
            req.method(),
            super::ids::shown(req.uri().path())
        ),
    )
}

/// Equal without an early exit, so the time taken says nothing about the token.
fn same_secret(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// The token of an `Authorization: Bearer <token>` value; the scheme is matched without
/// regard to case (RFC 7235), with one or more spaces after it.
fn bearer_token(value: &str) -> Option<&str> {
    let (scheme, token) = value.split_once(' ')?;
    let token = token.trim_start_matches(' ');
    (scheme.eq_ignore_ascii_case("bearer") && !token.is_empty()).then_some(token)
}

async fn require_token(State(state): State<Arc<AppState>>, req: Request, next: Next) -> Response {
    if let Some(token) = &state.config.token {
        let given = req
            .headers()
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(bearer_token);
        if !given.is_some_and(|g| same_secret(g.as_bytes(), token.as_bytes())) {
            let mut response = ApiError::new(
                StatusCode::UNAUTHORIZED,
                "unauthorized",
                "this endpoint needs the header `Authorization: Bearer <token>` with the \
                 service's token (LATTICERAY_TOKEN)",
            )
            .into_response();
            response
                .headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
            return response;
        }
    }
    next.run(req).await
}

/// The `{id}` of a path; a path that does not decode is a JSON 400 like any bad input.
pub(crate) struct IdPath(pub String);

impl<S: Send + Sync> FromRequestParts<S> for IdPath {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        match Path::<String>::from_request_parts(parts, state).await {
            Ok(Path(id)) => Ok(IdPath(id)),
            Err(e) => Err(ApiError::bad_request("invalid_path", e.body_text())),
        }
    }
}

/// Runs store work off the async threads.
pub(crate) async fn blocking<T: Send + 'static>(
    state: &Arc<AppState>,
    f: impl FnOnce(&AppState) -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    let state = state.clone();
    tokio::task::spawn_blocking(move || f(&state))
        .await
        .map_err(|e| ApiError::internal(format!("a request task failed: {e}")))?
}

/// An id from a path, checked before it reaches the store.
pub(crate) fn checked_id(id: &str, prefix: &str, what: &str) -> Result<(), ApiError> {
    if super::ids::is_valid(id, prefix) {
        Ok(())
    } else {
        Err(ApiError::new(
            StatusCode::NOT_FOUND,
            "not_found",
            format!(
                "no {what} with id '{}': {what} ids are \"{prefix}\" followed by [a-z0-9_], \
                 at most 64 characters",
                super::ids::shown(id)
            ),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::bearer_token;

    #[test]
    fn the_bearer_scheme_is_matched_without_regard_to_case() {
        for value in ["Bearer t0k", "bearer t0k", "BEARER t0k", "bEaReR   t0k"] {
            assert_eq!(bearer_token(value), Some("t0k"), "{value}");
        }
        for value in ["Basic t0k", "Bearer", "Bearer ", "Bearert0k", "t0k"] {
            assert_eq!(bearer_token(value), None, "{value}");
        }
    }
}
