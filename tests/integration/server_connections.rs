//! Connections from slow, idle, malformed and very many clients, all on 127.0.0.1: every
//! answer the HTTP layer gives is JSON, slow clients get 408 or are closed, and /healthz
//! answers while 1100 idle connections are held under `ulimit -n 1024`.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use crate::support::server::*;

/// Reads until the server closes the connection, or `within` passes; how long it took.
fn read_until_closed(stream: &mut TcpStream, within: Duration) -> (Vec<u8>, Duration) {
    let start = Instant::now();
    stream.set_read_timeout(Some(within)).expect("timeout");
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        match stream.read(&mut buf) {
            Ok(0) | Err(_) => return (got, start.elapsed()),
            Ok(n) => got.extend_from_slice(&buf[..n]),
        }
    }
}

fn connect(addr: SocketAddr) -> TcpStream {
    TcpStream::connect_timeout(&addr, Duration::from_secs(5)).expect("connect")
}

#[test]
fn server_slow_clients_get_408_json_or_are_closed() {
    let server = TestServer::start("slow-clients", |c| {
        c.connections.header_timeout = Duration::from_secs(1);
        c.connections.idle_timeout = Duration::from_secs(1);
        c.body_pace.gap = Duration::from_secs(1);
    });
    let addr = server.addr;
    let within = Duration::from_secs(6);

    // Slowloris: half a head, then nothing.
    let mut s = connect(addr);
    s.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
        .expect("write");
    let (got, took) = read_until_closed(&mut s, within);
    let r = parse_response(&got);
    assert_eq!(r.status, 408, "{}", String::from_utf8_lossy(&got));
    assert_eq!(r.error_code(), "request_timeout");
    assert!(took < Duration::from_secs(3), "{took:?}");

    // Connected and silent: closed.
    let mut s = connect(addr);
    let (got, took) = read_until_closed(&mut s, within);
    assert!(got.is_empty(), "{}", String::from_utf8_lossy(&got));
    assert!(took < Duration::from_secs(3), "{took:?}");

    // Kept alive after a request, then silent: closed.
    let mut s = connect(addr);
    s.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
        .expect("write");
    let (got, took) = read_until_closed(&mut s, within);
    assert!(
        got.starts_with(b"HTTP/1.1 200"),
        "{}",
        String::from_utf8_lossy(&got)
    );
    assert!(took < Duration::from_secs(3), "{took:?}");

    // A body that stops: 408 JSON.
    let mut s = connect(addr);
    s.write_all(b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Length: 1000\r\n\r\n{")
        .expect("write");
    let (got, took) = read_until_closed(&mut s, within);
    let r = parse_response(&got);
    assert_eq!(r.status, 408, "{}", String::from_utf8_lossy(&got));
    assert_eq!(r.error_code(), "request_timeout");
    assert!(took < Duration::from_secs(3), "{took:?}");
}

#[test]
fn server_framing_errors_are_json_and_name_the_field() {
    let server = TestServer::start("framing", |_| {});
    let addr = server.addr;
    let exchange = |bytes: &[u8]| {
        let mut s = connect(addr);
        let _ = s.write_all(bytes);
        let (got, _) = read_until_closed(&mut s, Duration::from_secs(10));
        parse_response(&got)
    };
    let long_uri = format!("GET /{} HTTP/1.1\r\nHost: x\r\n\r\n", "a".repeat(70_000));
    let many: String = (0..120).map(|i| format!("X-H{i}: {i}\r\n")).collect();
    let many = format!("GET /healthz HTTP/1.1\r\n{many}\r\n");
    let big = format!(
        "GET /healthz HTTP/1.1\r\nX-Big: {}\r\n\r\n",
        "b".repeat(1 << 20)
    );
    let cases: [(&[u8], u16, &str, &str); 7] = [
        (
            b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Length: 3\r\nContent-Length: 4\r\n\r\nabc",
            400,
            "bad_request",
            "Content-Length",
        ),
        (
            b"POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Length: 3x\r\n\r\nabc",
            400,
            "bad_request",
            "Content-Length",
        ),
        (b"GARBAGE\r\n\r\n", 400, "bad_request", "request line"),
        (
            b"GET /healthz HTTP/1.1\r\nBad Name: 1\r\n\r\n",
            400,
            "bad_request",
            "Bad Name",
        ),
        (long_uri.as_bytes(), 414, "uri_too_long", "request target"),
        (many.as_bytes(), 431, "headers_too_large", "header fields"),
        (big.as_bytes(), 431, "headers_too_large", "KiB"),
    ];
    for (bytes, status, code, says) in cases {
        let shown = String::from_utf8_lossy(&bytes[..bytes.len().min(60)]).to_string();
        let r = exchange(bytes);
        assert_eq!(
            r.status,
            status,
            "{shown}: {}",
            String::from_utf8_lossy(&r.body)
        );
        assert_eq!(r.error_code(), code, "{shown}");
        assert!(r.message().contains(says), "{shown}: {}", r.message());
    }
}

#[test]
fn server_healthz_answers_with_1100_idle_connections_under_ulimit_1024() {
    let server = ServeProcess::start("idle-1100", Some(1024), &[]);
    let addr = server.addr;
    let mut held = Vec::new();
    for n in 0..1100 {
        let Ok(mut s) = TcpStream::connect_timeout(&addr, Duration::from_secs(5)) else {
            continue;
        };
        // Every other one is a slowloris: half a request head.
        if n % 2 == 0 {
            let _ = s.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n");
        }
        held.push(s);
    }
    assert!(held.len() >= 1000, "only {} connections opened", held.len());
    let mut times = Vec::new();
    for _ in 0..20 {
        let t = Instant::now();
        let r = get(addr, "/healthz");
        times.push(t.elapsed());
        assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    }
    times.sort();
    println!(
        "/healthz with {} connections held: median {} ms, max {} ms",
        held.len(),
        times[times.len() / 2].as_millis(),
        times[times.len() - 1].as_millis()
    );
    assert!(times[times.len() - 1] < Duration::from_secs(1), "{times:?}");
    let log = server.log();
    let fd_errors = log
        .iter()
        .filter(|l| l.contains("Too many open files"))
        .count();
    assert_eq!(fd_errors, 0, "{:#?}", &log[log.len().saturating_sub(5)..]);
    drop(held);
}
