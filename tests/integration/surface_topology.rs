//! The paper's topological property (section 3): on BCC and FCC every edge of the object
//! surface is shared by exactly two surface faces, so object surfaces are closed; a ball's
//! surface has Euler characteristic 2 and a torus's 0. Also: the band is exactly the cells
//! touching a surface face.

use std::collections::{HashMap, HashSet};

use latticeray::lattice::{Lattice, LatticeGrid, LatticeKind, LatticeLayout};
use latticeray::surface::{
    Classification, EstimatorSource, MomentOperator, Surface, SurfaceParams,
};
use latticeray::volume::LatticeVolume;

/// Voronoi vertices of the origin's cell in doubled lattice units (so they are integers),
/// and the squared edge length there.
fn vertices2(kind: LatticeKind) -> (Vec<[i64; 3]>, i64) {
    let mut v = Vec::new();
    for x in -2i64..=2 {
        for y in -2i64..=2 {
            for z in -2i64..=2 {
                let ok = match kind {
                    LatticeKind::Cc => x.abs() == 1 && y.abs() == 1 && z.abs() == 1,
                    LatticeKind::Bcc => {
                        let mut m = [x.abs(), y.abs(), z.abs()];
                        m.sort();
                        m == [0, 1, 2]
                    }
                    LatticeKind::Fcc => {
                        let mut m = [x.abs(), y.abs(), z.abs()];
                        m.sort();
                        m == [1, 1, 1] || m == [0, 0, 2]
                    }
                };
                if ok {
                    v.push([x, y, z]);
                }
            }
        }
    }
    let edge2 = match kind {
        LatticeKind::Cc => 4,
        LatticeKind::Bcc => 2,
        LatticeKind::Fcc => 3,
    };
    (v, edge2)
}

fn d2(a: [i64; 3], b: [i64; 3]) -> i64 {
    (0..3).map(|i| (a[i] - b[i]).pow(2)).sum()
}

struct SurfaceCount {
    faces: usize,
    edges: HashMap<([i64; 3], [i64; 3]), usize>,
    vertices: HashSet<[i64; 3]>,
}

/// The object surface's faces, edges (with how many surface faces share each) and vertices,
/// from the geometry of the Voronoi cells.
fn object_surface(cls: &Classification) -> SurfaceCount {
    let layout = cls.layout();
    let kind = layout.kind();
    let (verts, edge2) = vertices2(kind);
    let mut out = SurfaceCount {
        faces: 0,
        edges: HashMap::new(),
        vertices: HashSet::new(),
    };
    for i in 0..layout.len() {
        let p = layout.point(i);
        if !cls.is_object(p) {
            continue;
        }
        for n in kind.faces() {
            let q = [p[0] + n[0], p[1] + n[1], p[2] + n[2]];
            if cls.is_object(q) {
                continue;
            }
            out.faces += 1;
            let nn: i64 = n.iter().map(|c| c * c).sum();
            let on_face: Vec<[i64; 3]> = verts
                .iter()
                .filter(|v| v[0] * n[0] + v[1] * n[1] + v[2] * n[2] == nn)
                .map(|v| [2 * p[0] + v[0], 2 * p[1] + v[1], 2 * p[2] + v[2]])
                .collect();
            for a in &on_face {
                out.vertices.insert(*a);
                for b in &on_face {
                    if a < b && d2(*a, *b) == edge2 {
                        *out.edges.entry((*a, *b)).or_default() += 1;
                    }
                }
            }
        }
    }
    out
}

fn classification(
    kind: LatticeKind,
    n: i64,
    inside: impl Fn([f64; 3]) -> bool + Sync,
) -> Classification {
    let layout = LatticeLayout::new(kind, [0; 3], [n; 3]).unwrap();
    Classification::from_grid(LatticeGrid::from_fn(layout, |p| {
        inside(p.map(|c| c as f64))
    }))
}

#[test]
fn every_surface_edge_is_shared_by_exactly_two_faces_for_random_objects() {
    for kind in [LatticeKind::Bcc, LatticeKind::Fcc] {
        for seed in 0..6u64 {
            let cls = classification(kind, 13, |x| {
                // A hash of the point and the seed: a random object, the same every run.
                let mut h = seed.wrapping_mul(0x9E3779B97F4A7C15);
                for c in x {
                    h = (h ^ c as u64).wrapping_mul(0x100000001b3).rotate_left(29);
                }
                h % 100 < 30 + 10 * seed
            });
            let surf = object_surface(&cls);
            assert!(surf.faces > 100);
            let bad: Vec<_> = surf.edges.iter().filter(|(_, &c)| c != 2).collect();
            assert!(
                bad.is_empty(),
                "{kind} seed {seed}: {} edges not shared by two faces",
                bad.len()
            );
        }
    }
}

