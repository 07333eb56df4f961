//! The renderer against analytic truth: the contract's camera vectors, the sphere on every
//! lattice with both tracers, the torus and Marschner–Lobb, and determinism. The bounds
//! are regression bounds, about 2–3× the figures each test prints.

use latticeray::job::truth::FrameErrors;
use latticeray::job::{load_volume, run, JobOutput, Scene};
use serde_json::{json, Value};

/// The scene's frame and stats, compared with its analytic truth (`"errors"` added to its
/// outputs: every scene here is synthetic).
fn render(mut scene: Value) -> JobOutput {
    let mut outputs = scene.get("outputs").cloned().unwrap_or(json!(["color"]));
    outputs.as_array_mut().unwrap().push(json!("errors"));
    scene["outputs"] = outputs;
    let scene = Scene::from_json(&scene.to_string()).unwrap();
    let input = load_volume(&scene.volume).unwrap();
    run(&scene, &input, &|_| true).unwrap()
}

/// Upper bounds on a frame's errors against the truth: silhouette mismatch as a fraction,
/// normal mean and p95 in degrees, depth p95 in world units.
#[derive(Debug)]
struct Bounds {
    silhouette: f64,
    normal_mean: f64,
    normal_p95: f64,
    depth_p95: f64,
}

fn assert_within(what: &str, e: &FrameErrors, b: &Bounds) {
    assert!(e.compared_pixels > 1000, "{what}: {e:?}");
    assert!(
        e.silhouette_mismatch <= b.silhouette
            && e.normal_mean_deg <= b.normal_mean
            && e.normal_p95_deg <= b.normal_p95
            && e.depth_p95 <= b.depth_p95,
        "{what}: {e:?} over {b:?}"
    );
}

fn sphere_scene(kind: &str, tracer: &str, size: u32) -> Value {
    json!({
        "volume": {"synthetic": {"kind": "sphere", "size": [64, 64, 64], "radius": 20}},
        "lattice": {"kind": kind, "density": 1},
        "tracer": tracer,
        "camera": {"eye": [120, -80, 90], "target": [31.5, 31.5, 31.5], "up": [0, 0, 1], "fov_deg": 30},
        "image": {"width": size, "height": size},
        "outputs": ["color", "depth", "normal"]
    })
}

#[test]
fn camera_vectors_agree_with_the_analytic_hits() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/camera_vectors.json"
    );
    let text = std::fs::read_to_string(path)
        .expect("tests/data/camera_vectors.json (a copy of shared/camera_vectors.json)");
    let doc: Value = serde_json::from_str(&text).unwrap();
    let (mut worst_depth, mut worst_deg) = (0.0f64, 0.0f64);
    for case in doc["scenes"].as_array().unwrap() {
        let mut scene = case["scene"].clone();
        scene["outputs"] = json!(["color", "depth", "normal"]);
        let out = render(scene);
        let w = out.frames[0].width as usize;
        let depth = out.frames[0].depth.as_ref().unwrap();
        let normal = out.frames[0].normal.as_ref().unwrap();
        for px in case["pixels"].as_array().unwrap() {
            let (i, j) = (
                px["pixel"][0].as_u64().unwrap() as usize,
                px["pixel"][1].as_u64().unwrap() as usize,
            );
            let k = j * w + i;
            match px["depth"].as_f64() {
                None => assert!(depth[k].is_infinite(), "pixel {i},{j}: hit at {}", depth[k]),
                Some(d) => {
                    let depth_error = (depth[k] as f64 - d).abs();
                    worst_depth = worst_depth.max(depth_error);
                    assert!(depth_error < 0.04, "pixel {i},{j}: {} vs {d}", depth[k]);
                    let n: Vec<f64> = px["normal"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|v| v.as_f64().unwrap())
                        .collect();
                    let cos: f64 = (0..3).map(|a| n[a] * normal[k][a] as f64).sum();
                    let deg = cos.clamp(-1.0, 1.0).acos().to_degrees();
                    worst_deg = worst_deg.max(deg);
                    assert!(deg < 1.2, "pixel {i},{j}: normal {deg}° off");
                }
            }
        }
    }
    println!("camera vectors: worst depth error {worst_depth:.5}, worst normal {worst_deg:.4}°");
}

#[test]
fn sphere_meets_the_goal_on_bcc_with_the_paper_line() {
    let out = render(sphere_scene("bcc", "line", 256));
    let e = out.stats.errors.unwrap();
    println!("sphere r=20 64³ BCC ρ1 gradient line 256²: {e:?}");
    // The silhouette bound is 5 of the ~12,300 pixels.
    let bounds = Bounds {
        silhouette: 0.0008,
        normal_mean: 0.6,
        normal_p95: 1.2,
        depth_p95: 0.025,
    };
    assert_within("sphere BCC 256²", &e, &bounds);
}

