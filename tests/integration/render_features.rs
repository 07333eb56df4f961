//! Antialiasing, shadows, what a scene skips, and file input through the whole pipeline.

use latticeray::job::{load_volume, run, JobOutput, Scene};
use serde_json::{json, Value};

fn render(scene: &Value) -> JobOutput {
    let scene = Scene::from_json(&scene.to_string()).unwrap();
    let input = load_volume(&scene.volume).unwrap();
    run(&scene, &input, &|_| true).unwrap()
}

fn torus(extra: Value) -> Value {
    let mut s = json!({
        "volume": {"synthetic": {"kind": "torus", "size": [48, 48, 48], "major_radius": 14, "minor_radius": 6}},
        "camera": {"eye": [80, -60, 70], "target": [23.5, 23.5, 23.5], "fov_deg": 35},
        "image": {"width": 96, "height": 96},
        "lights": [{"direction": [0.3, 0.2, 1.0]}]
    });
    for (k, v) in extra.as_object().unwrap() {
        s[k] = v.clone();
    }
    s
}

fn luminance(c: [u8; 3]) -> u32 {
    c.iter().map(|&v| v as u32).sum()
}

#[test]
fn adaptive_antialiasing_supersamples_only_edges() {
    let plain = render(&torus(json!({})));
    let adaptive = render(&torus(
        json!({"image": {"width": 96, "height": 96, "antialias": "adaptive"}}),
    ));
    let full = render(&torus(
        json!({"image": {"width": 96, "height": 96, "antialias": 4}}),
    ));
    let n = 96 * 96;
    let changed = (0..n)
        .filter(|&k| plain.frames[0].color[k] != adaptive.frames[0].color[k])
        .count();
    assert!(changed > 50 && changed < n / 4, "{changed} pixels changed");
    // Pixels the adaptive pass left alone are the plain render's.
    let edges = (0..n)
        .filter(|&k| full.frames[0].color[k] != plain.frames[0].color[k])
        .count();
    assert!(edges > changed / 2);
    // More rays than one per pixel, far fewer than 16.
    assert!(adaptive.stats.rays > plain.stats.rays);
    assert!(adaptive.stats.rays < full.stats.rays / 3);
}

#[test]
fn shadows_only_darken_and_a_convex_object_casts_none_on_itself() {
    // A low light: the near side of the ring shadows the far side.
    let low = json!([{"direction": [1.0, 0.3, 0.2]}]);
    let lit = render(&torus(json!({"lights": low})));
    let shadowed = render(&torus(json!({"lights": low, "shadows": true})));
    let mut darker = 0;
    for (a, b) in lit.frames[0].color.iter().zip(&shadowed.frames[0].color) {
        assert!(luminance(*b) <= luminance(*a));
        darker += (luminance(*b) < luminance(*a)) as usize;
    }
    assert!(
        darker > 20,
        "the torus should shadow its inner ring: {darker}"
    );
    let sphere = |shadows: bool| {
        render(&json!({
            "volume": {"synthetic": {"kind": "sphere", "size": [40, 40, 40], "radius": 12}},
            "camera": {"eye": [80, -60, 50], "target": [19.5, 19.5, 19.5]},
            "image": {"width": 64, "height": 64},
            "lights": [{"direction": [1, -0.5, 0.8]}],
            "shadows": shadows
        }))
    };
    // No shadow acne: a sphere lit from any side does not shadow itself.
    assert_eq!(sphere(false).frames[0].color, sphere(true).frames[0].color);
}

