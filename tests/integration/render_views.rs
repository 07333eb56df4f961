//! Several views in one job (CONTRACT.md "Several views in one job"): an orbit and a list
//! of cameras rendered from one volume and one surface, frame 0 as the job of its camera
//! alone, progress and cancellation by frames, the command line's numbered files and
//! animation.

use std::cell::RefCell;
use std::process::Command;
use std::sync::{Arc, Mutex};

use latticeray::geometry::Affine;
use latticeray::job::driver::{run_stages, CacheHook, Loaded, NoCache, Stage, StageValue};
use latticeray::job::{load_volume, run, JobError, JobOutput, Scene};
use latticeray::volume::synthetic::SyntheticSpec;
use serde_json::{json, Value};

/// A sphere of radius 6 off the axis of the orbit in a 32³ box, so that every view
/// of a turn differs; 48² pixels.
fn scene(views: Value, outputs: Value) -> Value {
    let mut s = json!({
        "volume": {"synthetic": {"kind": "sphere", "size": [32, 32, 32], "radius": 6.0,
                                 "center": [10, 16, 16]}},
        "image": {"width": 48, "height": 48},
        "outputs": outputs
    });
    for (k, v) in views.as_object().unwrap() {
        s[k] = v.clone();
    }
    s
}

fn camera(eye: [f64; 3]) -> Value {
    json!({"eye": eye, "target": [15.5, 15.5, 15.5], "fov_deg": 40})
}

const EYE: [f64; 3] = [70.0, 20.0, 40.0];

fn orbit(frames: u32) -> Value {
    json!({"camera": camera(EYE), "orbit": {"frames": frames, "degrees": 360}})
}

fn parse(scene: &Value) -> Scene {
    Scene::from_json(&scene.to_string()).unwrap()
}

fn render(scene: &Value) -> JobOutput {
    let scene = parse(scene);
    let input = load_volume(&scene.volume).unwrap();
    run(&scene, &input, &|_| true).unwrap()
}

/// The command line's hook, counting how often each stage is asked for.
struct CountingHook<'a> {
    inner: NoCache<'a>,
    asked: RefCell<Vec<Stage>>,
}

impl CacheHook for CountingHook<'_> {
    type Error = JobError;

    fn synthetic(&self) -> Option<&SyntheticSpec> {
        self.inner.synthetic()
    }

    fn to_scanner(&self) -> Affine {
        self.inner.to_scanner()
    }

    fn load(&self) -> Result<Loaded, JobError> {
        self.inner.load()
    }

    fn stage<T: StageValue>(
        &self,
        stage: Stage,
        key: &str,
        compute: impl FnOnce() -> Result<T, JobError>,
    ) -> Result<(Arc<T>, bool), JobError> {
        self.asked.borrow_mut().push(stage);
        self.inner.stage(stage, key, compute)
    }

    fn install<R: Send>(&self, work: impl FnOnce() -> R + Send) -> R {
        self.inner.install(work)
    }
}

#[test]
fn an_orbit_renders_distinct_frames_from_one_surface() {
    let s = parse(&scene(orbit(12), json!(["color"])));
    let input = load_volume(&s.volume).unwrap();
    let hook = CountingHook {
        inner: NoCache::new(&input),
        asked: RefCell::new(Vec::new()),
    };
    let out = run_stages(&s, &hook, &|_| true).unwrap();
    assert_eq!(*hook.asked.borrow(), [Stage::Resample, Stage::Surface]);
    assert_eq!(out.frames.len(), 12);
    assert!(out.numbered);
    for a in 0..12 {
        assert!(out.stats.frames[a].hits > 0, "frame {a} sees nothing");
        for b in a + 1..12 {
            assert_ne!(out.frames[a].color, out.frames[b].color, "{a} and {b}");
        }
    }
    let stats = &out.stats;
    assert_eq!(stats.frames.len(), 12);
    let sum = |f: fn(&latticeray::job::stats::FrameStats) -> f64| -> f64 {
        stats.frames.iter().map(f).sum()
    };
    assert!((stats.timings_ms.render - sum(|f| f.render_ms)).abs() < 1e-9);
    assert_eq!(stats.rays as f64, sum(|f| f.rays as f64));
    assert_eq!(stats.hits as f64, sum(|f| f.hits as f64));
    let json = serde_json::to_value(stats).unwrap();
    assert_eq!(json["frames"].as_array().map(Vec::len), Some(12));
    assert!(json["frames"][11]["render_ms"].as_f64().unwrap() > 0.0);
}

