//! Watertight hits: a ray that crosses the object surface is a hit. Every pixel of a frame
//! is checked against the analytic truth: where the truth hits a continuous stretch of its
//! surface (the pixel and its 8 neighbours hit within a tolerance of each other, so not a
//! silhouette), the render must hit too and not behind it (a pinhole or a see-through
//! pixel). Isolated speckles (a pixel deeper than all its 8 neighbours) are counted apart.

use std::sync::Arc;

use latticeray::job::{run, Scene, VolumeInput};
use latticeray::render::{Camera, CameraSpec, Frame};
use latticeray::volume::synthetic::{sample_on_cubic, AnalyticField, SyntheticSpec};
use latticeray::volume::CubicVolume;
use rayon::prelude::*;
use serde_json::{json, Value};

/// What a frame shows through the surface against the truth.
#[derive(Debug, Default, PartialEq)]
struct PassThrough {
    /// Pixels where the truth hits a continuous stretch of its surface.
    checked: usize,
    /// Of those, the render misses.
    pinholes: usize,
    /// Of those, the render hits more than the tolerance behind the truth.
    see_through: usize,
    /// Pinholes and see-through pixels whose truth lies within a voxel of the volume box's
    /// faces, counted apart: the box closes the object there, and the samples'
    /// reconstruction, bounded by its own condition at the faces, need not reach the iso
    /// where the field does (the reference caster misses the same rays).
    at_box_faces: usize,
    /// Pixels whose render depth is more than the tolerance behind all 8 neighbours', which
    /// all hit; and the same count on the truth's depth image.
    speckles: usize,
    truth_speckles: usize,
}

fn truth_depths(camera: &Camera, field: &dyn AnalyticField, iso: f64) -> Vec<f64> {
    let w = camera.width();
    (0..w * camera.height())
        .into_par_iter()
        .map(|k| {
            let ray = camera.pixel_ray(k % w, k / w);
            field
                .intersect_at(iso, ray.origin, ray.direction, 0.0, f64::INFINITY)
                .map_or(f64::INFINITY, |h| h.t)
        })
        .collect()
}

/// Pixels deeper than all 8 neighbours by more than `tol`, where all the neighbours hit.
fn speckles(depth: &[f64], w: usize, h: usize, tol: f64) -> usize {
    let mut n = 0;
    for j in 1..h - 1 {
        for i in 1..w - 1 {
            let d = depth[j * w + i];
            let mut nearest = f64::NEG_INFINITY;
            for (di, dj) in NEIGHBOURS {
                let e = depth[(j as i64 + dj) as usize * w + (i as i64 + di) as usize];
                nearest = nearest.max(e);
            }
            if nearest.is_finite() && d > nearest + tol {
                n += 1;
            }
        }
    }
    n
}

const NEIGHBOURS: [(i64, i64); 8] = [
    (-1, -1),
    (0, -1),
    (1, -1),
    (-1, 0),
    (1, 0),
    (-1, 1),
    (0, 1),
    (1, 1),
];

fn pass_through(
    frame: &Frame,
    camera: &Camera,
    world_max: [f64; 3],
    truth: &[f64],
    tol: f64,
) -> PassThrough {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let depth: Vec<f64> = frame
        .depth
        .as_ref()
        .expect("a depth buffer")
        .iter()
        .map(|&d| d as f64)
        .collect();
    let mut p = PassThrough {
        speckles: speckles(&depth, w, h, tol),
        truth_speckles: speckles(truth, w, h, tol),
        ..PassThrough::default()
    };
    for j in 1..h - 1 {
        for i in 1..w - 1 {
            let k = j * w + i;
            let t = truth[k];
            let continuous = t.is_finite()
                && NEIGHBOURS.iter().all(|(di, dj)| {
                    let e = truth[(j as i64 + dj) as usize * w + (i as i64 + di) as usize];
                    (e - t).abs() <= tol
                });
            if !continuous {
                continue;
            }
            p.checked += 1;
            let x = camera.pixel_ray(i as u32, j as u32).at(t);
            let at_face = (0..3).any(|a| x[a] < 1.0 || x[a] > world_max[a] - 1.0);
            let missed = depth[k].is_infinite();
            let behind = !missed && depth[k] > t + tol;
            if (missed || behind) && at_face {
                p.at_box_faces += 1;
            } else if missed {
                p.pinholes += 1;
            } else if behind {
                p.see_through += 1;
            }
        }
    }
    p
}

fn render(scene: &Value, input: &VolumeInput) -> Frame {
    let scene = Scene::from_json(&scene.to_string()).unwrap();
    run(&scene, input, &|_| true).unwrap().frames.remove(0)
}

fn assert_watertight(what: &str, p: &PassThrough, checked: usize) {
    println!("{what}: {p:?}");
    assert!(p.checked >= checked, "{what}: {p:?}");
    assert_eq!(
        (p.pinholes, p.see_through),
        (0, 0),
        "{what}: rays through the surface: {p:?}"
    );
    assert!(p.speckles <= p.truth_speckles, "{what}: {p:?}");
}

