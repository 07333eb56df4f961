//! Errors as the API answers them: `{"error": {"code", "message"}}` with a 4xx status for
//! bad input and 5xx only for the service's own failures (disk, database).

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Serialize;
use thiserror::Error;
use utoipa::ToSchema;

use crate::volume::VolumeError;

/// `{"error": {"code": "…", "message": "…"}}`.
#[derive(Debug, Serialize, ToSchema)]
pub struct ErrorBody {
    pub error: ErrorDetail,
}

#[derive(Debug, Serialize, ToSchema)]
pub struct ErrorDetail {
    /// Stable, machine-readable: e.g. `not_found`, `invalid_scene`, `body_too_large`.
    pub code: String,
    /// What was wrong and what was expected.
    pub message: String,
}

/// A failed request.
#[derive(Debug, Clone, Error)]
#[error("{code}: {message}")]
pub struct ApiError {
    pub status: StatusCode,
    pub code: &'static str,
    pub message: String,
    /// Seconds, for 429/503.
    pub retry_after: Option<u64>,
}

impl ApiError {
    pub fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        ApiError {
            status,
            code,
            message: message.into(),
            retry_after: None,
        }
    }

    pub fn bad_request(code: &'static str, message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, code, message)
    }

    pub fn not_found(what: &str, id: &str) -> Self {
        Self::new(
            StatusCode::NOT_FOUND,
            "not_found",
            format!("no {what} with id '{}'", super::ids::shown(id)),
        )
    }

    pub fn internal(message: impl Into<String>) -> Self {
        Self::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", message)
    }

    /// A volume that could not be read: the input's fault unless the disk failed.
    pub fn from_volume(e: VolumeError) -> Self {
        match e {
            VolumeError::Io { .. } => Self::internal(e.to_string()),
            VolumeError::DecodedTooLarge { .. } => Self::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "decoded_too_large",
                e.to_string(),
            ),
            _ => Self::bad_request("invalid_volume", e.to_string()),
        }
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        match e {
            // An outage passes: the client may retry.
            StoreError::Unreachable(_) => {
                let mut api = Self::new(
                    StatusCode::SERVICE_UNAVAILABLE,
                    "database_unavailable",
                    e.to_string(),
                );
                api.retry_after = Some(1);
                api
            }
            _ => Self::internal(e.to_string()),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        // An overload (503) is expected and logged once by whoever refused the request.
        if self.status.is_server_error() && self.status != StatusCode::SERVICE_UNAVAILABLE {
            tracing::error!(code = self.code, message = %self.message, "request failed");
        }
        let body = ErrorBody {
            error: ErrorDetail {
                code: self.code.to_string(),
                message: self.message,
            },
        };
        let mut response = (self.status, Json(body)).into_response();
        if let Some(s) = self.retry_after {
            if let Ok(v) = HeaderValue::from_str(&s.to_string()) {
                response.headers_mut().insert(header::RETRY_AFTER, v);
            }
        }
        response
    }
}

/// The store failed (database or files): never the client's fault.
#[derive(Debug, Error)]
pub enum StoreError {
    #[error("database: {0}")]
    Database(#[from] rusqlite::Error),
    /// The shared database (PostgreSQL) refused a query.
    #[error("shared database: {0}")]
    Shared(String),
    /// The shared database cannot be reached now (down, or no connection free in time).
    #[error("the shared database cannot be reached: {0}")]
    Unreachable(String),
    /// `what` names the blob or directory, never a path of the server's file system.
    #[error("{what}: {source}")]
    Io {
        what: String,
        source: std::io::Error,
    },
    #[error("stored record {id} is corrupt: {problem}")]
    Corrupt { id: String, problem: String },
}

/// Why the service could not start or stopped.
#[derive(Debug, Error)]
pub enum ServerError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        addr: String,
        source: std::io::Error,
    },
    #[error("cannot start the runtime or the workers: {0}")]
    Runtime(String),
    #[error("the HTTP server failed: {0}")]
    Http(std::io::Error),
}
