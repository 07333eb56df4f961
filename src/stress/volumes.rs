//! Degenerate and extreme volumes through `job::run`: cubic volumes of 1×1×1, 1×500×3 and
//! 2×2×2 samples, constant volumes, everything object, a checkerboard at Nyquist, values
//! near 1e±30, iso equal to sample values, and binary volumes (whose distance estimates
//! saturate the int8 coefficients away from the boundary).

use serde_json::{json, Value};

use crate::geometry::length;
use crate::lattice::LatticeKind;
use crate::volume::CubicVolume;

use super::cases::{Expect, StressCase, ESTIMATORS, LATTICES};
use super::check::{Hits, Tolerance};

const GROUP: &str = "volumes";

fn cubic(dims: [usize; 3], f: impl Fn(usize, usize, usize) -> f32) -> CubicVolume {
    let mut data = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                data.push(f(i, j, k));
            }
        }
    }
    CubicVolume::new(dims, [1.0; 3], data)
}

/// A scene looking at the box of `dims` (spacing 1) from outside, at a diagonal.
fn scene_for(dims: [usize; 3], lattice: &str, estimator: &str, iso: f64) -> Value {
    let c = dims.map(|n| (n - 1) as f64 / 2.0);
    let size = dims.iter().map(|&n| n as f64).fold(1.0, f64::max);
    let eye = [c[0] + 2.0 * size, c[1] - 1.6 * size, c[2] + 1.3 * size];
    json!({
        "lattice": {"kind": lattice},
        "iso": iso,
        "surface": {"estimator": estimator},
        "camera": {"eye": eye, "target": c, "fov_deg": 35},
        "image": {"width": 10, "height": 10},
        "outputs": ["color", "depth", "normal"]
    })
}

/// Signed distance to a ball of radius r at the centre of an n³ box, positive inside.
fn ball(n: usize, r: f64) -> impl Fn(usize, usize, usize) -> f64 {
    let c = (n - 1) as f64 / 2.0;
    move |i, j, k| {
        let d = [i, j, k].map(|x| x as f64 - c);
        r - length(d)
    }
}

/// (name, volume, iso, what must be hit).
type VolumeCase = (String, CubicVolume, f64, Hits);

fn volumes() -> Vec<VolumeCase> {
    let n = 12;
    let d = ball(n, 3.8);
    let mut v: Vec<VolumeCase> = vec![
        // Degenerate boxes: one sample, a 1-thick slab, the smallest full box.
        (
            "1×1×1 object".into(),
            cubic([1, 1, 1], |_, _, _| 1.0),
            0.5,
            Hits::None,
        ),
        (
            "1×500×3 object".into(),
            cubic([1, 500, 3], |_, j, _| (j % 2) as f32),
            0.5,
            Hits::None,
        ),
        (
            "2×2×2 one corner object".into(),
            cubic([2, 2, 2], |i, j, k| (i + j + k == 0) as u8 as f32),
            0.5,
            Hits::Any,
        ),
        (
            "2×2×2 all object".into(),
            cubic([2, 2, 2], |_, _, _| 1.0),
            0.5,
            Hits::AtLeast(0.02),
        ),
        (
            "constant 0, nothing object".into(),
            cubic([8, 8, 8], |_, _, _| 0.0),
            0.5,
            Hits::None,
        ),
        (
            "constant 1, everything object".into(),
            cubic([8, 8, 8], |_, _, _| 1.0),
            0.5,
            Hits::AtLeast(0.2),
        ),
        (
            "constant equal to iso (everything object)".into(),
            cubic([8, 8, 8], |_, _, _| 0.5),
            0.5,
            Hits::AtLeast(0.1),
        ),
        (
            "checkerboard at Nyquist".into(),
            cubic([12, 12, 12], |i, j, k| ((i + j + k) % 2) as f32),
            0.5,
            Hits::Any,
        ),
        (
            "iso equal to sample values (integer steps)".into(),
            cubic([n, n, n], |i, j, k| {
                d(i, j, k).round().clamp(-2.0, 2.0) as f32
            }),
            1.0,
            Hits::AtLeast(0.02),
        ),
        (
            "binary ball (saturated coefficients)".into(),
            cubic([n, n, n], |i, j, k| (d(i, j, k) >= 0.0) as u8 as f32),
            0.5,
            Hits::AtLeast(0.02),
        ),
    ];
    for scale in [1.0f64, 1.0e30, 1.0e-30] {
        v.push((
            format!("distance field × {scale:e}"),
            cubic([n, n, n], |i, j, k| (d(i, j, k) * scale) as f32),
            0.0,
            Hits::AtLeast(0.02),
        ));
        v.push((
            format!("ball values {scale:e} and 0, iso at half"),
            cubic([n, n, n], |i, j, k| {
                ((d(i, j, k) >= 0.0) as u8 as f64 * scale) as f32
            }),
            0.5 * scale,
            Hits::AtLeast(0.02),
        ));
    }
    v
}

/// A synthetic sphere larger than its box: everything is object, closed by the border,
/// and the truth is the box itself.
fn everything_object_cases() -> Vec<StressCase> {
    LATTICES
        .iter()
        .map(|kind| {
            let scene = json!({
                "volume": {"synthetic": {"kind": "sphere", "size": [10, 10, 10], "radius": 100}},
                "lattice": {"kind": kind.to_string()},
                "camera": {"eye": [30, -20, 25], "target": [4.5, 4.5, 4.5], "fov_deg": 35},
                "image": {"width": 12, "height": 12},
                "outputs": ["color", "depth", "normal"]
            });
            StressCase::scene(
                GROUP,
                format!("{kind} synthetic: everything object (the box)"),
                scene,
                Expect::Render(Tolerance {
                    hits: Hits::AtLeast(0.2),
                    normal_mean_deg: 10.0,
                    silhouette: 0.15,
                    depth_p95: 2.0,
                }),
            )
        })
        .collect()
}

/// Known limitations found by this suite (reported, not fixed here): the case still
/// runs every sanity check, but its hits are not bounded. Returns why.
fn known_limitation(kind: LatticeKind, estimator: &str, name: &str) -> Option<&'static str> {
    if estimator == "moments" && name == "2×2×2 all object" && kind == LatticeKind::Fcc {
        // At density 1 the 1-unit box is under one cube side on FCC (a = 1.59), and its
        // four samples all lie on its border: each has coefficient 0 amid negative
        // neighbours, so no local model crosses zero. Below the lattice's resolution; the
        // gradient estimator shows blobs there only because it falls back to +½ cube side
        // on the flat field.
        return Some("moments on FCC: a 2×2×2 box is under one cube side");
    }
    None
}

pub fn cases() -> Vec<StressCase> {
    let mut out = Vec::new();
    for (name, volume, iso, hits) in volumes() {
        for kind in LATTICES {
            for estimator in ESTIMATORS {
                let scene = scene_for(volume.dims, &kind.to_string(), estimator, iso);
                let (hits, note) = match known_limitation(kind, estimator, &name) {
                    Some(why) => (Hits::Any, format!(" (known: {why})")),
                    None => (hits, String::new()),
                };
                out.push(StressCase::cubic(
                    GROUP,
                    format!("{kind} {estimator} {name}{note}"),
                    volume.clone(),
                    scene,
                    Expect::Render(Tolerance::LOOSE.with_hits(hits)),
                ));
            }
        }
    }
    out.extend(everything_object_cases());
    out
}
