//! Request bodies read within the configured limit: JSON bodies into memory, uploads
//! spooled to a temporary file in DIR (hashed on the way), never held whole in memory.
//! A body must keep coming: a gap longer than `--body-timeout-s`, or an average rate
//! below `--body-min-rate-kib` once that long has passed, is a 408.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use axum::body::Body;
use axum::body::Bytes;
use axum::http::{header, HeaderMap, StatusCode};
use http_body_util::BodyExt;
use hyper::body::Frame;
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

/// How fast a body must arrive.
#[derive(Debug, Clone, Copy)]
pub struct BodyPace {
    /// Longest wait for the next bytes; also the time before the rate counts.
    pub gap: Duration,
    /// Least average bytes per second.
    pub min_rate: u64,
}

fn too_slow(message: String) -> ApiError {
    ApiError::new(StatusCode::REQUEST_TIMEOUT, "request_timeout", message)
}

/// The next frame of `body`, or a 408 when it is late or the body is too slow overall.
async fn next_frame(
    body: &mut Body,
    pace: BodyPace,
    started: Instant,
    received: u64,
) -> Result<Option<Frame<Bytes>>, ApiError> {
    let elapsed = started.elapsed();
    if elapsed > pace.gap {
        let rate = received as f64 / elapsed.as_secs_f64();
        if rate < pace.min_rate as f64 {
            return Err(too_slow(format!(
                "the request body arrives at {rate:.0} bytes/s; expected at least {} bytes/s",
                pace.min_rate
            )));
        }
    }
    match tokio::time::timeout(pace.gap, body.frame()).await {
        Ok(Some(frame)) => Ok(Some(frame.map_err(read_error)?)),
        Ok(None) => Ok(None),
        Err(_) => Err(too_slow(format!(
            "no bytes of the request body for {} s after {received} bytes; expected the \
             rest without a pause that long",
            pace.gap.as_secs_f64()
        ))),
    }
}

fn read_error(e: impl std::fmt::Display) -> ApiError {
    ApiError::bad_request(
        "body_unreadable",
        format!("cannot read the request body: {e}"),
    )
}

/// A small body (JSON) as text.
pub async fn read_text(
    headers: &HeaderMap,
    body: Body,
    limit: u64,
    pace: BodyPace,
) -> Result<String, ApiError> {
    check_announced(headers, limit)?;
    let mut body = body;
    let mut bytes = Vec::new();
    let started = Instant::now();
    while let Some(frame) = next_frame(&mut body, pace, started, bytes.len() as u64).await? {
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
    pace: BodyPace,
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
    let started = Instant::now();
    while let Some(frame) = next_frame(&mut body, pace, started, spooled.bytes).await? {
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
