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
        "/healthz",
        "/metrics",
    ] {
        assert!(doc["paths"][path].is_object(), "{path} is not documented");
    }
}