#[test]
fn frame_zero_of_an_orbit_is_the_job_of_its_camera_alone() {
    let outputs = json!(["color", "depth", "normal"]);
    let single = render(&scene(json!({"camera": camera(EYE)}), outputs.clone()));
    let turn = render(&scene(orbit(12), outputs));
    assert!(!single.numbered);
    assert_eq!(single.frames.len(), 1);
    assert_eq!(single.stats.frames.len(), 1);
    assert_eq!(
        single.frames[0].png_bytes().unwrap(),
        turn.frames[0].png_bytes().unwrap()
    );
    assert_eq!(
        single.frames[0].depth_npy().unwrap(),
        turn.frames[0].depth_npy().unwrap()
    );
    assert_eq!(
        single.frames[0].normal_npy().unwrap(),
        turn.frames[0].normal_npy().unwrap()
    );
}

#[test]
fn a_list_of_cameras_renders_each_as_its_own_job_would() {
    let other = [15.5, -40.0, 10.0];
    let list = render(&scene(
        json!({"cameras": [camera(EYE), camera(other)]}),
        json!(["color", "depth"]),
    ));
    let alone = render(&scene(
        json!({"camera": camera(other)}),
        json!(["color", "depth"]),
    ));
    assert_eq!(list.frames.len(), 2);
    assert_eq!(list.frames[1], alone.frames[0]);
    assert_ne!(list.frames[0], list.frames[1]);
    // One camera in `cameras` is still a job of numbered frames.
    let one = render(&scene(
        json!({"cameras": [camera(other)]}),
        json!(["color"]),
    ));
    assert!(one.numbered);
    assert_eq!(one.frames[0].color, alone.frames[0].color);
}

#[test]
fn the_errors_of_several_views_pool_their_pixels() {
    let single = render(&scene(
        json!({"camera": camera(EYE)}),
        json!(["color", "errors"]),
    ));
    let twice = render(&scene(
        json!({"cameras": [camera(EYE), camera(EYE)]}),
        json!(["color", "errors"]),
    ));
    let (one, two) = (single.stats.errors.unwrap(), twice.stats.errors.unwrap());
    assert_eq!(two.compared_pixels, 2 * one.compared_pixels);
    assert!(one.compared_pixels > 100, "{one:?}");
    assert!((two.silhouette_mismatch - one.silhouette_mismatch).abs() < 1e-12);
    assert!((two.normal_mean_deg - one.normal_mean_deg).abs() < 1e-9);
}

/// The progress values a job of `frames` frames of `side`² pixels asks about, answering
/// false from `stop` on.
fn progress_until(frames: u32, side: u32, stop: f64) -> (Result<JobOutput, JobError>, Vec<f64>) {
    let mut s = scene(orbit(frames), json!(["color"]));
    s["image"] = json!({"width": side, "height": side});
    let s = parse(&s);
    let input = load_volume(&s.volume).unwrap();
    let seen = Mutex::new(Vec::new());
    let result = run(&s, &input, &|f| {
        seen.lock().unwrap().push(f);
        f < stop
    });
    (result, seen.into_inner().unwrap())
}

/// Where frame k of n starts in the job's progress.
fn frame_start(k: f64, n: f64) -> f64 {
    0.4 + 0.55 * k / n
}

#[test]
fn progress_counts_frames_and_cancel_stops_between_and_inside_them() {
    let (done, seen) = progress_until(4, 48, f64::INFINITY);
    assert!(done.is_ok());
    for k in 0..4 {
        let start = frame_start(k as f64, 4.0);
        assert!(
            seen.iter().any(|f| (f - start).abs() < 1e-12),
            "frame {k}: {seen:?}"
        );
    }
    assert!(seen.windows(2).all(|w| w[0] <= w[1] + 1e-12), "{seen:?}");
    // Between frames: refused at frame 2's start, nothing of frame 2 or later is rendered.
    let (between, seen) = progress_until(4, 48, frame_start(2.0, 4.0) - 1e-9);
    assert!(matches!(between, Err(JobError::Cancelled)), "{between:?}");
    let last = seen.iter().copied().fold(0.0, f64::max);
    assert!(last < frame_start(2.0, 4.0) + 1e-9, "{last} {seen:?}");
    // Inside a frame: 272² pixels are 17 strips of tiles, rendered in two batches; refused
    // after the first batch of frame 0, the job stops before frame 0 ends.
    let (inside, seen) = progress_until(2, 272, frame_start(0.5, 2.0));
    assert!(matches!(inside, Err(JobError::Cancelled)), "{inside:?}");
    let last = seen.iter().copied().fold(0.0, f64::max);
    assert!(last > frame_start(0.5, 2.0), "{last} {seen:?}");
    assert!(last < frame_start(1.0, 2.0) - 1e-9, "{last} {seen:?}");
}