#[test]
fn stats_say_what_was_skipped() {
    let out = render(&torus(json!({"outputs": ["color"]})));
    let skipped = &out.stats.skipped;
    assert!(skipped["resample"].contains("synthetic"));
    assert!(skipped.keys().any(|k| k.starts_with("buffers")));
    assert!(skipped["tracing"].contains("missed"));
    assert!(out.frames[0].depth.is_none() && out.frames[0].normal.is_none());
    // Nothing unasked: no comparison with the truth, and the band's coefficients (which
    // the march on the reconstruction never reads) neither estimated nor fitted.
    assert!(out.stats.errors.is_none());
    assert!(skipped["errors"].contains("not asked"), "{skipped:?}");
    assert!(
        skipped["coefficients"].contains("reconstruction"),
        "{skipped:?}"
    );
    assert!(out.stats.fallback_cells.is_none());
    let asked = render(&torus(json!({"outputs": ["color", "errors"]})));
    assert!(asked.stats.errors.is_some());
    assert!(!asked.stats.skipped.contains_key("errors"));
    assert_eq!(asked.frames[0].color, out.frames[0].color);
    let json = serde_json::to_value(&asked.stats).unwrap();
    for key in [
        "timings_ms",
        "cached",
        "skipped",
        "samples",
        "surface_cells",
        "rays",
        "steps_per_ray",
        "hits",
        "errors",
    ] {
        assert!(json.get(key).is_some(), "stats lack {key}");
    }
    for key in ["load", "resample", "surface", "render", "total"] {
        assert!(json["timings_ms"].get(key).is_some(), "timings lack {key}");
    }
    for key in [
        "silhouette_mismatch",
        "normal_mean_deg",
        "normal_p95_deg",
        "depth_p95",
    ] {
        assert!(json["errors"].get(key).is_some(), "errors lack {key}");
    }
}

