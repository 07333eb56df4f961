//! The HTTP service over real HTTP on 127.0.0.1, server in-process: the whole flow, the
//! stage cache, cancellation, concurrency and every kind of bad input.

use std::time::Duration;

use crate::support::server::*;
use serde_json::{json, Value};

/// A 24³ u8 volume: 200 inside a ball of radius 8 around the centre, 0 outside.
fn raw_sphere() -> Vec<u8> {
    let mut bytes = Vec::with_capacity(24 * 24 * 24);
    for k in 0..24 {
        for j in 0..24 {
            for i in 0..24 {
                let d2 = [i, j, k]
                    .iter()
                    .map(|&c| (c as f64 - 11.5).powi(2))
                    .sum::<f64>();
                bytes.push(if d2 <= 64.0 { 200 } else { 0 });
            }
        }
    }
    bytes
}

fn upload_raw(addr: std::net::SocketAddr, bytes: &[u8]) -> Response {
    request(
        addr,
        "POST",
        "/v1/volumes?dims=24,24,24&dtype=u8&spacing=1,1,1&endian=little",
        &[("Content-Type", "application/octet-stream")],
        bytes,
    )
}

#[test]
fn upload_render_poll_fetch() {
    let server = TestServer::start("flow", |_| {});
    let addr = server.addr;
    let bytes = raw_sphere();
    let r = upload_raw(addr, &bytes);
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    let vol = r.json();
    let id = vol["id"].as_str().expect("id").to_string();
    assert!(id.starts_with("vol_"), "{id}");
    assert_eq!(vol["dims"], json!([24, 24, 24]));
    assert_eq!(vol["bytes"], json!(24 * 24 * 24 * 4));
    // Content-addressed: the same bytes give the same volume.
    assert_eq!(upload_raw(addr, &bytes).json()["id"], json!(id));
    let mut other = bytes.clone();
    other[0] = 1;
    assert_ne!(upload_raw(addr, &other).json()["id"], json!(id));
    assert_eq!(
        get(addr, &format!("/v1/volumes/{id}")).json()["id"],
        json!(id)
    );

    let mut s = scene(json!(id), [40.0, 30.0, 20.0], 32, 24);
    s["iso"] = json!(100.0);
    let job = submit(addr, &s);
    let done = wait_finished(addr, &job);
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_eq!(done["progress"], json!(1.0));
    assert!(
        done["stats"]["timings_ms"]["total"]
            .as_f64()
            .expect("total")
            > 0.0
    );

    let png = get(addr, &format!("/v1/jobs/{job}/image.png"));
    assert_eq!(png.status, 200);
    assert_eq!(png.header("content-type"), Some("image/png"));
    let img = image::load_from_memory(&png.body).expect("a PNG").to_rgb8();
    assert_eq!((img.width(), img.height()), (32, 24));
    let lit = img.pixels().filter(|p| p.0 != [0, 0, 0]).count();
    assert!(lit > 50 && lit < 32 * 24, "{lit} pixels show the sphere");

    let depth = get(addr, &format!("/v1/jobs/{job}/depth.npy"));
    assert_eq!(depth.status, 200);
    assert!(depth.body.starts_with(b"\x93NUMPY"));
    let normal = get(addr, &format!("/v1/jobs/{job}/normal.npy"));
    assert_eq!(normal.status, 404);
    assert_eq!(normal.error_code(), "not_asked");
    let stats = get(addr, &format!("/v1/jobs/{job}/stats")).json();
    assert!(stats["hits"].as_u64().expect("hits") > 0);
    assert_eq!(stats["cached"], json!([]));

    let list = get(addr, "/v1/jobs?status=succeeded").json();
    assert_eq!(list["jobs"].as_array().map(Vec::len), Some(1));
    let metrics = get(addr, "/metrics");
    let text = String::from_utf8_lossy(&metrics.body);
    assert!(text.contains("latticeray_queue_depth 0"), "{text}");
    assert!(
        text.contains("latticeray_jobs{state=\"succeeded\"} 1"),
        "{text}"
    );
    assert!(
        text.contains("latticeray_stage_seconds_count{stage=\"render\"} 1"),
        "{text}"
    );

    let del = request(addr, "DELETE", &format!("/v1/volumes/{id}"), &[], b"");
    assert_eq!(del.status, 204);
    assert_eq!(get(addr, &format!("/v1/volumes/{id}")).status, 404);
}

