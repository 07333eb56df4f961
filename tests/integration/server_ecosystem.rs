//! What a deployment expects of a service: every flag as an environment variable, CORS
//! for configured origins only, JSON logs with a request id per request.

use std::time::{Duration, Instant};

use crate::support::server::*;
use serde_json::Value;

#[test]
fn serve_takes_its_settings_from_the_environment() {
    let server = ServeProcess::start_from_env("ecosystem_env", &[("LATTICERAY_MAX_JSON_KIB", "1")]);
    let r = get(server.addr, "/healthz");
    assert_eq!(r.status, 200);
    // The data directory named by LATTICERAY_DATA is the one in use.
    assert!(
        server.dir.join("latticeray.sqlite3").exists(),
        "{:?}",
        server.dir
    );
    // LATTICERAY_MAX_JSON_KIB=1: a 2 KiB scene is too large.
    let big = serde_json::json!({"padding": "x".repeat(2048)});
    let r = post_json(server.addr, "/v1/jobs", &big);
    assert_eq!(r.status, 413, "{}", String::from_utf8_lossy(&r.body));
}

#[test]
fn cors_answers_only_the_configured_origins() {
    let preflight = |addr, origin: &str| {
        request(
            addr,
            "OPTIONS",
            "/v1/jobs",
            &[
                ("Origin", origin),
                ("Access-Control-Request-Method", "POST"),
                (
                    "Access-Control-Request-Headers",
                    "authorization, content-type",
                ),
            ],
            b"",
        )
    };
    let open = TestServer::start("ecosystem_cors", |c| {
        c.cors_origins = vec!["http://viewer.test".into()];
    });
    let r = preflight(open.addr, "http://viewer.test");
    assert_eq!(r.status, 200);
    assert_eq!(
        r.header("access-control-allow-origin"),
        Some("http://viewer.test")
    );
    let methods = r
        .header("access-control-allow-methods")
        .unwrap_or_default()
        .to_string();
    assert!(
        methods.contains("POST") && methods.contains("DELETE"),
        "{methods}"
    );
    let r = request(
        open.addr,
        "GET",
        "/healthz",
        &[("Origin", "http://other.test")],
        b"",
    );
    assert_eq!(r.header("access-control-allow-origin"), None);

    let closed = TestServer::start("ecosystem_nocors", |_| {});
    let r = request(
        closed.addr,
        "GET",
        "/healthz",
        &[("Origin", "http://viewer.test")],
        b"",
    );
    assert_eq!(r.status, 200);
    assert_eq!(r.header("access-control-allow-origin"), None);
}

#[test]
fn json_logs_carry_the_request_id_the_response_names() {
    let server = ServeProcess::start("ecosystem_json", None, &["--log-format", "json"]);
    let r = get(server.addr, "/healthz");
    let id = r.header("x-request-id").expect("a request id").to_string();
    assert!(id.starts_with("req-"), "{id}");
    let mine = request(
        server.addr,
        "GET",
        "/readyz",
        &[("X-Request-Id", "client-42")],
        b"",
    );
    assert_eq!(mine.header("x-request-id"), Some("client-42"));
    let deadline = Instant::now() + Duration::from_secs(10);
    let seen = |want: &str| {
        server
            .log()
            .iter()
            .any(|line| serde_json::from_str::<Value>(line).is_ok_and(|v| v["span"]["id"] == want))
    };
    while !(seen(&id) && seen("client-42")) {
        assert!(
            Instant::now() < deadline,
            "no JSON line with span.id {id}: {:?}",
            server.log()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // Every line is one JSON object.
    for line in server.log() {
        assert!(
            serde_json::from_str::<Value>(&line).is_ok(),
            "not JSON: {line}"
        );
    }
}