/// A raw u8 sphere file, rendered from disk: resampled with the B-spline onto BCC (where
/// the surface can be), or taken as it is on CC at density 1.
#[test]
fn raw_files_are_resampled_or_used_as_they_are() {
    let dir = std::env::temp_dir().join(format!("latticeray-raw-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sphere.raw");
    let n = 40usize;
    let mut bytes = Vec::with_capacity(n * n * n);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let r = [i, j, k].map(|c| c as f64 - 19.5);
                let d = 12.0 - (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
                bytes.push((255.0 * (0.5 + 0.5 * d.tanh())).round() as u8);
            }
        }
    }
    std::fs::write(&path, &bytes).unwrap();
    for (kind, resampled) in [("bcc", true), ("cc", false)] {
        let out = render(&json!({
            "volume": {"file": {"path": path, "dims": [40, 40, 40], "dtype": "u8"}},
            "lattice": {"kind": kind, "density": 1},
            "iso": 127.5,
            "camera": {"eye": [80, -60, 50], "target": [19.5, 19.5, 19.5]},
            "image": {"width": 64, "height": 64},
            "outputs": ["color", "depth"]
        }));
        // Resampled, the samples are evaluated only where the surface can be.
        let resample = &out.stats.skipped["resample"];
        assert_eq!(
            resample.contains("sides of iso"),
            resampled,
            "{kind}: {resample}"
        );
        assert_eq!(
            out.stats.skipped.contains_key("samples"),
            resampled,
            "{kind}"
        );
        assert!(out.stats.errors.is_none());
        // A file has no analytic truth to compare with.
        let mut with_errors = Scene::from_json(
            &json!({
                "volume": {"file": {"path": path, "dims": [40, 40, 40], "dtype": "u8"}},
                "lattice": {"kind": kind, "density": 1},
                "iso": 127.5,
                "camera": {"eye": [80, -60, 50], "target": [19.5, 19.5, 19.5]},
                "image": {"width": 8, "height": 8}
            })
            .to_string(),
        )
        .unwrap();
        with_errors
            .outputs
            .push(latticeray::job::scene::OutputKind::Errors);
        let input = load_volume(&with_errors.volume).unwrap();
        let err = run(&with_errors, &input, &|_| true)
            .unwrap_err()
            .to_string();
        assert!(err.contains("synthetic"), "{err}");
        let depth = out.frames[0].depth.clone().unwrap();
        // The centre pixel sees the sphere's near side: |eye − centre| − 12.
        let centre = depth[32 * 64 + 32] as f64;
        let eye_dist =
            ((80.0f64 - 19.5).powi(2) + (60.0f64 + 19.5).powi(2) + (50.0f64 - 19.5).powi(2)).sqrt();
        let error = (centre - (eye_dist - 12.0)).abs();
        println!("u8 sphere file on {kind}: centre depth error {error:.4}");
        assert!(error < 0.03, "{kind}: {centre}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cancelling_stops_the_job() {
    let scene = Scene::from_json(&torus(json!({})).to_string()).unwrap();
    let input = load_volume(&scene.volume).unwrap();
    let err = run(&scene, &input, &|f| f < 0.5).unwrap_err();
    assert!(matches!(err, latticeray::job::JobError::Cancelled), "{err}");
}

/// A volume given already on BCC (the interleaved lattice-file layout) renders as it is:
/// no resampling, and the gradient estimator on its own lattice spline.
#[test]
fn lattice_files_render_without_resampling() {
    use latticeray::lattice::LatticeKind;
    use latticeray::volume::ingest::layout_for;
    let dir = std::env::temp_dir().join(format!("latticeray-bcc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sphere.bcc.raw");
    let n = 24usize;
    // Cube side 1.5: the lattice covers [0, 1.5·(n − ½)] per axis; unit a/2 = 0.75.
    let layout = layout_for(LatticeKind::Bcc, [n; 3]).unwrap();
    let bytes: Vec<u8> = (0..layout.len())
        .flat_map(|i| {
            let x = layout.point(i).map(|c| c as f64 * 0.75);
            let r = [0, 1, 2].map(|a| x[a] - 17.0);
            let d = 10.0 - (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            ((0.5 + 0.5 * d.tanh()) as f32).to_le_bytes()
        })
        .collect();
    std::fs::write(&path, &bytes).unwrap();
    let out = render(&json!({
        "volume": {"file": {"path": path, "dims": [n, n, n], "dtype": "f32", "spacing": [1.5, 1.5, 1.5], "lattice": "bcc"}},
        "camera": {"eye": [70, -50, 45], "target": [17, 17, 17]},
        "image": {"width": 48, "height": 48},
        "outputs": ["color", "depth"]
    }));
    assert!(out.stats.skipped["resample"].contains("already"));
    // A lattice volume has its own reconstruction: the gradient estimator reads it.
    assert!(!out.stats.skipped.contains_key("gradient"));
    let centre = out.frames[0].depth.clone().unwrap()[24 * 48 + 24] as f64;
    let eye_dist = ((70.0f64 - 17.0).powi(2) + 67.0f64.powi(2) + 28.0f64.powi(2)).sqrt();
    let error = (centre - (eye_dist - 10.0)).abs();
    println!("BCC lattice file sphere: centre depth error {error:.4}");
    assert!(error < 0.3, "{centre} vs {}", eye_dist - 10.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Samples only: a synthetic volume on CC and the same samples given as a raw f32 file
/// render the same image, depth and normals.
#[test]
fn a_synthetic_volume_renders_as_its_samples_in_a_file() {
    use latticeray::volume::synthetic::{sample_on_cubic, SyntheticSpec};
    let synthetic =
        json!({"kind": "torus", "size": [40, 40, 40], "major_radius": 12, "minor_radius": 5});
    let spec = SyntheticSpec::from_json(&synthetic.to_string()).unwrap();
    let samples = sample_on_cubic(&spec);
    let dir = std::env::temp_dir().join(format!("latticeray-samples-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("torus.f32");
    let bytes: Vec<u8> = samples.data.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&path, &bytes).unwrap();
    let scene = |volume: Value| {
        json!({
            "volume": volume,
            "lattice": {"kind": "cc", "density": 1},
            "camera": {"eye": [70, -50, 60], "target": [19.5, 19.5, 19.5], "fov_deg": 35},
            "image": {"width": 64, "height": 64},
            "outputs": ["color", "depth", "normal"]
        })
    };
    let from_spec = render(&scene(json!({"synthetic": synthetic})));
    let from_file = render(&scene(
        json!({"file": {"path": path, "dims": [40, 40, 40], "dtype": "f32"}}),
    ));
    std::fs::remove_dir_all(&dir).ok();
    assert!(from_spec.stats.hits > 500, "{:?}", from_spec.stats.hits);
    assert_eq!(
        from_spec.frames[0].png_bytes().unwrap(),
        from_file.frames[0].png_bytes().unwrap()
    );
    assert_eq!(from_spec.frames[0].depth, from_file.frames[0].depth);
    assert_eq!(from_spec.frames[0].normal, from_file.frames[0].normal);
}
