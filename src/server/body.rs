//! Request bodies read within the configured limit: JSON bodies into memory, uploads
//! spooled to a temporary file in DIR (hashed on the way), never held whole in memory.

use std::path::{Path, PathBuf};

use axum::body::Body;
use axum::http::{header, HeaderMap, StatusCode};
use http_body_util::BodyExt;
use sha2::{Digest, Sha256};
use tokio::io::AsyncWriteExt;

use super::error::ApiError;
use super::ids;

fn too_large(limit: u64) -> ApiError {
    ApiError::new(
        StatusCode::PAYLOAD_TOO_LARGE,
        "body_too_large",
        format!("the request body is larger than the limit of {limit} bytes"),
    )
}

/// The Content-Length header, when there is a valid one.
pub fn content_length(headers: &HeaderMap) -> Option<u64> {
    headers
        .get(header::CONTENT_LENGTH)?
        .to_str()
        .ok()?
        .parse()
        .ok()
}

/// Refuses a body announced larger than `limit` before reading it.
pub fn check_announced(headers: &HeaderMap, limit: u64) -> Result<(), ApiError> {
    match content_length(headers) {
        Some(n) if n > limit => Err(too_large(limit)),
        _ => Ok(()),
    }
}

fn read_error(e: impl std::fmt::Display) -> ApiError {
    ApiError::bad_request(
        "body_unreadable",
        format!("cannot read the request body: {e}"),
    )
}

/// A small body (JSON) as text.
pub async fn read_text(headers: &HeaderMap, body: Body, limit: u64) -> Result<String, ApiError> {
    check_announced(headers, limit)?;
    let mut body = body;
    let mut bytes = Vec::new();
    while let Some(frame) = body.frame().await {
        let frame = frame.map_err(read_error)?;
        if let Ok(data) = frame.into_data() {
            if (bytes.len() + data.len()) as u64 > limit {
                return Err(too_large(limit));
            }
            bytes.extend_from_slice(&data);
        }
    }
    String::from_utf8(bytes)
        .map_err(|e| ApiError::bad_request("invalid_json", format!("the body is not UTF-8: {e}")))
}

/// A spooled upload; the file is removed when this is dropped.
pub struct Spooled {
    pub path: PathBuf,
    pub bytes: u64,
    pub digest: Sha256,
}

impl Drop for Spooled {
    fn drop(&mut self) {
        // Best effort: a leftover temporary is only disk space, cleared at start-up.
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Streams the body to a new file in `dir`, hashing `prefix` then the bytes.
pub async fn spool(
    headers: &HeaderMap,
    body: Body,
    dir: &Path,
    limit: u64,
    prefix: &[u8],
) -> Result<Spooled, ApiError> {
    check_announced(headers, limit)?;
    let path = dir.join(format!("{}.upload", ids::new_job_id()));
    let file = tokio::fs::File::create(&path)
        .await
        .map_err(|e| ApiError::internal(format!("cannot create the upload's spool file: {e}")))?;
    let mut spooled = Spooled {
        path,
        bytes: 0,
        digest: Sha256::new(),
    };
    spooled.digest.update(prefix);
    let mut out = tokio::io::BufWriter::with_capacity(1 << 20, file);
    let mut body = body;
    while let Some(frame) = body.frame().await {
        let frame = frame.map_err(read_error)?;
        if let Ok(data) = frame.into_data() {
            spooled.bytes += data.len() as u64;
            if spooled.bytes > limit {
                return Err(too_large(limit));
            }
            spooled.digest.update(&data);
            out.write_all(&data)
                .await
                .map_err(|e| ApiError::internal(format!("cannot spool the upload: {e}")))?;
        }
    }
    out.flush()
        .await
        .map_err(|e| ApiError::internal(format!("cannot spool the upload: {e}")))?;
    Ok(spooled)
}
