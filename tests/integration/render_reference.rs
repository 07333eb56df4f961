//! The renderer against a reference ray caster on the same samples (`support::reference_caster`:
//! march and bisect the samples' cubic B-spline, normals from its gradient), both compared
//! with the analytic truth by the product's own `errors`.

use std::sync::Arc;

use latticeray::job::truth::{frame_errors, FrameErrors};
use latticeray::job::{run, Scene, VolumeInput};
use latticeray::render::{Camera, CameraSpec, Frame};
use latticeray::volume::bspline::BSpline;
use latticeray::volume::synthetic::{sample_on_cubic, SyntheticSpec};
use serde_json::json;

use crate::support::reference_caster;

const ML41: &str = r#"{"kind": "marschner_lobb", "size": [41, 41, 41]}"#;

fn camera_spec() -> CameraSpec {
    serde_json::from_value(json!({"eye": [100, -60, 80], "target": [20, 20, 20]})).unwrap()
}

/// latticeray's frame of the raw samples `input` on `kind` at `density`.
fn latticeray_frame(input: &VolumeInput, kind: &str, density: f64, size: u32) -> Frame {
    let scene = json!({
        "volume": {"synthetic": serde_json::from_str::<serde_json::Value>(ML41).unwrap()},
        "lattice": {"kind": kind, "density": density},
        "camera": camera_spec(),
        "image": {"width": size, "height": size},
        "outputs": ["color", "depth", "normal"]
    });
    let scene = Scene::from_json(&scene.to_string()).unwrap();
    run(&scene, input, &|_| true).unwrap().frames.remove(0)
}

/// Marschner–Lobb 41³ as raw f32 samples on CC: latticeray on CC ρ1, BCC ρ2 and FCC ρ2
/// keeps the detail the reference caster finds in the same samples.
#[test]
fn marschner_lobb_raw_samples_keep_the_reference_casters_detail() {
    let size = 128;
    let spec = SyntheticSpec::from_json(ML41).unwrap();
    let field = spec.field();
    let iso = spec.iso();
    let samples = sample_on_cubic(&spec);
    let camera = Camera::new(&camera_spec(), size, size).unwrap();
    let spline = BSpline::interpolate(&samples).unwrap();
    let reference = reference_caster::cast(&spline, iso, spec.world_max(), &camera);
    let ref_e = frame_errors(&reference, &camera, field.as_ref(), iso).unwrap();
    println!("reference caster, CC samples {size}²: {ref_e:?}");
    let input = VolumeInput::Cubic(Arc::new(samples));
    for (kind, density) in [("cc", 1.0), ("bcc", 2.0), ("fcc", 2.0)] {
        let frame = latticeray_frame(&input, kind, density, size);
        let e: FrameErrors = frame_errors(&frame, &camera, field.as_ref(), iso).unwrap();
        println!(
            "latticeray {kind} ρ{density} {size}²: {e:?}; normal ratio {:.3}, silhouette +{:.2} points",
            e.normal_mean_deg / ref_e.normal_mean_deg,
            100.0 * (e.silhouette_mismatch - ref_e.silhouette_mismatch)
        );
        // The issue's goal: at most 1.1× the reference's mean normal error and 1 point
        // more silhouette mismatch.
        assert!(e.compared_pixels > 5000, "{kind}: {e:?}");
        assert!(
            e.normal_mean_deg <= 1.1 * ref_e.normal_mean_deg,
            "{kind}: {e:?} against {ref_e:?}"
        );
        assert!(
            e.silhouette_mismatch <= ref_e.silhouette_mismatch + 0.01,
            "{kind}: {e:?} against {ref_e:?}"
        );
    }
}

