//! Every error the service sends is `{"error": {"code", "message"}}`: the last layer of
//! the router turns any error response that is not JSON (a rejection of axum's own) into
//! one, and `raw_response` gives the same body as whole HTTP/1.1 bytes for the answers
//! the connection layer writes itself (a malformed or slow request).

use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use http_body_util::BodyExt;

use super::error::ApiError;

/// Bytes of a non-JSON error body kept as its message.
const MESSAGE_BYTES: usize = 512;

/// The stable code of an HTTP error status.
pub fn code_for(status: StatusCode) -> &'static str {
    match status.as_u16() {
        400 => "bad_request",
        401 => "unauthorized",
        404 => "not_found",
        405 => "method_not_allowed",
        408 => "request_timeout",
        411 => "length_required",
        413 => "body_too_large",
        414 => "uri_too_long",
        415 => "unsupported_media_type",
        431 => "headers_too_large",
        503 => "unavailable",
        s if s >= 500 => "internal",
        _ => "bad_request",
    }
}

fn is_json(response: &Response) -> bool {
    response
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("application/json"))
}

/// Middleware (`map_response`): an error response without a JSON body gets one, its text
/// (if any) as the message.
pub async fn ensure_json(response: Response) -> Response {
    let status = response.status();
    if !(status.is_client_error() || status.is_server_error()) || is_json(&response) {
        return response;
    }
    let (parts, body) = response.into_parts();
    let text = match body.collect().await {
        Ok(bytes) => {
            let bytes = bytes.to_bytes();
            String::from_utf8_lossy(&bytes[..bytes.len().min(MESSAGE_BYTES)])
                .trim()
                .to_string()
        }
        Err(_) => String::new(),
    };
    let message = if text.is_empty() {
        status
            .canonical_reason()
            .unwrap_or("the request failed")
            .to_string()
    } else {
        text
    };
    let mut json = ApiError::new(status, code_for(status), message).into_response();
    for (name, value) in parts.headers.iter() {
        if name != header::CONTENT_TYPE && name != header::CONTENT_LENGTH {
            json.headers_mut().insert(name.clone(), value.clone());
        }
    }
    json
}

/// A whole HTTP/1.1 error response that closes the connection, for the connection layer.
pub fn raw_response(status: StatusCode, message: &str) -> Vec<u8> {
    let body =
        serde_json::json!({"error": {"code": code_for(status), "message": message}}).to_string();
    let mut out = format!(
        "HTTP/1.1 {} {}\r\ncontent-type: application/json\r\ncontent-length: {}\r\n\
         connection: close\r\n\r\n",
        status.as_u16(),
        status.canonical_reason().unwrap_or(""),
        body.len()
    )
    .into_bytes();
    out.extend_from_slice(body.as_bytes());
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::body::Body;

    #[tokio::test(flavor = "current_thread")]
    async fn a_plain_text_error_becomes_json_with_its_text() {
        let plain = (StatusCode::PAYLOAD_TOO_LARGE, "length limit exceeded").into_response();
        let json = ensure_json(plain).await;
        assert_eq!(json.status(), StatusCode::PAYLOAD_TOO_LARGE);
        let bytes = json.into_body().collect().await.unwrap().to_bytes();
        let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(v["error"]["code"], "body_too_large");
        assert_eq!(v["error"]["message"], "length limit exceeded");
        let empty = ensure_json(Response::new(Body::empty())).await;
        assert_eq!(empty.status(), StatusCode::OK);
    }

    #[test]
    fn raw_responses_are_json_and_close() {
        let bytes = raw_response(StatusCode::REQUEST_TIMEOUT, "too slow");
        let text = String::from_utf8(bytes).unwrap();
        assert!(
            text.starts_with("HTTP/1.1 408 Request Timeout\r\n"),
            "{text}"
        );
        assert!(text.contains("connection: close"), "{text}");
        let body = text.split("\r\n\r\n").nth(1).unwrap();
        let v: serde_json::Value = serde_json::from_str(body).unwrap();
        assert_eq!(v["error"]["code"], "request_timeout");
    }
}