/// Marschner–Lobb 128³ from its samples on every lattice at ρ1.
fn marschner_lobb_128(size: u32) {
    let synthetic = json!({"kind": "marschner_lobb", "size": [128, 128, 128]});
    let spec = SyntheticSpec::from_json(&synthetic.to_string()).unwrap();
    let camera_spec = json!({"eye": [320, -190, 250], "target": [63.5, 63.5, 63.5], "fov_deg": 30});
    let camera = Camera::new(
        &serde_json::from_value::<CameraSpec>(camera_spec.clone()).unwrap(),
        size,
        size,
    )
    .unwrap();
    let truth = truth_depths(&camera, spec.field().as_ref(), spec.iso());
    let world_max = spec.world_max();
    let input = VolumeInput::Synthetic(spec);
    let mut counts = Vec::new();
    for kind in ["cc", "bcc", "fcc"] {
        let frame = render(
            &json!({
                "volume": {"synthetic": synthetic},
                "lattice": {"kind": kind, "density": 1},
                "camera": camera_spec,
                "image": {"width": size, "height": size},
                "outputs": ["color", "depth"]
            }),
            &input,
        );
        let p = pass_through(&frame, &camera, world_max, &truth, 1.0);
        println!("marschner-lobb 128³ {kind} {size}²: {p:?}");
        counts.push((kind, p));
    }
    // At least 4 % of the pixels lie on continuous stretches of the truth.
    let checked = (size * size) as usize / 25;
    for (kind, p) in counts {
        assert_watertight(&format!("marschner-lobb 128³ {kind} {size}²"), &p, checked);
    }
}

#[test]
fn no_ray_passes_through_marschner_lobb_128() {
    marschner_lobb_128(256);
}

/// The figure at the issue's size (slow: run it with `-- --ignored`).
#[test]
#[ignore]
fn no_ray_passes_through_marschner_lobb_128_at_512() {
    marschner_lobb_128(512);
}

/// A noise of ±`amplitude` on every sample, the same on every run.
fn add_noise(v: &mut CubicVolume, amplitude: f32) {
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    for x in v.data.iter_mut() {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let u = (state >> 40) as f32 / (1u64 << 24) as f32;
        *x += amplitude * (2.0 * u - 1.0);
    }
}

/// Sampled data of a known solid on every lattice: a u8 0/255 ball (a segmentation mask,
/// iso 128, whose truth is the ball) and the phantom with noise (truth: the phantom).
#[test]
fn no_ray_passes_through_a_mask_or_noisy_samples() {
    let ball = json!({"kind": "sphere", "size": [64, 64, 64], "radius": 20.3, "center": [31.2, 32.1, 31.7]});
    let ball = SyntheticSpec::from_json(&ball.to_string()).unwrap();
    let mut mask = sample_on_cubic(&ball);
    for x in mask.data.iter_mut() {
        *x = if *x >= 0.5 { 255.0 } else { 0.0 };
    }
    let phantom = SyntheticSpec::from_json(r#"{"kind": "phantom", "size": [64, 64, 64]}"#).unwrap();
    let mut noisy = sample_on_cubic(&phantom);
    add_noise(&mut noisy, 0.04);
    let cases = [
        ("u8 0/255 ball", &ball, mask, 128.0, 0.5),
        (
            "noisy phantom",
            &phantom,
            noisy,
            phantom.iso(),
            phantom.iso(),
        ),
    ];
    let camera_spec = json!({"eye": [150, -100, 110], "target": [31.5, 31.5, 31.5], "fov_deg": 30});
    let size = 128;
    let camera = Camera::new(
        &serde_json::from_value::<CameraSpec>(camera_spec.clone()).unwrap(),
        size,
        size,
    )
    .unwrap();
    for (what, spec, samples, iso, truth_iso) in cases {
        let truth = truth_depths(&camera, spec.field().as_ref(), truth_iso);
        let input = VolumeInput::Cubic(Arc::new(samples));
        for kind in ["cc", "bcc", "fcc"] {
            let frame = render(
                &json!({
                    "volume": {"synthetic": {"kind": "sphere", "size": [64, 64, 64]}},
                    "lattice": {"kind": kind, "density": 1},
                    "iso": iso,
                    "camera": camera_spec,
                    "image": {"width": size, "height": size},
                    "outputs": ["color", "depth"]
                }),
                &input,
            );
            // The samples' surface lies within a voxel of the truth (the mask's steps,
            // the noise): see-through is more than two behind it.
            let p = pass_through(&frame, &camera, spec.world_max(), &truth, 2.0);
            assert_watertight(&format!("{what} {kind} {size}²"), &p, 1000);
        }
    }
}