/// The reference caster itself against the truth, on a sphere its spline reconstructs
/// well: what it measures elsewhere is the samples' reconstruction, not the caster.
#[test]
fn the_reference_caster_finds_the_sphere() {
    let spec =
        SyntheticSpec::from_json(r#"{"kind": "sphere", "size": [64, 64, 64], "radius": 20}"#)
            .unwrap();
    let spline = BSpline::interpolate(&sample_on_cubic(&spec)).unwrap();
    let spec_camera: CameraSpec =
        serde_json::from_value(json!({"eye": [120, -80, 90], "target": [31.5, 31.5, 31.5]}))
            .unwrap();
    let camera = Camera::new(&spec_camera, 64, 64).unwrap();
    let frame = reference_caster::cast(&spline, spec.iso(), spec.world_max(), &camera);
    let e = frame_errors(&frame, &camera, spec.field().as_ref(), spec.iso()).unwrap();
    println!("reference caster, sphere r20 64³ CC samples 64²: {e:?}");
    assert!(e.compared_pixels > 700, "{e:?}");
    assert!(
        e.silhouette_mismatch <= 0.003 && e.normal_mean_deg <= 2.0 && e.depth_p95 <= 0.1,
        "{e:?}"
    );
}

/// Marschner–Lobb 41³ sampled on each lattice at ρ1: latticeray against the reference
/// caster on the same lattice samples' coset-sum spline (the lattice-native peer).
#[test]
fn marschner_lobb_lattice_samples_match_the_coset_sum_peer() {
    use latticeray::lattice::LatticeKind;
    use latticeray::volume::reconstruction::LatticeSpline;
    use latticeray::volume::synthetic::sample_on_lattice;
    let size = 96;
    let spec = SyntheticSpec::from_json(ML41).unwrap();
    let (field, iso) = (spec.field(), spec.iso());
    let camera = Camera::new(&camera_spec(), size, size).unwrap();
    let input = VolumeInput::Synthetic(spec);
    for (kind, name) in [
        (LatticeKind::Cc, "cc"),
        (LatticeKind::Bcc, "bcc"),
        (LatticeKind::Fcc, "fcc"),
    ] {
        let samples = sample_on_lattice(&spec, kind, 1.0).unwrap();
        let peer = LatticeSpline::interpolate(&samples).unwrap();
        let reference = reference_caster::cast(&peer, iso, spec.world_max(), &camera);
        let ref_e = frame_errors(&reference, &camera, field.as_ref(), iso).unwrap();
        let frame = latticeray_frame(&input, name, 1.0, size);
        let e = frame_errors(&frame, &camera, field.as_ref(), iso).unwrap();
        println!(
            "{name} ρ1 {size}²: peer {:.2}°, {:.2} %; latticeray {:.2}°, {:.2} %; ratio {:.3}",
            ref_e.normal_mean_deg,
            100.0 * ref_e.silhouette_mismatch,
            e.normal_mean_deg,
            100.0 * e.silhouette_mismatch,
            e.normal_mean_deg / ref_e.normal_mean_deg
        );
        // Issue 16 item 4: within 1.25× of the peer on the same samples.
        assert!(e.compared_pixels > 3000, "{name}: {e:?}");
        assert!(
            e.normal_mean_deg <= 1.25 * ref_e.normal_mean_deg,
            "{name}: {e:?} against {ref_e:?}"
        );
    }
}

/// The figure in docs/accuracy.md: Marschner–Lobb 41³ from raw f32 samples as normal maps
/// (RGB = (n + 1)/2), side by side: the analytic truth, the reference caster on the CC
/// samples, latticeray on CC ρ1, BCC ρ2 and FCC ρ2.
/// `cargo test --release --test integration side_by_side -- --ignored` writes it.
#[test]
#[ignore = "writes docs/images/ml41-normals.png"]
fn side_by_side_normal_maps_for_the_docs() {
    let size = 256u32;
    let spec = SyntheticSpec::from_json(ML41).unwrap();
    let field = spec.field();
    let iso = spec.iso();
    let samples = sample_on_cubic(&spec);
    let camera = Camera::new(&camera_spec(), size, size).unwrap();
    let spline = BSpline::interpolate(&samples).unwrap();
    let truth: Vec<Option<[f64; 3]>> = (0..size * size)
        .map(|k| {
            let ray = camera.pixel_ray(k % size, k / size);
            field
                .intersect_at(iso, ray.origin, ray.direction, 0.0, f64::INFINITY)
                .map(|h| h.normal)
        })
        .collect();
    let as_normals = |f: &Frame| -> Vec<Option<[f64; 3]>> {
        let (d, n) = (f.depth.as_ref().unwrap(), f.normal.as_ref().unwrap());
        (0..d.len())
            .map(|k| d[k].is_finite().then(|| n[k].map(f64::from)))
            .collect()
    };
    let input = VolumeInput::Cubic(Arc::new(samples));
    let mut panels = vec![
        truth,
        as_normals(&reference_caster::cast(
            &spline,
            iso,
            spec.world_max(),
            &camera,
        )),
    ];
    for (kind, density) in [("cc", 1.0), ("bcc", 2.0), ("fcc", 2.0)] {
        panels.push(as_normals(&latticeray_frame(&input, kind, density, size)));
    }
    let mut strip = image::RgbImage::new(size * panels.len() as u32, size);
    for (p, panel) in panels.iter().enumerate() {
        for (k, n) in panel.iter().enumerate() {
            let rgb = n.map_or([0; 3], |n| n.map(|c| ((c + 1.0) * 127.5).round() as u8));
            strip.put_pixel(
                p as u32 * size + k as u32 % size,
                k as u32 / size,
                image::Rgb(rgb),
            );
        }
    }
    let out = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/images");
    std::fs::create_dir_all(&out).unwrap();
    strip.save(out.join("ml41-normals.png")).unwrap();
}
