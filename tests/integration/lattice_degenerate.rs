//! Degenerate input for both tracers: axis-aligned and boundary directions, zero and
//! subnormal components, origins on faces, edges and vertices, far away and negative,
//! and invalid input that must be an error rather than a panic or an endless loop.

use crate::support::lattice::*;
use latticeray::lattice::{
    decompose, trace_segment, CellWalk, DiscreteLine, Lattice, LatticeError, LatticeKind,
    TracePoint, Tracer, MAX_COORD,
};

/// Voronoi vertices of the cell of the origin (LATTICE_NOTES.md), lattice units.
fn voronoi_vertices(kind: LatticeKind) -> Vec<[f64; 3]> {
    let mut v = Vec::new();
    let signs = [-1.0, 1.0];
    match kind {
        LatticeKind::Cc => {
            for a in signs {
                for b in signs {
                    for c in signs {
                        v.push([a / 2.0, b / 2.0, c / 2.0]);
                    }
                }
            }
        }
        LatticeKind::Bcc => {
            for p in 0..3 {
                for q in 0..3 {
                    if p == q {
                        continue;
                    }
                    for a in signs {
                        for b in signs {
                            let mut x = [0.0; 3];
                            x[p] = a;
                            x[q] = b / 2.0;
                            v.push(x);
                        }
                    }
                }
            }
        }
        LatticeKind::Fcc => {
            for a in signs {
                for b in signs {
                    for c in signs {
                        v.push([a / 2.0, b / 2.0, c / 2.0]);
                    }
                }
                for p in 0..3 {
                    let mut x = [0.0; 3];
                    x[p] = a;
                    v.push(x);
                }
            }
        }
    }
    v
}

/// Origins on every kind of cell boundary, around a few lattice points.
fn boundary_origins(kind: LatticeKind) -> Vec<[f64; 3]> {
    let verts = voronoi_vertices(kind);
    let edge = verts
        .iter()
        .flat_map(|a| verts.iter().map(move |b| dist2(*a, *b)))
        .filter(|&d| d > 1e-12)
        .fold(f64::INFINITY, f64::min);
    let mut out: Vec<[f64; 3]> = vec![[0.0; 3]];
    out.extend(verts.iter().copied());
    for a in &verts {
        for b in &verts {
            if (dist2(*a, *b) - edge).abs() < 1e-12 {
                out.push([
                    (a[0] + b[0]) / 2.0,
                    (a[1] + b[1]) / 2.0,
                    (a[2] + b[2]) / 2.0,
                ]);
            }
        }
    }
    for n in kind.faces() {
        out.push(f(*n).map(|c| c / 2.0)); // face centres
    }
    let shifts = [[0.0; 3], [-6.0, 4.0, -10.0], [1.0e6, -1.0e6, 1.0e6]];
    let mut all = Vec::new();
    for s in shifts {
        for o in &out {
            all.push([o[0] + s[0], o[1] + s[1], o[2] + s[2]]);
        }
    }
    all
}

fn degenerate_directions(kind: LatticeKind) -> Vec<[f64; 3]> {
    let mut dirs: Vec<[f64; 3]> = kind.faces().iter().map(|n| f(*n)).collect();
    // Cone vectors of every lattice (they include the other lattices' boundary directions).
    for k in LatticeKind::ALL {
        for n in k.faces() {
            dirs.push(f(*n));
        }
    }
    for tiny in [0.0, -0.0, 1e-30, -1e-30, 5e-324, -5e-324, 1e-300] {
        dirs.push([1.0, tiny, tiny]);
        dirs.push([tiny, -1.0, tiny]);
        dirs.push([-0.0, tiny, 1.0]);
        dirs.push([1.0, 1.0, tiny]); // BCC cone boundary |d_p| = |d_q|
        dirs.push([1.0, -1.0, 1.0 + tiny]); // hexagon normal, BCC boundary
        dirs.push([2.0, 1.0, 1.0 + tiny]); // FCC octant/axis boundary
        dirs.push([tiny.abs().max(1e-300); 3]); // all tiny (12/m stays finite)
    }
    dirs.retain(|d| d.iter().any(|&c| c != 0.0));
    dirs
}

fn check(kind: LatticeKind, o: [f64; 3], d: [f64; 3], pts: &[TracePoint], walk: bool) {
    assert!(!pts.is_empty());
    assert!(
        cell_holds(kind, pts[0].point, o, 1e-9),
        "{kind} {o:?} {d:?}"
    );
    let mut seen = std::collections::HashSet::new();
    for w in pts.windows(2) {
        assert!(
            is_face_step(kind, w[0].point, w[1].point),
            "{kind} {o:?} {d:?}"
        );
    }
    for p in pts {
        assert!(
            seen.insert(p.point),
            "{kind} {o:?} {d:?}: {:?} repeats",
            p.point
        );
        assert!(p.t.is_finite());
    }
    // Both reach the far end of a segment of 12 lattice units.
    let m = d.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    let end = [0, 1, 2].map(|a| o[a] + d[a] / m * 12.0);
    let last = pts[pts.len() - 1].point;
    if walk {
        assert!(
            cell_holds(kind, last, end, 1e-9),
            "{kind} {o:?} {d:?}: {last:?}"
        );
    } else {
        assert!(
            dist2(f(last), end).sqrt() < 4.0,
            "{kind} {o:?} {d:?}: {last:?}"
        );
    }
}

