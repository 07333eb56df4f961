//! api/openapi.json is the document the code generates. To regenerate it:
//! `cargo run -- openapi > api/openapi.json`, or run this test with
//! LATTICERAY_WRITE_OPENAPI=1.

#[test]
fn committed_openapi_matches_the_code() {
    let generated = latticeray::server::openapi_json();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("api/openapi.json");
    if std::env::var_os("LATTICERAY_WRITE_OPENAPI").is_some() {
        std::fs::write(&path, &generated).expect("write api/openapi.json");
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "api/openapi.json differs from what the code generates; regenerate it with \
         `cargo run -- openapi > api/openapi.json` (or LATTICERAY_WRITE_OPENAPI=1 cargo test \
         --test integration server_openapi)"
    );
    let doc: serde_json::Value = serde_json::from_str(&generated).expect("JSON");
    assert!(doc["openapi"]
        .as_str()
        .is_some_and(|v| v.starts_with("3.1")));
    for path in [
        "/v1/volumes",
        "/v1/volumes/synthetic",
        "/v1/volumes/{id}",
        "/v1/jobs",
        "/v1/jobs/{id}",
        "/v1/jobs/{id}/image.png",
        "/v1/jobs/{id}/depth.npy",
        "/v1/jobs/{id}/normal.npy",
        "/v1/jobs/{id}/stats",
        "/v1/jobs/{id}/animation.png",
        "/v1/jobs/{id}/frames/{k}/image.png",
        "/v1/jobs/{id}/frames/{k}/depth.npy",
        "/v1/jobs/{id}/frames/{k}/normal.npy",
        "/healthz",
        "/readyz",
        "/openapi.json",
        "/metrics",
    ] {
        assert!(doc["paths"][path].is_object(), "{path} is not documented");
    }
}

/// Every operation of the document the server serves, sent with the document's own
/// examples (query, headers, body), answers with a status the document lists for it;
/// protected operations say so, and the Idempotency-Key's limits are the server's.
#[test]
fn server_openapi_examples_run_against_the_live_server() {
    use crate::support::server::*;
    use serde_json::Value;

    let server = TestServer::start("openapi-examples", |_| {});
    let addr = server.addr;
    let served = get(addr, "/openapi.json");
    assert_eq!(served.status, 200);
    assert_eq!(
        String::from_utf8_lossy(&served.body),
        latticeray::server::openapi_json()
    );
    let doc = served.json();
    let key = doc["paths"]["/v1/jobs"]["post"]["parameters"]
        .as_array()
        .and_then(|ps| ps.iter().find(|p| p["name"] == "Idempotency-Key"))
        .expect("Idempotency-Key")
        .clone();
    assert_eq!(key["schema"]["maxLength"], 200, "{key}");
    assert_eq!(key["schema"]["pattern"], "^[!-~]{1,200}$", "{key}");
    let kinds = &doc["components"]["schemas"]["Synthetic"]["oneOf"];
    assert_eq!(kinds.as_array().map(Vec::len), Some(4), "{kinds}");

    let mut operations: Vec<(String, String, Value)> = Vec::new();
    for (path, item) in doc["paths"].as_object().expect("paths") {
        for (method, op) in item.as_object().expect("path item") {
            operations.push((path.clone(), method.to_uppercase(), op.clone()));
        }
    }
    // Creations first, so that the ids of later paths exist; deletions last.
    let rank = |m: &str| match m {
        "POST" => 0,
        "DELETE" => 2,
        _ => 1,
    };
    operations.sort_by_key(|(path, method, _)| (rank(method), path.matches('/').count()));
    let mut volume_id = String::new();
    let mut job_id = String::new();
    for (path, method, op) in &operations {
        let public = ["/healthz", "/readyz", "/openapi.json", "/"].contains(&path.as_str());
        let secured = op["security"][0]["bearer"].is_array();
        assert_eq!(
            secured, !public,
            "{method} {path}: security {}",
            op["security"]
        );
        let params = op["parameters"].as_array().cloned().unwrap_or_default();
        let example = |p: &Value| p["example"].as_str().map(str::to_string);
        let query: Vec<String> = params
            .iter()
            .filter(|p| p["in"] == "query")
            .filter_map(|p| Some(format!("{}={}", p["name"].as_str()?, example(p)?)))
            .collect();
        let headers: Vec<(String, String)> = params
            .iter()
            .filter(|p| p["in"] == "header")
            .filter_map(|p| Some((p["name"].as_str()?.to_string(), example(p)?)))
            .collect();
        let body = op["requestBody"]["content"]
            .as_object()
            .and_then(|c| c.iter().next())
            .map(|(content_type, media)| match &media["example"] {
                Value::Null if content_type == "application/octet-stream" => {
                    // Raw samples: as many bytes as the query's example dims of u8 need.
                    let dims = params
                        .iter()
                        .find(|p| p["name"] == "dims")
                        .and_then(example)
                        .unwrap_or_default();
                    let n: usize = dims
                        .split(',')
                        .filter_map(|d| d.parse::<usize>().ok())
                        .product();
                    vec![0u8; n]
                }
                Value::Null => panic!("{method} {path}: no example body"),
                value => value.to_string().into_bytes(),
            })
            .unwrap_or_default();
        let id = if path.starts_with("/v1/volumes/") {
            &volume_id
        } else {
            &job_id
        };
        let mut target = path.replace("{id}", id);
        for p in params
            .iter()
            .filter(|p| p["in"] == "path" && p["name"] != "id")
        {
            let name = p["name"].as_str().unwrap_or_default();
            let value = p["example"].to_string();
            target = target.replace(&format!("{{{name}}}"), &value);
        }
        if !query.is_empty() {
            target = format!("{target}?{}", query.join("&"));
        }
        if path.starts_with("/v1/jobs/{id}") && !job_id.is_empty() {
            wait_finished(addr, &job_id);
        }
        let header_refs: Vec<(&str, &str)> = headers
            .iter()
            .map(|(k, v)| (k.as_str(), v.as_str()))
            .collect();
        let r = request(addr, method, &target, &header_refs, &body);
        let documented = op["responses"]
            .as_object()
            .expect("responses")
            .contains_key(&r.status.to_string());
        assert!(
            documented,
            "{method} {target}: {} is not documented: {}",
            r.status,
            String::from_utf8_lossy(&r.body)
        );
        if r.status >= 400 {
            assert!(!r.error_code().is_empty(), "{method} {target}");
        }
        // A finished job cannot be cancelled (409); every other example succeeds.
        if !(method == "DELETE" && path == "/v1/jobs/{id}") {
            assert!(
                r.status < 400,
                "{method} {target}: {}",
                String::from_utf8_lossy(&r.body)
            );
        }
        if method == "POST" && path == "/v1/volumes" {
            volume_id = r.json()["id"].as_str().unwrap_or_default().to_string();
        }
        if method == "POST" && path == "/v1/jobs" {
            job_id = r.json()["id"].as_str().unwrap_or_default().to_string();
        }
    }
    assert!(operations.len() >= 20, "{} operations", operations.len());
}
