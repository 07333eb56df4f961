//! Durability: the binary is killed with SIGKILL while a job runs; started again on the
//! same --data it still has every volume and job, finished results stay, and the
//! interrupted job runs to the end.

use std::net::{SocketAddr, TcpListener};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::support::server::*;
use serde_json::json;

fn free_port() -> SocketAddr {
    let l = TcpListener::bind("127.0.0.1:0").expect("bind");
    l.local_addr().expect("addr")
}

/// `latticeray healthcheck --addr ADDR` succeeds.
fn healthcheck(addr: SocketAddr) -> bool {
    Command::new(env!("CARGO_BIN_EXE_latticeray"))
        .args(["healthcheck", "--addr", &addr.to_string()])
        .stderr(Stdio::null())
        .status()
        .expect("latticeray healthcheck runs")
        .success()
}

fn spawn(addr: SocketAddr, data: &Path) -> Child {
    let child = Command::new(env!("CARGO_BIN_EXE_latticeray"))
        .args(["serve", "--addr", &addr.to_string(), "--data"])
        .arg(data)
        .args(["--concurrent-jobs", "1"])
        .env("RUST_LOG", "warn")
        .env_remove("LATTICERAY_TOKEN")
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("latticeray serve starts");
    let start = Instant::now();
    while std::net::TcpStream::connect(addr).is_err() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "server never listened"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(get(addr, "/healthz").status, 200);
    child
}

#[test]
fn kill_9_during_a_job_loses_nothing() {
    let data = data_dir("restart");
    let addr = free_port();
    let mut child = spawn(addr, &data);

    let vol = post_json(addr, "/v1/volumes/synthetic", &sphere24());
    assert_eq!(vol.status, 201);
    let vol = vol.json()["id"].as_str().expect("id").to_string();
    let finished = submit(addr, &scene(json!(vol), [40.0, 30.0, 20.0], 16, 16));
    assert_eq!(wait_finished(addr, &finished)["status"], "succeeded");
    let before = get(addr, &format!("/v1/jobs/{finished}/image.png")).body;
    // A job of several views keeps every frame's file.
    let mut turn = scene(json!(vol), [40.0, 30.0, 20.0], 16, 16);
    turn["orbit"] = json!({"frames": 3});
    let views = submit(addr, &turn);
    assert_eq!(wait_finished(addr, &views)["status"], "succeeded");
    let last_frame = format!("/v1/jobs/{views}/frames/2/image.png");
    let frame_before = get(addr, &last_frame);
    assert_eq!(frame_before.status, 200);

    let mut slow = scene(
        json!({"synthetic": {"kind": "torus", "size": [48, 48, 48]}}),
        [80.0, 60.0, 50.0],
        384,
        384,
    );
    slow["camera"]["target"] = json!([23.5, 23.5, 23.5]);
    slow["image"]["antialias"] = json!(3);
    let interrupted = submit(addr, &slow);
    let mut waiting = scene(json!(vol), [11.5, 40.0, 11.5], 16, 16);
    waiting["cameras"] = json!([waiting["camera"].clone(), turn["camera"].clone()]);
    waiting.as_object_mut().unwrap().remove("camera");
    let waiting = submit(addr, &waiting);
    let seen = wait_for(addr, &interrupted, |s| s != "queued");
    assert_eq!(seen["status"], "running", "too fast to interrupt: {seen}");
    child.kill().expect("SIGKILL");
    child.wait().expect("reaped");
    assert!(!healthcheck(addr), "nothing listens any more");

    let mut child = spawn(addr, &data);
    assert!(healthcheck(addr));
    assert_eq!(get(addr, &format!("/v1/volumes/{vol}")).status, 200);
    let again = get(addr, &format!("/v1/jobs/{finished}"));
    assert_eq!(again.json()["status"], "succeeded");
    assert_eq!(
        get(addr, &format!("/v1/jobs/{finished}/image.png")).body,
        before
    );
    assert_eq!(get(addr, &last_frame).body, frame_before.body);
    for job in [&interrupted, &waiting] {
        let done = wait_finished(addr, job);
        assert_eq!(done["status"], "succeeded", "{done}");
        let png = get(addr, &format!("/v1/jobs/{job}/image.png"));
        assert!(image::load_from_memory(&png.body).is_ok());
    }
    let second = get(addr, &format!("/v1/jobs/{waiting}/frames/1/image.png"));
    assert!(image::load_from_memory(&second.body).is_ok());
    child.kill().expect("SIGKILL");
    child.wait().expect("reaped");
    let _ = std::fs::remove_dir_all(&data);
}
