//! A connection's bytes as hyper reads and writes them, watched: the first byte of a
//! request head starts its header clock, the head is kept (its first 16 KiB) to say what
//! was wrong with it, and hyper's own bodiless answers to a malformed head (400, 414,
//! 431) are replaced by JSON errors on the way out.

use std::io;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};

use axum::http::StatusCode;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};

use super::connections::{ConnState, Phase};
use super::json_errors::raw_response;

/// Bytes of a request head kept to explain why it was refused.
const HEAD_KEPT: usize = 16 * 1024;
/// hyper's limits on a request head, as the messages state them.
const MAX_URI_BYTES: usize = 65534;
const MAX_HEAD_KIB: usize = 408;
const MAX_HEADERS: usize = 100;

pub struct Watched<T> {
    inner: T,
    state: Arc<ConnState>,
    head: Vec<u8>,
    /// A replacement answer still to be written, and how much of it is.
    pending: Vec<u8>,
    written: usize,
}

impl<T> Watched<T> {
    pub fn new(inner: T, state: Arc<ConnState>) -> Watched<T> {
        Watched {
            inner,
            state,
            head: Vec::new(),
            pending: Vec::new(),
            written: 0,
        }
    }
}

impl<T: AsyncWrite + Unpin> Watched<T> {
    /// Writes what is left of a replacement answer.
    fn drain(&mut self, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        while self.written < self.pending.len() {
            let n = std::task::ready!(
                Pin::new(&mut self.inner).poll_write(cx, &self.pending[self.written..])
            )?;
            if n == 0 {
                return Poll::Ready(Err(io::ErrorKind::WriteZero.into()));
            }
            self.written += n;
        }
        Poll::Ready(Ok(()))
    }
}

impl<T: AsyncRead + Unpin> AsyncRead for Watched<T> {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let before = buf.filled().len();
        let this = &mut *self;
        let result = Pin::new(&mut this.inner).poll_read(cx, buf);
        let read = &buf.filled()[before..];
        if !read.is_empty() {
            match this.state.phase() {
                Phase::Idle => {
                    this.state.enter(Phase::Head);
                    this.head.clear();
                    keep(&mut this.head, read);
                }
                Phase::Head => keep(&mut this.head, read),
                Phase::Busy => {}
            }
        }
        result
    }
}

fn keep(head: &mut Vec<u8>, bytes: &[u8]) {
    let room = HEAD_KEPT.saturating_sub(head.len());
    head.extend_from_slice(&bytes[..bytes.len().min(room)]);
}

impl<T: AsyncWrite + Unpin> AsyncWrite for Watched<T> {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let this = &mut *self;
        std::task::ready!(this.drain(cx))?;
        this.state.touch();
        if let Some((status, head_len)) = bodiless_error(buf) {
            this.pending = raw_response(status, &explain(status, &this.head));
            this.written = 0;
            // The bytes hyper meant are taken as written; the JSON answer goes instead.
            if let Poll::Ready(Err(e)) = this.drain(cx) {
                return Poll::Ready(Err(e));
            }
            return Poll::Ready(Ok(head_len));
        }
        Pin::new(&mut this.inner).poll_write(cx, buf)
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        std::task::ready!(self.drain(cx))?;
        Pin::new(&mut self.inner).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        std::task::ready!(self.drain(cx))?;
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }

    // One buffer per write, so a whole response head is seen at once.
    fn is_write_vectored(&self) -> bool {
        false
    }
}

/// An answer hyper wrote itself to a malformed head: 400, 414 or 431 without a
/// Content-Type (every answer of the service's own has one); its status and the length
/// of its head.
fn bodiless_error(buf: &[u8]) -> Option<(StatusCode, usize)> {
    let status = match buf.get(..13)? {
        b"HTTP/1.1 400 " | b"HTTP/1.0 400 " => StatusCode::BAD_REQUEST,
        b"HTTP/1.1 414 " | b"HTTP/1.0 414 " => StatusCode::URI_TOO_LONG,
        b"HTTP/1.1 431 " | b"HTTP/1.0 431 " => StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
        _ => return None,
    };
    let end = buf.windows(4).position(|w| w == b"\r\n\r\n")? + 4;
    let head = String::from_utf8_lossy(&buf[..end]).to_ascii_lowercase();
    (!head.contains("\r\ncontent-type:")).then_some((status, end))
}

/// What was wrong with a refused request head.
fn explain(status: StatusCode, head: &[u8]) -> String {
    match status {
        StatusCode::URI_TOO_LONG => {
            format!("the request target (path and query) is longer than {MAX_URI_BYTES} bytes")
        }
        StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE => format!(
            "the request head is larger than {MAX_HEAD_KIB} KiB or has more than \
             {MAX_HEADERS} header fields"
        ),
        _ => malformed(head),
    }
}

