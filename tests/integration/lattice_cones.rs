//! Direction cones (paper, section 5) and the nearest lattice point.

use crate::support::lattice::*;
use latticeray::lattice::{decompose, in_cone_basis, nearest, Cone, LatticeKind};
use proptest::prelude::*;
use std::collections::BTreeMap;

fn rebuild(c: Cone, coeffs: [f64; 3]) -> [f64; 3] {
    let mut v = [0.0; 3];
    for (s, k) in c.steps.iter().zip(coeffs) {
        for a in 0..3 {
            v[a] += k * s[a] as f64;
        }
    }
    v
}

fn direction() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-1.0f64..1.0).prop_filter("non-zero", |d| norm(*d) > 1e-6)
}

/// Every cone of a lattice, found by decomposing a dense set of directions.
fn all_cones(kind: LatticeKind) -> BTreeMap<u8, Cone> {
    let mut cones = BTreeMap::new();
    let n = 24;
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                let d = [i as f64 + 0.123, j as f64 - 0.071, k as f64 + 0.037];
                let c = decompose(kind, d).cone;
                cones.insert(c.id, c);
            }
        }
    }
    cones
}

#[test]
fn every_cone_is_reached_and_ids_name_one_basis() {
    for kind in LatticeKind::ALL {
        let cones = all_cones(kind);
        assert_eq!(cones.len(), kind.cone_count(), "{kind}");
        assert!(cones.keys().all(|&id| (id as usize) < kind.cone_count()));
        // Distinct ids have distinct bases.
        let bases: std::collections::BTreeSet<_> = cones.values().map(|c| c.steps).collect();
        assert_eq!(bases.len(), cones.len());
    }
}

#[test]
fn cone_vectors_are_faces_meeting_at_one_voronoi_vertex() {
    for kind in LatticeKind::ALL {
        for c in all_cones(kind).values() {
            for s in c.steps {
                assert!(
                    kind.faces().contains(&s),
                    "{kind}: {s:?} is not a face normal"
                );
            }
            // The vertex v with v·n = |n|²/2 for the three faces is equidistant from the
            // origin and the three neighbours, and no lattice point is closer.
            let rhs = c
                .steps
                .map(|s| (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]) as f64 / 2.0);
            let m = c.steps.map(f);
            let det = |a: [f64; 3], b: [f64; 3], cc: [f64; 3]| {
                a[0] * (b[1] * cc[2] - b[2] * cc[1]) - a[1] * (b[0] * cc[2] - b[2] * cc[0])
                    + a[2] * (b[0] * cc[1] - b[1] * cc[0])
            };
            // Rows are the normals: solve M v = rhs by Cramer on columns.
            let col = |i: usize| [m[0][i], m[1][i], m[2][i]];
            let dm = det(col(0), col(1), col(2));
            let v = [
                det(rhs, col(1), col(2)) / dm,
                det(col(0), rhs, col(2)) / dm,
                det(col(0), col(1), rhs) / dm,
            ];
            let r2 = dot(v, v);
            assert!(
                (min_dist2(kind, v) - r2).abs() < 1e-12,
                "{kind}: {v:?} is no vertex"
            );
        }
    }
}

