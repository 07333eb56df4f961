//! Jobs under a hostile or unlucky client: a cancel that stops the work, no results left by
//! a job that did not succeed, replays that beat a full queue, an overload that logs once.

use std::time::{Duration, Instant};

use crate::support::server::*;
use serde_json::{json, Value};

/// A job that renders for seconds: a large antialiased image of a torus.
fn long_scene() -> Value {
    let mut s = scene(
        json!({"synthetic": {"kind": "torus", "size": [48, 48, 48]}}),
        [80.0, 60.0, 50.0],
        1536,
        1536,
    );
    s["camera"]["target"] = json!([23.5, 23.5, 23.5]);
    s["image"]["antialias"] = json!(4);
    s
}

fn tiny_scene() -> Value {
    scene(json!({"synthetic": sphere24()}), [40.0; 3], 8, 8)
}

#[test]
fn server_cancel_mid_render_stops_the_worker_and_stores_nothing() {
    let server = TestServer::start("cancel-stops", |c| c.concurrent_jobs = 1);
    let addr = server.addr;
    let long = submit(addr, &long_scene());
    // Rendering: past the volume and the surface (0.4), progress below 1 all the way.
    let mut last = wait_for(addr, &long, |s| s == "running");
    let start = Instant::now();
    while last["progress"].as_f64().unwrap_or(0.0) <= 0.45 {
        assert_eq!(last["status"], "running", "{last}");
        assert!(start.elapsed() < Duration::from_secs(120), "{last}");
        std::thread::sleep(Duration::from_millis(20));
        last = get(addr, &format!("/v1/jobs/{long}")).json();
    }
    let p = last["progress"].as_f64().unwrap_or(1.0);
    assert!(p < 0.99, "a running job shows progress {p}");
    let cancelled_at = Instant::now();
    let r = request(addr, "DELETE", &format!("/v1/jobs/{long}"), &[], b"");
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    // The only worker takes the next job once the cancelled one has stopped.
    let next = submit(addr, &tiny_scene());
    let done = wait_finished(addr, &next);
    let latency = cancelled_at.elapsed();
    assert_eq!(done["status"], "succeeded", "{done}");
    println!("cancel to the next job done: {} ms", latency.as_millis());
    assert!(latency < Duration::from_secs(3), "{latency:?}");
    // Never overwritten by a late success; nothing stored.
    std::thread::sleep(Duration::from_millis(200));
    let view = get(addr, &format!("/v1/jobs/{long}")).json();
    assert_eq!(view["status"], "canceled", "{view}");
    assert!(view["progress"].as_f64().unwrap_or(1.0) < 1.0, "{view}");
    let image = get(addr, &format!("/v1/jobs/{long}/image.png"));
    assert_eq!(image.status, 409);
    assert!(!server.dir.join("blobs/jobs").join(&long).exists());
}

#[test]
fn server_a_job_failing_to_store_leaves_no_partial_result() {
    let server = TestServer::start("partial", |c| c.concurrent_jobs = 1);
    let addr = server.addr;
    let blocker = submit(addr, &long_scene());
    let job = submit(addr, &tiny_scene());
    // Its depth.npy cannot be written (a directory stands where the file goes), after
    // image.png has been.
    let depth = server.dir.join("blobs/jobs").join(&job).join("depth.npy");
    std::fs::create_dir_all(depth.join("in-the-way")).expect("dir");
    let r = request(addr, "DELETE", &format!("/v1/jobs/{blocker}"), &[], b"");
    assert_eq!(r.status, 200);
    let done = wait_finished(addr, &job);
    assert_eq!(done["status"], "failed", "{done}");
    let error = done["error"].as_str().unwrap_or_default();
    assert!(error.contains("depth.npy"), "{error}");
    assert!(
        !error.contains(&server.dir.display().to_string()),
        "{error}"
    );
    assert!(
        !server.dir.join("blobs/jobs").join(&job).exists(),
        "a failed job's files are left"
    );
}

#[test]
fn server_idempotent_replay_wins_over_a_full_queue() {
    let server = TestServer::start("replay-full", |c| {
        c.concurrent_jobs = 1;
        c.queue_capacity = 1;
    });
    let addr = server.addr;
    let running = submit(addr, &long_scene());
    wait_for(addr, &running, |s| s == "running");
    let keyed = |key: &str| {
        request(
            addr,
            "POST",
            "/v1/jobs",
            &[
                ("Content-Type", "application/json"),
                ("Idempotency-Key", key),
            ],
            tiny_scene().to_string().as_bytes(),
        )
    };
    let first = keyed("replay-1");
    assert_eq!(
        first.status,
        202,
        "{}",
        String::from_utf8_lossy(&first.body)
    );
    let full = keyed("replay-2");
    assert_eq!(full.status, 503);
    assert_eq!(full.error_code(), "queue_full");
    let replay = keyed("replay-1");
    assert_eq!(
        replay.status,
        202,
        "{}",
        String::from_utf8_lossy(&replay.body)
    );
    assert_eq!(replay.json()["id"], first.json()["id"]);
    for bad in ["with space", "", &"k".repeat(201)] {
        let r = keyed(bad);
        assert_eq!(r.status, 400, "{bad:?}");
        assert_eq!(r.error_code(), "invalid_idempotency_key");
        assert!(r.message().contains("Idempotency-Key"), "{}", r.message());
    }
    let _ = request(addr, "DELETE", &format!("/v1/jobs/{running}"), &[], b"");
}