/// The first thing wrong in a head that hyper refused with 400.
fn malformed(head: &[u8]) -> String {
    let mut fields = [httparse::EMPTY_HEADER; MAX_HEADERS];
    let mut request = httparse::Request::new(&mut fields);
    match request.parse(head) {
        Err(httparse::Error::HeaderName | httparse::Error::HeaderValue) => match bad_field(head) {
            Some(name) => format!(
                "header field '{name}' is malformed: expected `Name: value` with a token \
                     name and visible characters in the value"
            ),
            None => "a header field is malformed: expected `Name: value` lines".into(),
        },
        Err(httparse::Error::TooManyHeaders) => {
            format!("the request has more than {MAX_HEADERS} header fields")
        }
        Err(e) => format!(
            "the request line is malformed ({e}): expected `METHOD /path HTTP/1.1` followed \
             by CRLF"
        ),
        Ok(_) => framing(request.headers).unwrap_or_else(|| {
            "the request head is not valid HTTP/1.1: expected a request line and header \
             fields, each ending in CRLF"
                .into()
        }),
    }
}

/// The name of the first header line that is not `token: value`, shortened.
fn bad_field(head: &[u8]) -> Option<String> {
    let text = String::from_utf8_lossy(head);
    let is_token = |s: &str| {
        !s.is_empty()
            && s.bytes()
                .all(|b| b.is_ascii_alphanumeric() || b"!#$%&'*+-.^_`|~".contains(&b))
    };
    text.split("\r\n")
        .skip(1)
        .take_while(|line| !line.is_empty())
        .find_map(|line| {
            let (name, value) = line.split_once(':').unwrap_or((line, ""));
            let bad_value = value.bytes().any(|b| b.is_ascii_control() && b != b'\t');
            (!is_token(name) || bad_value).then(|| name.chars().take(40).collect())
        })
}

/// A head that parses but frames its body wrongly: Content-Length and Transfer-Encoding.
fn framing(fields: &[httparse::Header<'_>]) -> Option<String> {
    let values = |name: &str| -> Vec<String> {
        fields
            .iter()
            .filter(|h| h.name.eq_ignore_ascii_case(name))
            .map(|h| {
                String::from_utf8_lossy(h.value)
                    .trim()
                    .chars()
                    .take(40)
                    .collect()
            })
            .collect()
    };
    let lengths = values("content-length");
    if let Some(bad) = lengths
        .iter()
        .find(|v| v.is_empty() || !v.bytes().all(|b| b.is_ascii_digit()))
    {
        return Some(format!(
            "header Content-Length is '{bad}': expected a number of bytes"
        ));
    }
    if lengths.iter().any(|v| *v != lengths[0]) {
        return Some(format!(
            "header Content-Length is given {} times with different values ({}): expected \
             one",
            lengths.len(),
            lengths.join(", ")
        ));
    }
    let encodings = values("transfer-encoding");
    if let Some(last) = encodings.last() {
        if !last.to_ascii_lowercase().ends_with("chunked") {
            return Some(format!(
                "header Transfer-Encoding is '{last}': a request body's last coding must be \
                 chunked"
            ));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hyper_answers_are_told_from_the_services() {
        let hyper = b"HTTP/1.1 400 Bad Request\r\ncontent-length: 0\r\ndate: x\r\n\r\n";
        assert_eq!(
            bodiless_error(hyper),
            Some((StatusCode::BAD_REQUEST, hyper.len()))
        );
        let own = b"HTTP/1.1 400 Bad Request\r\ncontent-type: application/json\r\n\r\n{}";
        assert_eq!(bodiless_error(own), None);
        assert_eq!(bodiless_error(b"HTTP/1.1 200 OK\r\n\r\n"), None);
    }

    #[test]
    fn malformed_heads_are_explained_by_field() {
        let twice = b"POST / HTTP/1.1\r\nContent-Length: 3\r\nContent-Length: 4\r\n\r\n";
        let m = malformed(twice);
        assert!(m.contains("Content-Length") && m.contains("3, 4"), "{m}");
        let m = malformed(b"POST / HTTP/1.1\r\nContent-Length: 3x\r\n\r\n");
        assert!(m.contains("'3x'"), "{m}");
        let m = malformed(b"GET / HTTP/1.1\r\nBad Name: 1\r\n\r\n");
        assert!(m.contains("'Bad Name'"), "{m}");
        let m = malformed(b"GARBAGE\r\n\r\n");
        assert!(m.contains("request line"), "{m}");
    }
}