#[test]
fn generic_directions_lie_in_exactly_one_cone() {
    for kind in LatticeKind::ALL {
        let cones = all_cones(kind);
        let mut rng = 0x9e3779b97f4a7c15u64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..5000 {
            let d = [next(), next(), next()];
            let holding: Vec<u8> = cones
                .values()
                .filter(|c| in_cone_basis(c.steps, d).iter().all(|&x| x > 1e-9))
                .map(|c| c.id)
                .collect();
            assert_eq!(holding, vec![decompose(kind, d).cone.id], "{kind} {d:?}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4000))]

    #[test]
    fn coefficients_are_non_negative_and_rebuild_the_direction(d in direction()) {
        for kind in LatticeKind::ALL {
            let dec = decompose(kind, d);
            prop_assert!(dec.coeffs.iter().all(|&c| c >= 0.0));
            let r = rebuild(dec.cone, dec.coeffs);
            prop_assert!(norm(sub(r, d)) <= 1e-12 * norm(d), "{} {:?} -> {:?}", kind, d, r);
        }
    }

    /// The decomposition's inverse rows give any vector's coordinates in its cone's
    /// basis, as Cramer's rule does.
    #[test]
    fn cone_coordinates_agree_with_cramers_rule(d in direction(), v in prop::array::uniform3(-5.0f64..5.0)) {
        for kind in LatticeKind::ALL {
            let dec = decompose(kind, d);
            let (a, b) = (dec.coordinates(v), in_cone_basis(dec.cone.steps, v));
            prop_assert!(norm(sub(a, b)) <= 1e-12 * (1.0 + norm(v)), "{} {:?}: {:?} vs {:?}", kind, v, a, b);
        }
    }

    #[test]
    fn nearest_point_is_a_closest_lattice_point(x in prop::array::uniform3(-50.0f64..50.0)) {
        for kind in LatticeKind::ALL {
            let p = nearest(kind, x);
            prop_assert!(kind.contains(p));
            prop_assert!(dist2(x, f(p)) <= min_dist2(kind, x) + 1e-9);
        }
    }

    /// Points exactly on faces, edges and vertices (half-integer and quarter-integer
    /// coordinates) still get a closest point, and the same one every time.
    #[test]
    fn nearest_point_on_cell_boundaries(q in prop::array::uniform3(-80i32..80)) {
        let x = q.map(|c| c as f64 / 4.0);
        for kind in LatticeKind::ALL {
            let p = nearest(kind, x);
            prop_assert!(kind.contains(p));
            prop_assert!(dist2(x, f(p)) <= min_dist2(kind, x) + 1e-12);
            prop_assert_eq!(p, nearest(kind, x));
        }
    }
}

#[test]
fn degenerate_directions_get_a_cone_with_zero_coefficients() {
    let mut dirs: Vec<[f64; 3]> = Vec::new();
    for kind in LatticeKind::ALL {
        for n in kind.faces() {
            dirs.push(f(*n));
        }
    }
    for a in [0.0, -0.0, 1.0, -1.0, 0.5, 1e-30, -1e-30, 5e-324, -5e-324] {
        for b in [0.0, -0.0, 1.0, -1.0, 0.5] {
            dirs.push([1.0, a, b]);
            dirs.push([a, -1.0, b]);
            dirs.push([b, a, 1.0]);
            dirs.push([1.0, 1.0, a]); // BCC cone boundary |d_p| = |d_q|
            dirs.push([1.0, 0.5, 0.5 + a]); // FCC octant / axis boundary
        }
    }
    for kind in LatticeKind::ALL {
        for &d in &dirs {
            let dec = decompose(kind, d);
            assert!(
                dec.coeffs.iter().all(|c| *c >= 0.0 && c.is_finite()),
                "{kind} {d:?}"
            );
            let r = rebuild(dec.cone, dec.coeffs);
            assert!(norm(sub(r, d)) <= 1e-12 * norm(d), "{kind} {d:?} -> {r:?}");
        }
    }
}

/// An independent BCC rule: round to the nearest even and the nearest odd point, keep the
/// nearer, the even one on a tie. `nearest`, which takes both from floor(x), must pick the
/// same point, ties included.
fn bcc_by_two_roundings(x: [f64; 3]) -> [i64; 3] {
    let up = |v: f64| {
        let fl = v.floor();
        if v - fl >= 0.5 {
            fl + 1.0
        } else {
            fl
        }
    };
    let even = x.map(|c| 2.0 * up(c / 2.0));
    let odd = x.map(|c| 2.0 * up((c - 1.0) / 2.0) + 1.0);
    let d = |p: [f64; 3]| (0..3).map(|a| (x[a] - p[a]).powi(2)).sum::<f64>();
    let p = if d(even) <= d(odd) { even } else { odd };
    p.map(|c| c as i64)
}

proptest! {
    #[test]
    fn bcc_nearest_keeps_its_tie_rule(q in prop::array::uniform3(-400i32..400), fine in any::<bool>()) {
        // Quarter-integer points sit on faces, edges and vertices; the others are generic.
        let x = q.map(|c| if fine { c as f64 / 7.3 } else { c as f64 / 4.0 });
        prop_assert_eq!(nearest(LatticeKind::Bcc, x), bcc_by_two_roundings(x), "{:?}", x);
    }
}