fn decode_png(bytes: &[u8]) -> Vec<u8> {
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    buf
}

#[test]
fn the_cli_writes_numbered_frames_and_an_animation_of_them() {
    let dir = std::env::temp_dir().join(format!("latticeray-views-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene_path = dir.join("scene.json");
    let outputs = json!(["color", "depth", "normal", "animation"]);
    std::fs::write(&scene_path, scene(orbit(12), outputs).to_string()).unwrap();
    let out_dir = dir.join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_latticeray"))
        .args(["render", scene_path.to_str().unwrap(), "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!out_dir.join("image.png").exists());
    let mut frames = Vec::new();
    for k in 0..12 {
        for name in ["image", "depth", "normal"] {
            let ext = if name == "image" { "png" } else { "npy" };
            let path = out_dir.join(format!("{name}_{k:04}.{ext}"));
            assert!(path.is_file(), "{} missing", path.display());
        }
        let png = std::fs::read(out_dir.join(format!("image_{k:04}.png"))).unwrap();
        frames.push(decode_png(&png));
    }
    assert!(!out_dir.join("image_0012.png").exists());
    let stats: Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("stats.json")).unwrap()).unwrap();
    assert_eq!(stats["frames"].as_array().map(Vec::len), Some(12));

    let apng = std::fs::read(out_dir.join("animation.png")).unwrap();
    let mut reader = png::Decoder::new(std::io::Cursor::new(apng))
        .read_info()
        .unwrap();
    assert_eq!(
        reader.info().animation_control.map(|a| a.num_frames),
        Some(12)
    );
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let mut decoded = 0;
    while decoded < 12 {
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (48, 48));
        assert_eq!(
            buf[..info.buffer_size()],
            frames[decoded][..],
            "frame {decoded}"
        );
        decoded += 1;
    }
    assert!(reader.next_frame(&mut buf).is_err(), "more than 12 frames");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The field a bad scene's message names.
fn refused_field(views: Value) -> String {
    let text = scene(views, json!(["color"])).to_string();
    match Scene::from_json(&text) {
        Err(latticeray::job::scene::SceneError::Invalid { field, .. }) => field,
        other => panic!("{text}: {other:?}"),
    }
}

#[test]
fn every_bad_combination_of_views_is_refused_naming_its_field() {
    let c = camera(EYE);
    let many: Vec<Value> = (0..361).map(|_| c.clone()).collect();
    let cases = [
        (json!({"camera": c, "cameras": [c]}), "cameras"),
        (json!({}), "camera"),
        (json!({"cameras": []}), "cameras"),
        (json!({"cameras": many}), "cameras"),
        (json!({"camera": c, "orbit": {"frames": 0}}), "orbit.frames"),
        (
            json!({"camera": c, "orbit": {"frames": 361}}),
            "orbit.frames",
        ),
        (json!({"cameras": [c], "orbit": {"frames": 3}}), "orbit"),
        (json!({"orbit": {"frames": 3}}), "camera"),
        (
            json!({"cameras": [c, {"eye": [1, 2, 3], "target": [1, 2, 3]}]}),
            "cameras[1]",
        ),
    ];
    for (views, field) in cases {
        assert_eq!(refused_field(views.clone()), field, "{views}");
    }
    // Over the pixels of the largest single image in all.
    let mut big = scene(orbit(2), json!(["color"]));
    big["image"] = json!({"width": 8192, "height": 8192});
    match Scene::from_json(&big.to_string()) {
        Err(latticeray::job::scene::SceneError::Invalid { field, .. }) => {
            assert_eq!(field, "orbit.frames")
        }
        other => panic!("{other:?}"),
    }
    big["image"] = json!({"width": 8192, "height": 4096});
    assert!(Scene::from_json(&big.to_string()).is_ok());
    // Non-finite degrees cannot be written in JSON; a huge number overflows to infinity.
    let text = scene(orbit(3), json!(["color"]))
        .to_string()
        .replace("\"degrees\":360", "\"degrees\":1e400");
    let err = Scene::from_json(&text).unwrap_err().to_string();
    assert!(err.contains("orbit.degrees"), "{err}");
    let err = Scene::from_json(
        &scene(
            json!({"camera": c, "orbit": {"frames": 3, "turns": 1}}),
            json!(["color"]),
        )
        .to_string(),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("orbit") && err.contains("turns"), "{err}");
}
