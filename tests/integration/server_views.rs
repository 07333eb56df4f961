//! Several views over HTTP: each frame's files at `/v1/jobs/{id}/frames/{k}/…`, frame 0
//! also at the job's own paths, the animation, 404s for a frame out of range or an
//! output not asked for, and 400s naming the field of a bad combination of views.

use serde_json::{json, Value};

use crate::support::server::*;

fn orbit_scene(frames: u32, outputs: Value) -> Value {
    let mut s = scene(json!({"synthetic": sphere24()}), [60.0, 30.0, 40.0], 24, 24);
    s["volume"] = json!({"synthetic": {"kind": "sphere", "size": [24, 24, 24], "radius": 5.0,
                                       "center": [8, 12, 12]}});
    s["orbit"] = json!({"frames": frames});
    s["outputs"] = outputs;
    s
}

fn finished(addr: std::net::SocketAddr, scene: &Value) -> String {
    let id = submit(addr, scene);
    let view = wait_finished(addr, &id);
    assert_eq!(view["status"], "succeeded", "{view}");
    id
}

#[test]
fn each_frame_is_served_and_a_frame_out_of_range_is_a_404() {
    let server = TestServer::start("views-frames", |_| {});
    let addr = server.addr;
    let id = finished(
        addr,
        &orbit_scene(3, json!(["color", "depth", "animation"])),
    );
    let mut images = Vec::new();
    for k in 0..3 {
        let r = get(addr, &format!("/v1/jobs/{id}/frames/{k}/image.png"));
        assert_eq!(r.status, 200, "{k}: {}", r.message());
        assert_eq!(r.header("content-type"), Some("image/png"));
        let depth = get(addr, &format!("/v1/jobs/{id}/frames/{k}/depth.npy"));
        assert_eq!(depth.status, 200, "{k}: {}", depth.message());
        images.push(r.body);
    }
    assert_ne!(images[0], images[1]);
    assert_ne!(images[1], images[2]);
    assert_eq!(
        get(addr, &format!("/v1/jobs/{id}/image.png")).body,
        images[0]
    );
    for path in [
        "frames/3/image.png",
        "frames/999/depth.npy",
        "frames/one/image.png",
    ] {
        let r = get(addr, &format!("/v1/jobs/{id}/{path}"));
        assert_eq!(r.status, 404, "{path}");
        assert_eq!(r.error_code(), "frame_not_found", "{path}");
    }
    let normal = get(addr, &format!("/v1/jobs/{id}/frames/1/normal.npy"));
    assert_eq!(normal.status, 404);
    assert_eq!(normal.error_code(), "not_asked");

    let animation = get(addr, &format!("/v1/jobs/{id}/animation.png"));
    assert_eq!(animation.status, 200, "{}", animation.message());
    let reader = png::Decoder::new(std::io::Cursor::new(animation.body))
        .read_info()
        .unwrap();
    assert_eq!(
        reader.info().animation_control.map(|a| a.num_frames),
        Some(3)
    );
    let stats = get(addr, &format!("/v1/jobs/{id}/stats")).json();
    assert_eq!(stats["frames"].as_array().map(Vec::len), Some(3), "{stats}");

    // A job of one camera: its frame 0 is its image, and it has no animation unasked.
    let single = finished(
        addr,
        &scene(json!({"synthetic": sphere24()}), [60.0, 30.0, 40.0], 24, 24),
    );
    let image = get(addr, &format!("/v1/jobs/{single}/image.png"));
    assert_eq!(image.status, 200);
    let frame0 = get(addr, &format!("/v1/jobs/{single}/frames/0/image.png"));
    assert_eq!(frame0.body, image.body);
    let frame1 = get(addr, &format!("/v1/jobs/{single}/frames/1/image.png"));
    assert_eq!(frame1.status, 404);
    assert_eq!(frame1.error_code(), "frame_not_found");
    let none = get(addr, &format!("/v1/jobs/{single}/animation.png"));
    assert_eq!(none.status, 404);
    assert_eq!(none.error_code(), "not_asked");
}

#[test]
fn bad_combinations_of_views_are_400s_naming_the_field() {
    let server = TestServer::start("views-bad", |_| {});
    let addr = server.addr;
    let base = scene(json!({"synthetic": sphere24()}), [60.0, 30.0, 40.0], 24, 24);
    let camera = base["camera"].clone();
    let many: Vec<Value> = (0..361).map(|_| camera.clone()).collect();
    let cases: [(Value, &str); 5] = [
        (json!({"cameras": [camera]}), "cameras"),
        (json!({"camera": null, "cameras": []}), "cameras"),
        (json!({"camera": null, "cameras": many}), "cameras"),
        (json!({"orbit": {"frames": 0}}), "orbit.frames"),
        (json!({"camera": null}), "camera"),
    ];
    for (change, field) in cases {
        let mut s = base.clone();
        for (k, v) in change.as_object().unwrap() {
            if v.is_null() {
                s.as_object_mut().unwrap().remove(k);
            } else {
                s[k] = v.clone();
            }
        }
        let r = post_json(addr, "/v1/jobs", &s);
        assert_eq!(r.status, 400, "{change}: {}", r.message());
        assert_eq!(r.error_code(), "invalid_scene");
        assert!(
            r.message().contains(&format!("`{field}`")),
            "{change}: {}",
            r.message()
        );
    }
}

#[test]
fn a_job_of_many_views_cancelled_between_frames_stops_there() {
    let server = TestServer::start("views-cancel", |_| {});
    let addr = server.addr;
    let mut turn = orbit_scene(360, json!(["color"]));
    turn["image"] = json!({"width": 128, "height": 128});
    let id = submit(addr, &turn);
    // Past the surface and into the frames: 0.4 + 0.55·k/360 after k frames.
    let seen = wait_for(addr, &id, |_| true);
    let start = std::time::Instant::now();
    let mut progress = seen["progress"].as_f64().unwrap_or(0.0);
    while progress < 0.41 {
        assert!(start.elapsed().as_secs() < 60, "never reached the frames");
        std::thread::sleep(std::time::Duration::from_millis(10));
        progress = get(addr, &format!("/v1/jobs/{id}")).json()["progress"]
            .as_f64()
            .unwrap_or(0.0);
    }
    let r = request(addr, "DELETE", &format!("/v1/jobs/{id}"), &[], b"");
    assert_eq!(r.status, 200, "too fast to cancel: {}", r.message());
    let done = wait_finished(addr, &id);
    assert_eq!(done["status"], "canceled", "{done}");
    let after = done["progress"].as_f64().unwrap_or(1.0);
    assert!(after < 0.9, "went on rendering frames: {done}");
    let frame = get(addr, &format!("/v1/jobs/{id}/frames/0/image.png"));
    assert_eq!(frame.status, 409);
}