#[test]
fn nrrd_body_needs_no_query() {
    let server = TestServer::start("nrrd", |_| {});
    let mut body = b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 3 2\nencoding: raw\n\n".to_vec();
    body.extend((0..24).map(|v| v as u8));
    let r = request(server.addr, "POST", "/v1/volumes", &[], &body);
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.json()["dims"], json!([4, 3, 2]));
}

#[test]
fn metaimage_body_needs_no_query_and_must_hold_its_data() {
    let server = TestServer::start("metaimage", |_| {});
    let header = "ObjectType = Image\nNDims = 3\nDimSize = 4 3 2\nElementType = MET_UCHAR\n\
                  ElementSpacing = 1 1 2\n";
    let mut body = format!("{header}ElementDataFile = LOCAL\n").into_bytes();
    body.extend((0..24).map(|v| v as u8));
    let r = request(server.addr, "POST", "/v1/volumes", &[], &body);
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.json()["dims"], json!([4, 3, 2]));
    // A header naming a separate file is refused: an upload never reads the server's files.
    let detached = format!("{header}ElementDataFile = /etc/hostname\n");
    let r = request(server.addr, "POST", "/v1/volumes", &[], detached.as_bytes());
    assert_eq!(r.status, 400, "{}", String::from_utf8_lossy(&r.body));
    assert!(r.message().contains(".mha"), "{}", r.message());
}

#[test]
fn vti_body_needs_no_query_and_reports_its_placement() {
    let server = TestServer::start("vti", |_| {});
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/vti/appended_raw_zlib_i32_h64.vti"
    );
    let body = std::fs::read(path).expect("fixture");
    let r = request(server.addr, "POST", "/v1/volumes", &[], &body);
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.json()["dims"], json!([6, 5, 4]));
    // World (1, 0, 0) is one x step: along +y in RAS (make_vti.py's direction).
    let m = &r.json()["to_scanner"];
    assert_eq!(m[1][0], json!(1.0), "{m}");
    let broken = String::from_utf8_lossy(&body).replace("ImageData", "PolyData");
    let r = request(server.addr, "POST", "/v1/volumes", &[], broken.as_bytes());
    assert_eq!(r.status, 400, "{}", String::from_utf8_lossy(&r.body));
    assert!(
        r.message().contains("expected ImageData"),
        "{}",
        r.message()
    );
}

#[test]
fn four_cameras_prepare_the_volume_once() {
    let server = TestServer::start("cache", |_| {});
    let addr = server.addr;
    let r = post_json(addr, "/v1/volumes/synthetic", &sphere24());
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    let id = r.json()["id"].as_str().expect("id").to_string();
    // The same description (defaults filled in) is the same volume.
    let mut explicit = sphere24();
    explicit["center"] = json!([11.5, 11.5, 11.5]);
    assert_eq!(
        post_json(addr, "/v1/volumes/synthetic", &explicit).json()["id"],
        json!(id)
    );
    let eyes = [
        [40.0, 11.5, 11.5],
        [-20.0, 11.5, 11.5],
        [11.5, 40.0, 11.5],
        [14.0, 11.5, 40.0],
    ];
    let jobs: Vec<String> = eyes
        .iter()
        .map(|&eye| submit(addr, &scene(json!(id), eye, 24, 24)))
        .collect();
    let cached: Vec<Value> = jobs
        .iter()
        .map(|job| {
            let done = wait_finished(addr, job);
            assert_eq!(done["status"], "succeeded", "{done}");
            done["stats"]["cached"].clone()
        })
        .collect();
    // Each stage is computed by exactly one job. Which job that is can differ by stage:
    // two jobs run at once, and the one that waited for the lattice volume may reach the
    // surface first.
    let computed = |stage: &str| {
        cached
            .iter()
            .filter(|c| !c.as_array().is_some_and(|a| a.contains(&json!(stage))))
            .count()
    };
    assert_eq!(
        (computed("resample"), computed("surface")),
        (1, 1),
        "{cached:?}"
    );
    // Another iso needs another surface, not another lattice volume.
    let mut s = scene(json!(id), [40.0, 11.5, 11.5], 16, 16);
    s["iso"] = json!(0.3);
    let done = wait_finished(addr, &submit(addr, &s));
    assert_eq!(done["stats"]["cached"], json!(["resample"]), "{done}");
    let text = String::from_utf8_lossy(&get(addr, "/metrics").body).to_string();
    assert!(
        text.contains("latticeray_cache_hits_total{stage=\"resample\"} 4"),
        "{text}"
    );
}

