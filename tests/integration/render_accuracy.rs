//! The renderer against analytic truth: the contract's camera vectors, the sphere
//! goal on every lattice with both tracers, the torus and Marschner–Lobb, and determinism.

use latticeray::job::{load_volume, run, JobOutput, Scene};
use serde_json::{json, Value};

fn render(scene: Value) -> JobOutput {
    let scene = Scene::from_json(&scene.to_string()).unwrap();
    let input = load_volume(&scene.volume).unwrap();
    run(&scene, &input, &|_| true).unwrap()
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
    for case in doc["scenes"].as_array().unwrap() {
        let mut scene = case["scene"].clone();
        scene["outputs"] = json!(["color", "depth", "normal"]);
        let out = render(scene);
        let w = out.frame.width as usize;
        let depth = out.frame.depth.as_ref().unwrap();
        let normal = out.frame.normal.as_ref().unwrap();
        for px in case["pixels"].as_array().unwrap() {
            let (i, j) = (
                px["pixel"][0].as_u64().unwrap() as usize,
                px["pixel"][1].as_u64().unwrap() as usize,
            );
            let k = j * w + i;
            match px["depth"].as_f64() {
                None => assert!(depth[k].is_infinite(), "pixel {i},{j}: hit at {}", depth[k]),
                Some(d) => {
                    assert!(
                        (depth[k] as f64 - d).abs() < 0.05,
                        "pixel {i},{j}: {} vs {d}",
                        depth[k]
                    );
                    let n: Vec<f64> = px["normal"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|v| v.as_f64().unwrap())
                        .collect();
                    let cos: f64 = (0..3).map(|a| n[a] * normal[k][a] as f64).sum();
                    assert!(
                        cos.clamp(-1.0, 1.0).acos().to_degrees() < 1.0,
                        "pixel {i},{j}"
                    );
                }
            }
        }
    }
}

#[test]
fn sphere_meets_the_goal_on_bcc_with_the_paper_line() {
    let out = render(sphere_scene("bcc", "line", 256));
    let e = out.stats.errors.unwrap();
    println!("sphere r=20 64³ BCC ρ1 gradient line 256²: {e:?}");
    assert!(e.silhouette_mismatch <= 0.01, "{e:?}");
    assert!(e.normal_mean_deg <= 0.5 && e.normal_p95_deg <= 1.5, "{e:?}");
    assert!(e.depth_p95 <= 0.05, "{e:?}");
}

#[test]
fn every_lattice_and_tracer_renders_the_sphere_accurately() {
    for kind in ["cc", "bcc", "fcc"] {
        for tracer in ["line", "walk"] {
            let out = render(sphere_scene(kind, tracer, 128));
            let e = out.stats.errors.unwrap();
            println!(
                "sphere {kind} {tracer} 128²: {e:?}, steps/ray {:?}",
                out.stats.steps_per_ray
            );
            assert!(e.silhouette_mismatch <= 0.01, "{kind} {tracer}: {e:?}");
            assert!(
                e.normal_p95_deg <= 0.5 && e.depth_p95 <= 0.02,
                "{kind} {tracer}: {e:?}"
            );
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
        assert!(
            e.silhouette_mismatch <= 0.03 && e.normal_p95_deg <= 3.0,
            "{kind}: {e:?}"
        );
        // 41³ cubic samples; the BCC lattice at ρ = 1 has the same count.
        let ml = render(json!({
            "volume": {"synthetic": {"kind": "marschner_lobb", "size": [41, 41, 41]}},
            "lattice": {"kind": kind, "density": 1},
            "camera": {"eye": [90, -60, 80], "target": [20, 20, 20], "fov_deg": 30},
            "image": {"width": 128, "height": 128}
        }));
        let e = ml.stats.errors.unwrap();
        println!("marschner-lobb 41³ {kind}: {e:?}");
        assert!(e.compared_pixels > 1000, "{kind}: {e:?}");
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
                pool.install(|| render(s.clone()).frame)
            })
            .collect();
        assert_eq!(frames[0], frames[1]);
        assert_eq!(
            frames[0].png_bytes().unwrap(),
            frames[1].png_bytes().unwrap()
        );
    }
}