#[test]
fn server_overload_logs_one_warning() {
    let server = ServeProcess::start(
        "overload-log",
        None,
        &["--queue-capacity", "1", "--concurrent-jobs", "1"],
    );
    let addr = server.addr;
    let running = submit(addr, &long_scene());
    wait_for(addr, &running, |s| s == "running");
    submit(addr, &tiny_scene());
    for _ in 0..40 {
        let r = post_json(addr, "/v1/jobs", &tiny_scene());
        assert_eq!(r.status, 503);
        assert_eq!(r.error_code(), "queue_full");
        assert!(r.header("retry-after").is_some());
    }
    let _ = request(addr, "DELETE", &format!("/v1/jobs/{running}"), &[], b"");
    std::thread::sleep(Duration::from_millis(300));
    let log = server.log();
    let warnings: Vec<&String> = log.iter().filter(|l| l.contains("WARN")).collect();
    let errors: Vec<&String> = log.iter().filter(|l| l.contains("ERROR")).collect();
    assert_eq!(warnings.len(), 1, "{warnings:#?}");
    assert!(warnings[0].contains("queue is full"), "{}", warnings[0]);
    assert!(errors.is_empty(), "{errors:#?}");
}

/// Uploads a 96³ f32 volume of scattered values: its iso-surface at 0.5 runs through
/// nearly every cell, so the surface band is the whole lattice.
fn upload_rough(addr: std::net::SocketAddr) -> String {
    let n = 96usize;
    let mut bytes = Vec::with_capacity(n * n * n * 4);
    for i in 0..n * n * n {
        let v = ((i as u64).wrapping_mul(2_654_435_761) % 1000) as f32 / 1000.0;
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    let r = request(
        addr,
        "POST",
        "/v1/volumes?dims=96,96,96&dtype=f32&spacing=1,1,1&endian=little",
        &[("Content-Type", "application/octet-stream")],
        &bytes,
    );
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    r.json()["id"].as_str().expect("id").to_string()
}

/// Cancels `job` once it has been in the stage that starts at progress `mark` for
/// `into_stage`, and returns the time from the DELETE until the only worker has run the
/// next job; the cancelled job never reaches the next stage's mark.
fn cancel_in_stage(
    addr: std::net::SocketAddr,
    job: &str,
    mark: f64,
    into_stage: Duration,
) -> Duration {
    let mut last = wait_for(addr, job, |s| s == "running");
    let start = Instant::now();
    while last["progress"].as_f64().unwrap_or(0.0) < mark {
        assert_eq!(last["status"], "running", "{last}");
        assert!(start.elapsed() < Duration::from_secs(120), "{last}");
        std::thread::sleep(Duration::from_millis(5));
        last = get(addr, &format!("/v1/jobs/{job}")).json();
    }
    std::thread::sleep(into_stage);
    let before = get(addr, &format!("/v1/jobs/{job}")).json();
    assert_eq!(
        before["status"], "running",
        "the stage ended too soon: {before}"
    );
    assert_eq!(before["progress"].as_f64(), Some(mark), "{before}");
    let cancelled_at = Instant::now();
    let r = request(addr, "DELETE", &format!("/v1/jobs/{job}"), &[], b"");
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let next = submit(addr, &tiny_scene());
    let done = wait_finished(addr, &next);
    let latency = cancelled_at.elapsed();
    assert_eq!(done["status"], "succeeded", "{done}");
    let view = get(addr, &format!("/v1/jobs/{job}")).json();
    assert_eq!(view["status"], "canceled", "{view}");
    let after = view["progress"].as_f64().unwrap_or(1.0);
    assert!(after < mark + 0.2, "went on past the stage: {view}");
    latency
}

#[test]
fn server_cancel_mid_resample_surface_or_solve_frees_the_worker_within_a_second() {
    let server = TestServer::start("cancel-stages", |c| c.concurrent_jobs = 1);
    let addr = server.addr;
    let rough = upload_rough(addr);
    let on_rough = |density: f64, estimator: &str| {
        let mut s = scene(json!(rough), [200.0, 150.0, 120.0], 16, 16);
        s["lattice"] = json!({"kind": "fcc", "density": density});
        s["surface"] = json!({"estimator": estimator});
        s["iso"] = json!(0.5);
        s["camera"]["target"] = json!([47.5, 47.5, 47.5]);
        s
    };
    // Resampling 96³ onto FCC at density 64 (5.7·10⁷ samples).
    let resampling = submit(addr, &on_rough(64.0, "moments"));
    let resample = cancel_in_stage(addr, &resampling, 0.0, Duration::from_millis(30));
    // The gradient estimator over a band of 1.8·10⁶ cells (FCC at density 2); an offset
    // surface keeps its hits on the band's coefficients, so they are estimated at the build.
    let mut offset = on_rough(2.0, "gradient");
    offset["surface"]["offset"] = json!(0.1);
    let estimating = submit(addr, &offset);
    let surface = cancel_in_stage(addr, &estimating, 0.2, Duration::from_millis(300));
    // The lattice spline's conjugate-gradient solve of a synthetic volume on FCC.
    let mut s = scene(
        json!({"synthetic": {"kind": "sphere", "size": [64, 64, 64]}}),
        [150.0, 120.0, 100.0],
        16,
        16,
    );
    s["lattice"] = json!({"kind": "fcc", "density": 1.0});
    s["surface"] = json!({"estimator": "gradient"});
    let solving = submit(addr, &s);
    let solve = cancel_in_stage(addr, &solving, 0.2, Duration::from_millis(300));
    for (stage, latency) in [
        ("resample", resample),
        ("surface", surface),
        ("solve", solve),
    ] {
        println!(
            "cancel in {stage}: the next job done {} ms after the DELETE",
            latency.as_millis()
        );
        assert!(latency < Duration::from_secs(1), "{stage}: {latency:?}");
    }
}