/// A job that takes a while (hundreds of milliseconds at least): many antialiased pixels.
fn slow_scene() -> Value {
    let mut s = scene(
        json!({"synthetic": {"kind": "torus", "size": [48, 48, 48]}}),
        [80.0, 60.0, 50.0],
        512,
        512,
    );
    s["camera"]["target"] = json!([23.5, 23.5, 23.5]);
    s["image"]["antialias"] = json!(4);
    s
}

#[test]
fn cancel_queued_and_running_jobs_and_time_limit() {
    let server = TestServer::start("cancel", |c| c.concurrent_jobs = 1);
    let addr = server.addr;
    let running = submit(addr, &slow_scene());
    let queued = submit(
        addr,
        &scene(json!({"synthetic": sphere24()}), [40.0; 3], 8, 8),
    );
    wait_for(addr, &running, |s| s == "running");
    // Results before the job finished: 409 with its status.
    let early = get(addr, &format!("/v1/jobs/{running}/image.png"));
    assert_eq!(early.status, 409);
    assert_eq!(early.error_code(), "not_finished");
    assert!(early.message().contains("running"), "{}", early.message());

    let r = request(addr, "DELETE", &format!("/v1/jobs/{queued}"), &[], b"");
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.json()["status"], "canceled");
    let r = request(addr, "DELETE", &format!("/v1/jobs/{running}"), &[], b"");
    assert_eq!(r.status, 200);
    assert_eq!(r.json()["status"], "canceled");
    // The worker is free again: a new job runs to the end.
    let next = submit(
        addr,
        &scene(json!({"synthetic": sphere24()}), [40.0; 3], 8, 8),
    );
    assert_eq!(wait_finished(addr, &next)["status"], "succeeded");
    assert_eq!(wait_finished(addr, &running)["status"], "canceled");
    assert_eq!(wait_finished(addr, &queued)["status"], "canceled");
    let again = request(addr, "DELETE", &format!("/v1/jobs/{next}"), &[], b"");
    assert_eq!(again.status, 409);
    assert_eq!(again.error_code(), "already_finished");
    drop(server);

    let server = TestServer::start("limit", |c| {
        c.job_time_limit = Duration::from_millis(50);
    });
    let job = submit(server.addr, &slow_scene());
    let done = wait_finished(server.addr, &job);
    assert_eq!(done["status"], "failed", "{done}");
    assert!(
        done["error"]
            .as_str()
            .is_some_and(|e| e.contains("time limit")),
        "{done}"
    );
}