#[test]
fn cubic_grid_surfaces_are_not_always_closed_manifolds() {
    // The contrast the paper draws: on CC two cubes meeting along an edge give an edge
    // shared by four surface faces.
    let cls = classification(LatticeKind::Cc, 4, |x| {
        x == [1.0, 1.0, 1.0] || x == [2.0, 2.0, 1.0]
    });
    let surf = object_surface(&cls);
    assert!(surf.edges.values().any(|&c| c == 4));
}

#[test]
fn euler_characteristic_of_ball_and_torus() {
    for kind in [LatticeKind::Bcc, LatticeKind::Fcc] {
        let c = 14.0;
        let ball = classification(kind, 28, |x| {
            (x[0] - c).powi(2) + (x[1] - c).powi(2) + (x[2] - c).powi(2) <= 81.0
        });
        let torus = classification(kind, 28, |x| {
            let rho = ((x[0] - c).powi(2) + (x[1] - c).powi(2)).sqrt();
            (rho - 8.0).powi(2) + (x[2] - c).powi(2) <= 9.0
        });
        for (cls, chi) in [(ball, 2i64), (torus, 0)] {
            let s = object_surface(&cls);
            assert!(s.edges.values().all(|&c| c == 2), "{kind}");
            let euler = s.vertices.len() as i64 - s.edges.len() as i64 + s.faces as i64;
            assert_eq!(euler, chi, "{kind}");
        }
    }
}

#[test]
fn the_band_is_exactly_the_cells_touching_a_surface_face() {
    for kind in LatticeKind::ALL {
        let lattice = Lattice::new(kind, 1.0, [0.0; 3]).unwrap();
        let n = 12 * kind.coset_stride();
        let layout = LatticeLayout::new(kind, [0; 3], [n; 3]).unwrap();
        let h = lattice.unit_length();
        // A ball touching the box border on one side, so outside cells join the band.
        let grid = LatticeGrid::from_fn(layout, |p| {
            let x = p.map(|c| c as f64 * h);
            let r = ((x[0] - 4.0).powi(2) + (x[1] - 6.0).powi(2) + (x[2] - 6.0).powi(2)).sqrt();
            (0.5 + 0.5 * (5.0 - r).tanh()) as f32
        });
        let volume = LatticeVolume { lattice, grid };
        let op = MomentOperator::for_lattice(&lattice);
        let params = SurfaceParams {
            iso: 0.5,
            offset: 0.0,
            world_max: [12.0; 3],
        };
        let surface = Surface::build(&volume, &EstimatorSource::Moments(&op), &params).unwrap();
        let layout = volume.grid.layout();
        let mut expected = HashSet::new();
        for i in 0..layout.len() {
            let p = layout.point(i);
            for f in kind.faces() {
                let q = [p[0] + f[0], p[1] + f[1], p[2] + f[2]];
                if surface.is_object(p) && !surface.is_object(q) {
                    expected.insert(p);
                    expected.insert(q);
                }
            }
        }
        let band: HashSet<[i64; 3]> = surface.band().points().collect();
        assert_eq!(band, expected, "{kind}");
        assert!(
            band.iter().any(|p| p[0] < 0),
            "{kind}: no band cell outside the box"
        );
        for p in &band {
            assert!(surface.band().coefficient(*p).is_some());
        }
        // Cells outside the box are non-object, with a negative coefficient.
        for p in band.iter().filter(|p| p[0] < 0) {
            assert!(surface.distance(*p).unwrap() < 0.0, "{kind} {p:?}");
        }
        // The tracer's flags: object where the sample is (none outside the box), band
        // exactly on the band, around the box and beyond its widened edge.
        for z in -3..=n + 3 {
            for y in -3..=n + 3 {
                for x in -3..=n + 3 {
                    let p = [x, y, z];
                    if !kind.contains(p) {
                        continue;
                    }
                    let object = volume.grid.get(p).is_some_and(|&v| v >= 0.5);
                    let expected = (object, band.contains(&p));
                    assert_eq!(surface.object_and_band(p), expected, "{kind} {p:?}");
                    // The tracers' word carries the band's own slot for the cell.
                    let cell = surface.trace_cell(p);
                    assert_eq!(cell.slot(), surface.band().slot(p), "{kind} {p:?}");
                    assert_eq!(cell.is_object(), object, "{kind} {p:?}");
                }
            }
        }
    }
}