#[test]
fn the_moment_estimator_renders_the_sphere_unbiased_on_bcc_and_fcc() {
    // The paper's estimator, from the samples alone; its goal is a depth p95 of at most
    // 0.15 voxel and a mean normal error of at most 0.5°, and these bounds are tighter.
    // The silhouette bound is 5 of the ~12,300 pixels.
    let bounds = Bounds {
        silhouette: 0.0004,
        normal_mean: 0.1,
        normal_p95: 0.2,
        depth_p95: 0.02,
    };
    for kind in ["bcc", "fcc"] {
        let mut scene = sphere_scene(kind, "line", 256);
        scene["surface"] = json!({"estimator": "moments"});
        let e = render(scene).stats.errors.unwrap();
        println!("sphere r=20 64³ {kind} ρ1 moments line 256²: {e:?}");
        assert_within(&format!("sphere {kind} moments"), &e, &bounds);
    }
}

#[test]
fn every_lattice_and_tracer_renders_the_sphere_accurately() {
    // BCC and FCC match the silhouette exactly: their bound is 2 of the ~3,070 pixels.
    let bounds = |kind| match kind {
        "cc" => Bounds {
            silhouette: 0.0007,
            normal_mean: 1.6,
            normal_p95: 3.0,
            depth_p95: 0.06,
        },
        "bcc" => Bounds {
            silhouette: 0.0007,
            normal_mean: 0.6,
            normal_p95: 1.2,
            depth_p95: 0.025,
        },
        _ => Bounds {
            silhouette: 0.001,
            normal_mean: 0.75,
            normal_p95: 1.5,
            depth_p95: 0.03,
        },
    };
    for kind in ["cc", "bcc", "fcc"] {
        for tracer in ["line", "walk"] {
            let out = render(sphere_scene(kind, tracer, 128));
            let e = out.stats.errors.unwrap();
            println!(
                "sphere {kind} {tracer} 128²: {e:?}, steps/ray {:?}",
                out.stats.steps_per_ray
            );
            assert_within(&format!("sphere {kind} {tracer}"), &e, &bounds(kind));
        }
    }
}

#[test]
fn torus_and_marschner_lobb_figures() {
    for kind in ["cc", "bcc"] {
        let torus = render(json!({
            "volume": {"synthetic": {"kind": "torus", "size": [64, 64, 64], "major_radius": 18, "minor_radius": 7}},
            "lattice": {"kind": kind, "density": 1},
            "camera": {"eye": [110, -70, 100], "target": [31.5, 31.5, 31.5], "fov_deg": 35},
            "image": {"width": 128, "height": 128}
        }));
        let e = torus.stats.errors.unwrap();
        println!("torus {kind}: {e:?}");
        // The silhouette bounds are 6 (CC) and 7 (BCC) of the ~2,390 pixels.
        let bounds = Bounds {
            silhouette: if kind == "cc" { 0.0025 } else { 0.003 },
            normal_mean: if kind == "cc" { 1.5 } else { 0.7 },
            normal_p95: if kind == "cc" { 3.2 } else { 1.3 },
            depth_p95: if kind == "cc" { 0.07 } else { 0.025 },
        };
        assert_within(&format!("torus {kind}"), &e, &bounds);
        // 41³ cubic samples; the BCC lattice at ρ = 1 has the same count.
        let ml = render(json!({
            "volume": {"synthetic": {"kind": "marschner_lobb", "size": [41, 41, 41]}},
            "lattice": {"kind": kind, "density": 1},
            "camera": {"eye": [90, -60, 80], "target": [20, 20, 20], "fov_deg": 30},
            "image": {"width": 128, "height": 128}
        }));
        let e = ml.stats.errors.unwrap();
        println!("marschner-lobb 41³ {kind}: {e:?}");
        // The signal lies just below the samples' Nyquist rate: its errors are those of
        // the samples' reconstruction, BCC's about half of CC's.
        let bounds = match kind {
            "cc" => Bounds {
                silhouette: 0.04,
                normal_mean: 15.0,
                normal_p95: 70.0,
                depth_p95: 6.0,
            },
            _ => Bounds {
                silhouette: 0.03,
                normal_mean: 9.0,
                normal_p95: 45.0,
                depth_p95: 0.8,
            },
        };
        assert_within(&format!("marschner-lobb {kind}"), &e, &bounds);
    }
}

#[test]
fn output_does_not_depend_on_the_thread_count() {
    let scene = sphere_scene("fcc", "line", 96);
    let mut scene_aa = scene.clone();
    scene_aa["image"]["antialias"] = json!("adaptive");
    for s in [scene, scene_aa] {
        let frames: Vec<_> = [1, 2]
            .iter()
            .map(|&n| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .unwrap();
                pool.install(|| render(s.clone()).frames.remove(0))
            })
            .collect();
        assert_eq!(frames[0], frames[1]);
        assert_eq!(
            frames[0].png_bytes().unwrap(),
            frames[1].png_bytes().unwrap()
        );
    }
}