#[test]
fn fifty_jobs_from_eight_clients() {
    let server = TestServer::start("many", |_| {});
    let addr = server.addr;
    let jobs: Vec<String> = std::thread::scope(|scope| {
        let clients: Vec<_> = (0..8)
            .map(|c| {
                scope.spawn(move || {
                    (0..50)
                        .filter(|n| n % 8 == c)
                        .map(|n| {
                            let eye = [30.0 + n as f64, 5.0, 20.0];
                            let s = scene(json!({"synthetic": sphere24()}), eye, 32, 32);
                            submit(addr, &s)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        clients
            .into_iter()
            .flat_map(|c| c.join().expect("client"))
            .collect()
    });
    assert_eq!(jobs.len(), 50);
    for job in &jobs {
        assert_eq!(wait_finished(addr, job)["status"], "succeeded");
    }
    let list = get(addr, "/v1/jobs").json();
    assert_eq!(list["jobs"].as_array().map(Vec::len), Some(50));
}

#[test]
fn idempotency_key_returns_the_first_job() {
    let server = TestServer::start("idem", |_| {});
    let s = scene(json!({"synthetic": sphere24()}), [40.0; 3], 8, 8);
    let headers = [("Idempotency-Key", "render-42")];
    let first = request(
        server.addr,
        "POST",
        "/v1/jobs",
        &headers,
        s.to_string().as_bytes(),
    );
    let second = request(
        server.addr,
        "POST",
        "/v1/jobs",
        &headers,
        s.to_string().as_bytes(),
    );
    assert_eq!(first.status, 202);
    assert_eq!(second.status, 202);
    assert_eq!(first.json()["id"], second.json()["id"]);
    assert_eq!(
        get(server.addr, "/v1/jobs").json()["jobs"]
            .as_array()
            .map(Vec::len),
        Some(1)
    );
}

#[test]
fn a_full_queue_answers_503_with_retry_after() {
    let server = TestServer::start("full", |c| {
        c.queue_capacity = 1;
        c.concurrent_jobs = 1;
    });
    let addr = server.addr;
    let mut ids = Vec::new();
    let mut refused = None;
    for _ in 0..4 {
        let r = post_json(addr, "/v1/jobs", &slow_scene());
        if r.status == 202 {
            ids.push(r.json()["id"].as_str().expect("id").to_string());
        } else {
            refused = Some(r);
            break;
        }
    }
    let r = refused.expect("the queue refused a job");
    assert_eq!(r.status, 503);
    assert_eq!(r.error_code(), "queue_full");
    assert_eq!(r.header("retry-after"), Some("5"));
    for id in ids {
        request(addr, "DELETE", &format!("/v1/jobs/{id}"), &[], b"");
    }
}

#[test]
fn bearer_token_guards_everything_but_healthz() {
    let server = TestServer::start("auth", |c| c.token = Some("s3cret".into()));
    let addr = server.addr;
    assert_eq!(get(addr, "/healthz").status, 200);
    let r = get(addr, "/v1/jobs");
    assert_eq!(r.status, 401);
    assert_eq!(r.error_code(), "unauthorized");
    let wrong = request(
        addr,
        "GET",
        "/metrics",
        &[("Authorization", "Bearer nope")],
        b"",
    );
    assert_eq!(wrong.status, 401);
    let ok = request(
        addr,
        "GET",
        "/v1/jobs",
        &[("Authorization", "Bearer s3cret")],
        b"",
    );
    assert_eq!(ok.status, 200);
    // The scheme's case does not matter (RFC 7235); the token's does.
    for value in ["bearer s3cret", "BEARER s3cret", "BeArEr  s3cret"] {
        let r = request(addr, "GET", "/v1/jobs", &[("Authorization", value)], b"");
        assert_eq!(
            r.status,
            200,
            "{value}: {}",
            String::from_utf8_lossy(&r.body)
        );
    }
    for value in ["Bearer S3CRET", "Basic s3cret", "Bearers3cret"] {
        let r = request(addr, "GET", "/v1/jobs", &[("Authorization", value)], b"");
        assert_eq!(r.status, 401, "{value}");
    }
}

fn expect_error(r: &Response, status: u16, code: &str) {
    assert_eq!(
        r.status,
        status,
        "expected {status} {code}: {}",
        String::from_utf8_lossy(&r.body)
    );
    assert_eq!(r.error_code(), code);
}

#[test]
fn bad_input_gets_a_4xx_json_error() {
    let server = TestServer::start("bad", |c| {
        c.max_body_bytes = 64 * 1024;
        c.max_json_bytes = 16 * 1024;
        c.max_image_pixels = 256 * 256;
        c.max_volume_samples = 100_000;
    });
    let addr = server.addr;
    let post = |path: &str, body: &[u8]| request(addr, "POST", path, &[], body);

    // Body over the limit, announced or not.
    expect_error(
        &post("/v1/volumes?dims=64,64,20&dtype=u16", &[0; 163840]),
        413,
        "body_too_large",
    );
    expect_error(&post("/v1/jobs", &[b' '; 20000]), 413, "body_too_large");
    let unannounced = request_chunked(
        addr,
        "POST",
        "/v1/volumes?dims=64,64,20&dtype=u16",
        &[0; 163840],
    );
    expect_error(&unannounced, 413, "body_too_large");
    let unannounced = request_chunked(addr, "POST", "/v1/jobs", &[b' '; 20000]);
    expect_error(&unannounced, 413, "body_too_large");
    // Within the limit, chunked uploads work like any other.
    let ok = request_chunked(
        addr,
        "POST",
        "/v1/volumes?dims=16,16,16&dtype=u8",
        &[7; 4096],
    );
    assert_eq!(ok.status, 201, "{}", String::from_utf8_lossy(&ok.body));
    expect_error(
        &post("/v1/volumes/synthetic", &[b' '; 20000]),
        413,
        "body_too_large",
    );
    // Raw bytes not matching dims × type: the message names the expected count.
    let r = post("/v1/volumes?dims=10,10,10&dtype=u16", &[0; 1000]);
    expect_error(&r, 400, "wrong_size");
    assert!(r.message().contains("2000"), "{}", r.message());
    expect_error(
        &post("/v1/volumes?dims=10,10,10", &[0; 1000]),
        400,
        "invalid_query",
    );
    expect_error(
        &post("/v1/volumes?dims=10,10&dtype=u8", &[0; 100]),
        400,
        "invalid_query",
    );
    expect_error(
        &post("/v1/volumes?dims=1,1,1&dtype=u8&colour=red", &[0]),
        400,
        "invalid_query",
    );
    expect_error(
        &post("/v1/volumes?dims=1,1,1&dtype=q8", &[0]),
        400,
        "invalid_query",
    );
    expect_error(&post("/v1/volumes", b"not a volume"), 400, "invalid_volume");
    expect_error(
        &post("/v1/volumes?dims=100,100,100&dtype=u8", &[0; 10]),
        400,
        "volume_too_large",
    );
    // Synthetic descriptions.
    expect_error(
        &post("/v1/volumes/synthetic", b"{\"kind\": "),
        400,
        "invalid_json",
    );
    let r = post_json(
        addr,
        "/v1/volumes/synthetic",
        &json!({"kind": "sphere", "size": [8, 8, 8], "radius": 2, "colour": 1}),
    );
    expect_error(&r, 400, "invalid_synthetic");
    assert!(r.message().contains("colour"), "{}", r.message());
    let big = json!({"kind": "sphere", "size": [100, 100, 100]});
    expect_error(
        &post_json(addr, "/v1/volumes/synthetic", &big),
        400,
        "volume_too_large",
    );

    // Scenes.
    let good = scene(json!({"synthetic": sphere24()}), [40.0; 3], 16, 16);
    expect_error(&post("/v1/jobs", b"{\"volume\": "), 400, "invalid_scene");
    let mut s = good.clone();
    s["camera"]["fovv"] = json!(30);
    let r = post_json(addr, "/v1/jobs", &s);
    expect_error(&r, 400, "invalid_scene");
    assert!(r.message().contains("fovv"), "{}", r.message());
    let mut s = good.clone();
    s["volume"] = json!({"file": {"path": "/etc/passwd"}});
    expect_error(&post_json(addr, "/v1/jobs", &s), 400, "file_volume_refused");
    let mut s = good.clone();
    s["image"] = json!({"width": 1024, "height": 1024});
    expect_error(&post_json(addr, "/v1/jobs", &s), 400, "image_too_large");
    let mut s = good.clone();
    s["lattice"]["density"] = json!(10.0);
    expect_error(&post_json(addr, "/v1/jobs", &s), 400, "volume_too_large");
    let mut s = good.clone();
    s["volume"] = json!("vol_0123456789abcdef");
    expect_error(&post_json(addr, "/v1/jobs", &s), 404, "volume_not_found");
    let mut s = good.clone();
    s["volume"] = json!("vol_../../etc");
    expect_error(&post_json(addr, "/v1/jobs", &s), 400, "invalid_scene");
    // A reconstruction filter of another lattice: the message names this lattice's.
    let mut s = good.clone();
    s["lattice"] = json!({"kind": "fcc"});
    s["surface"] = json!({"reconstruction": "box_bcc_quintic"});
    let r = post_json(addr, "/v1/jobs", &s);
    expect_error(&r, 400, "invalid_scene");
    for name in ["surface.reconstruction", "box_fcc_six", "coset_bspline"] {
        assert!(r.message().contains(name), "{}", r.message());
    }
    assert!(!r.message().contains("box_bcc_linear"), "{}", r.message());
    let mut s = good;
    s["volume"] = json!({"synthetic": {"kind": "cube", "size": [8, 8, 8]}});
    expect_error(&post_json(addr, "/v1/jobs", &s), 400, "invalid_synthetic");

    // Unknown ids, routes and methods; ids that are not ids never reach the disk.
    expect_error(&get(addr, "/v1/jobs/job_0123"), 404, "not_found");
    expect_error(&get(addr, "/v1/jobs/job_0123/image.png"), 404, "not_found");
    expect_error(
        &get(addr, "/v1/volumes/vol_..%2F..%2Fetc"),
        404,
        "not_found",
    );
    expect_error(&get(addr, "/v1/volumes/VOL_X"), 404, "not_found");
    expect_error(
        &request(addr, "DELETE", "/v1/volumes/vol_abc", &[], b""),
        404,
        "not_found",
    );
    expect_error(
        &request(addr, "DELETE", "/v1/jobs/job_abc", &[], b""),
        404,
        "not_found",
    );
    expect_error(&get(addr, "/v2/everything"), 404, "not_found");
    expect_error(
        &request(addr, "PUT", "/v1/jobs", &[], b""),
        405,
        "method_not_allowed",
    );
    expect_error(&get(addr, "/v1/jobs?status=lost"), 400, "invalid_query");
    expect_error(
        &request(addr, "POST", "/v1/jobs", &[("Idempotency-Key", "")], b"{}"),
        400,
        "invalid_idempotency_key",
    );
}