#[test]
fn both_tracers_handle_boundary_origins_and_directions() {
    let mut cases = 0;
    for kind in LatticeKind::ALL {
        for o in boundary_origins(kind) {
            for d in degenerate_directions(kind) {
                let m = d.iter().fold(0.0f64, |m, c| m.max(c.abs()));
                let t1 = 12.0 / m;
                let mut line = DiscreteLine::new(kind, o, d, 0.0, t1).unwrap();
                let pts: Vec<_> = line.by_ref().collect();
                assert!(
                    line.steps() < line.max_steps(),
                    "{kind}: line hit its bound"
                );
                check(kind, o, d, &pts, false);
                let mut walk = CellWalk::new(kind, o, d, 0.0, t1).unwrap();
                let pts: Vec<_> = walk.by_ref().collect();
                assert!(
                    walk.steps() < walk.max_steps(),
                    "{kind}: walk hit its bound"
                );
                check(kind, o, d, &pts, true);
                cases += 1;
            }
        }
    }
    assert!(cases > 3000, "{cases}");
}

#[test]
fn zero_coefficients_drop_their_step() {
    // Along a face normal only that one step is taken.
    for kind in LatticeKind::ALL {
        for n in kind.faces() {
            let pts: Vec<_> = DiscreteLine::new(kind, [0.0; 3], f(*n), 0.0, 5.0)
                .unwrap()
                .collect();
            assert_eq!(pts.len(), 6, "{kind} {n:?}");
            for (i, p) in pts.iter().enumerate() {
                assert_eq!(p.point, n.map(|c| c * i as i64));
            }
            let dec = decompose(kind, f(*n));
            assert_eq!(dec.coeffs.iter().filter(|&&c| c == 0.0).count(), 2);
        }
    }
}

#[test]
fn invalid_input_is_an_error() {
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    for kind in LatticeKind::ALL {
        let err = DiscreteLine::new(kind, [0.0; 3], [0.0, -0.0, 0.0], 0.0, 1.0).unwrap_err();
        assert_eq!(err, LatticeError::ZeroDirection);
        assert!(CellWalk::new(kind, [0.0; 3], [0.0; 3], 0.0, 1.0).is_err());
        for bad in [[nan, 0.0, 0.0], [0.0, inf, 0.0], [0.0, 0.0, -inf]] {
            assert!(matches!(
                DiscreteLine::new(kind, bad, [1.0, 0.0, 0.0], 0.0, 1.0),
                Err(LatticeError::NotFinite { .. })
            ));
            assert!(matches!(
                CellWalk::new(kind, [0.0; 3], bad, 0.0, 1.0),
                Err(LatticeError::NotFinite { .. })
            ));
            assert!(trace_segment(kind, bad, [1.0; 3], Tracer::Line).is_err());
            assert!(trace_segment(kind, [1.0; 3], bad, Tracer::Walk).is_err());
        }
        assert!(DiscreteLine::new(kind, [0.0; 3], [1.0; 3], nan, 1.0).is_err());
        assert!(CellWalk::new(kind, [0.0; 3], [1.0; 3], 0.0, nan).is_err());
        let far = [2.0 * MAX_COORD, 0.0, 0.0];
        assert!(matches!(
            CellWalk::new(kind, far, [1.0; 3], 0.0, 1.0),
            Err(LatticeError::OutOfRange(..))
        ));
        assert!(matches!(
            trace_segment(kind, [1.5; 3], [1.5; 3], Tracer::Line),
            Err(LatticeError::ZeroLength(_))
        ));
        // A long segment is refused, not traced for minutes.
        assert!(matches!(
            trace_segment(kind, [0.0; 3], [1.0e8, 3.0e7, 0.0], Tracer::Line),
            Err(LatticeError::TooLong { .. })
        ));
    }
    assert!(Lattice::new(LatticeKind::Bcc, 0.0, [0.0; 3]).is_err());
    assert!(Lattice::new(LatticeKind::Bcc, nan, [0.0; 3]).is_err());
    assert!(Lattice::new(LatticeKind::Bcc, 1.0, [inf, 0.0, 0.0]).is_err());
}

#[test]
fn an_open_ended_ray_is_bounded() {
    // t1 = ∞: the tracers still stop, at their hard bound.
    for kind in LatticeKind::ALL {
        let mut line = DiscreteLine::new(kind, [0.5; 3], [1.0, 0.3, 0.2], 0.0, f64::INFINITY)
            .unwrap()
            .take(1000);
        assert!(line.by_ref().count() == 1000);
    }
}
