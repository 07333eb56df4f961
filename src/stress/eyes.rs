//! Eyes at exact lattice positions — a lattice point, the centre of a Voronoi face, the
//! middle of an edge, a vertex — inside the box but outside the object; eyes inside the
//! object; an eye 10⁶ away.

use serde_json::json;

use crate::geometry::length;
use crate::lattice::{Lattice, LatticeKind};

use super::cases::{sphere_scene, Expect, StressCase, LATTICES};
use super::check::{Hits, Tolerance};

const GROUP: &str = "eyes";
const N: usize = 16;
/// About twice the group's worst figures (an eye on a cell edge or the box corner sees the
/// sphere at 12×12 pixels through a 70° fov), which tests/integration/stress_suite.rs prints.
const TOLERANCE: Tolerance = Tolerance {
    hits: Hits::AtLeast(0.05),
    normal_mean_deg: 12.0,
    silhouette: 0.35,
    depth_p95: 2.5,
};

/// Offsets from a lattice point (lattice units) to special points of its Voronoi cell.
/// CC (unit a): the cube. BCC (unit a/2): the truncated octahedron with square faces
/// x = 1 and hexagons x + y + z = 3/2. FCC (unit a/2): the rhombic dodecahedron with
/// faces x + y = 1 and 4- and 3-valent vertices (1, 0, 0) and (½, ½, ½).
fn cell_points(kind: LatticeKind) -> Vec<(&'static str, [f64; 3])> {
    match kind {
        LatticeKind::Cc => vec![
            ("face centre", [0.5, 0.0, 0.0]),
            ("edge middle", [0.5, 0.5, 0.0]),
            ("vertex", [0.5, 0.5, 0.5]),
        ],
        LatticeKind::Bcc => vec![
            ("square face centre", [1.0, 0.0, 0.0]),
            ("hexagon face centre", [0.5, 0.5, 0.5]),
            ("edge middle", [1.0, 0.25, 0.25]),
            ("vertex", [1.0, 0.5, 0.0]),
        ],
        LatticeKind::Fcc => vec![
            ("face centre", [0.5, 0.5, 0.0]),
            ("edge middle", [0.75, 0.25, 0.25]),
            ("4-valent vertex", [1.0, 0.0, 0.0]),
            ("3-valent vertex", [0.5, 0.5, 0.5]),
        ],
    }
}

/// The lattice of a synthetic `N`³ volume at density 1: the one `job::run` builds.
fn volume_lattice(kind: LatticeKind) -> Option<Lattice> {
    let scene = sphere_scene(
        kind,
        "moments",
        N,
        json!({"eye": [40, 0, 0], "target": [0, 0, 0]}),
        [1, 1],
    );
    let scene = crate::job::Scene::from_json(&scene.to_string()).ok()?;
    let input = crate::job::load_volume(&scene.volume).ok()?;
    let on =
        crate::job::pipeline::lattice_volume(&input, &scene, crate::volume::Cancel::NEVER).ok()?;
    Some(on.volume.lattice)
}

fn lattice_eye_cases() -> Vec<StressCase> {
    let mut out = Vec::new();
    let c = (N - 1) as f64 / 2.0;
    let target = [c, c, c];
    for kind in LATTICES {
        let Some(lattice) = volume_lattice(kind) else {
            continue;
        };
        // A lattice point near the box corner, outside the sphere (radius 5 about 7.5).
        let Ok(p) = lattice.nearest_point([1.5, 1.5, 1.5]) else {
            continue;
        };
        let pf = p.map(|x| x as f64);
        let mut points = vec![
            ("lattice point".to_string(), pf),
            ("the box corner".into(), [0.0; 3]),
        ];
        for (what, off) in cell_points(kind) {
            points.push((what.to_string(), [0, 1, 2].map(|a| pf[a] + off[a])));
        }
        for (what, at) in points {
            let eye = if what == "the box corner" {
                at
            } else {
                lattice.to_world(at)
            };
            let camera = json!({"eye": eye, "target": target, "fov_deg": 70});
            out.push(StressCase::scene(
                GROUP,
                format!("{kind} eye on a {what} {eye:?}"),
                sphere_scene(kind, "moments", N, camera, [12, 12]),
                Expect::Render(TOLERANCE),
            ));
        }
    }
    out
}

fn inside_and_far_cases() -> Vec<StressCase> {
    let mut out = Vec::new();
    let c = (N - 1) as f64 / 2.0;
    let r = (N - 1) as f64 / 3.0;
    let far = 1.0e6;
    let dir: [f64; 3] = [0.8, -0.5, 0.33];
    let far_eye = [0, 1, 2].map(|a| c + far * dir[a] / length(dir));
    // Wide enough to hold the sphere with a margin.
    let far_fov = (2.0 * (1.5 * r / far).atan()).to_degrees();
    for kind in LATTICES {
        out.push(StressCase::scene(
            GROUP,
            format!("{kind} eye at the sphere's centre"),
            sphere_scene(
                kind,
                "gradient",
                N,
                json!({"eye": [c, c, c], "target": [c + 1.0, c, c], "fov_deg": 60}),
                [8, 8],
            ),
            // Inside the object every ray starts in it: what it shows is the renderer's
            // choice; it must only be sane.
            Expect::Render(Tolerance::LOOSE),
        ));
        out.push(StressCase::scene(
            GROUP,
            format!("{kind} eye inside the sphere off centre"),
            sphere_scene(
                kind,
                "moments",
                N,
                json!({"eye": [c + 0.3, c - 1.7, c + 2.1], "target": [0, 0, 0], "fov_deg": 60}),
                [8, 8],
            ),
            Expect::Render(Tolerance::LOOSE),
        ));
        out.push(StressCase::scene(
            GROUP,
            format!("{kind} eye 1e6 away, fov {far_fov:.2e}°"),
            sphere_scene(
                kind,
                "gradient",
                N,
                json!({"eye": far_eye, "target": [c, c, c], "fov_deg": far_fov}),
                [16, 16],
            ),
            Expect::Render(TOLERANCE.with_hits(Hits::AtLeast(0.2))),
        ));
    }
    out
}

pub fn cases() -> Vec<StressCase> {
    let mut out = lattice_eye_cases();
    out.extend(inside_and_far_cases());
    out
}
