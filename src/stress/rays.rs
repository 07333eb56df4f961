//! Rays along the lattice's special directions — every face normal (= cone vector), every
//! cone boundary (the sum of two vectors of one cone: a zero coefficient) and every cone
//! centre — with orthographic cameras (every ray exactly along the direction) and odd-sized
//! perspective ones (the centre ray exactly along it), plus grazing rays: tangent to the
//! sphere, and along a face and an edge of the box that closes Marschner–Lobb.

use std::collections::BTreeSet;

use serde_json::{json, Value};

use crate::geometry::{add_i, normalize};
use crate::lattice::{decompose, LatticeKind};

use super::cases::{sphere_scene, up_for, Expect, StressCase, ESTIMATORS, LATTICES};
use super::check::{Hits, Tolerance};

const GROUP: &str = "rays";
/// The sphere's volume side: radius 11/3 samples, big enough to be well estimated.
const N: usize = 12;
/// About twice the group's worst figures (the moment fit on a few cone directions; a 9×9
/// image's silhouette is a few pixels), which tests/integration/stress_suite.rs prints.
const TOLERANCE: Tolerance = Tolerance {
    hits: Hits::AtLeast(0.05),
    normal_mean_deg: 16.0,
    silhouette: 0.1,
    depth_p95: 2.0,
};

/// Face normals, cone boundaries and cone centres of a lattice (lattice units), each once.
pub fn special_directions(kind: LatticeKind) -> Vec<(&'static str, [i64; 3])> {
    let faces = kind.faces();
    let mut cones = BTreeSet::new();
    for &a in faces {
        for &b in faces {
            for &c in faces {
                let d = add_i(add_i(a, b), c);
                if d != [0; 3] {
                    let cone = decompose(kind, d.map(|x| x as f64)).cone;
                    cones.insert((cone.id, cone.steps));
                }
            }
        }
    }
    let mut out: Vec<(&str, [i64; 3])> = faces.iter().map(|&n| ("face normal", n)).collect();
    let mut boundaries = BTreeSet::new();
    for (_, s) in &cones {
        for (i, j) in [(0, 1), (1, 2), (0, 2)] {
            boundaries.insert(add_i(s[i], s[j]));
        }
        out.push(("cone centre", add_i(add_i(s[0], s[1]), s[2])));
    }
    out.extend(boundaries.into_iter().map(|d| ("cone boundary", d)));
    out
}

fn unit(d: [i64; 3]) -> [f64; 3] {
    normalize(d.map(|x| x as f64)).expect("a special direction is not zero")
}

fn camera_along(d: [f64; 3], orthographic: bool) -> Value {
    let c = (N - 1) as f64 / 2.0;
    let eye = [0, 1, 2].map(|a| c - 3.0 * N as f64 * d[a]);
    if orthographic {
        json!({"eye": eye, "target": [c, c, c], "up": up_for(d),
               "projection": "orthographic", "height": N as f64})
    } else {
        json!({"eye": eye, "target": [c, c, c], "up": up_for(d), "fov_deg": 20})
    }
}

fn direction_cases() -> Vec<StressCase> {
    let mut out = Vec::new();
    for kind in LATTICES {
        for (what, d) in special_directions(kind) {
            for (k, orthographic) in [false, true].into_iter().enumerate() {
                // Both estimators, alternating, keep the suite short.
                let estimator = ESTIMATORS[(k + out.len()) % 2];
                let dir = unit(d);
                let scene =
                    sphere_scene(kind, estimator, N, camera_along(dir, orthographic), [9, 9]);
                let proj = if orthographic { "ortho" } else { "persp" };
                out.push(StressCase::scene(
                    GROUP,
                    format!("{kind} {what} {d:?} {proj} {estimator}"),
                    scene,
                    Expect::Render(TOLERANCE),
                ));
            }
        }
    }
    out
}

/// Orthographic rows of rays 3 pixels high whose top and bottom rows are tangent to the
/// sphere (sy' = ±h/3 = ±r), looking along each axis.
fn tangent_cases() -> Vec<StressCase> {
    let mut out = Vec::new();
    let c = (N - 1) as f64 / 2.0;
    let r = (N - 1) as f64 / 3.0;
    for kind in LATTICES {
        for axis in 0..3 {
            let mut d = [0.0; 3];
            d[axis] = 1.0;
            let eye = [0, 1, 2].map(|a| c - 3.0 * N as f64 * d[a]);
            let camera = json!({"eye": eye, "target": [c, c, c], "up": up_for(d),
                                "projection": "orthographic", "height": 3.0 * r});
            out.push(StressCase::scene(
                GROUP,
                format!("{kind} tangent to the sphere along axis {axis}"),
                sphere_scene(kind, "gradient", N, camera, [3, 3]),
                // The centre pixel hits; the tangent ones may or may not: no error bound.
                Expect::Render(Tolerance::LOOSE.with_hits(Hits::AtLeast(0.1))),
            ));
        }
    }
    out
}

/// Rays in the plane of a face (z = 0) and along an edge (y = z = 0) of the box of a
/// Marschner–Lobb volume, which touches the border and is closed by it.
fn box_grazing_cases() -> Vec<StressCase> {
    let mut out = Vec::new();
    let side = (N - 1) as f64;
    let cameras = [
        (
            "in the box face z = 0",
            [-2.0 * side, side / 2.0, 0.0],
            [side, side / 2.0, 0.0],
        ),
        (
            "along the box edge y = z = 0",
            [-2.0 * side, 0.0, 0.0],
            [side, 0.0, 0.0],
        ),
        (
            "along the face diagonal of z = 0",
            [-side, -side, 0.0],
            [side, side, 0.0],
        ),
    ];
    for kind in LATTICES {
        for (what, eye, target) in cameras {
            let scene = json!({
                "volume": {"synthetic": {"kind": "marschner_lobb", "size": [N, N, N]}},
                "lattice": {"kind": kind.to_string()},
                "camera": {"eye": eye, "target": target, "up": [0, 0, 1], "fov_deg": 40},
                "image": {"width": 9, "height": 9},
                "outputs": ["color", "depth", "normal"]
            });
            out.push(StressCase::scene(
                GROUP,
                format!("{kind} grazing {what}"),
                scene,
                Expect::Render(Tolerance::LOOSE),
            ));
        }
    }
    out
}

pub fn cases() -> Vec<StressCase> {
    let mut out = direction_cases();
    out.extend(tangent_cases());
    out.extend(box_grazing_cases());
    out
}
