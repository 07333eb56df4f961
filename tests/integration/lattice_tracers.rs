//! The paper's discrete line and the exact cell walk: connectivity, closeness, end points,
//! and agreement of the walk with a brute-force reference.

use crate::support::lattice::*;
use latticeray::lattice::{
    decompose_integer, nearest, trace_segment, CellWalk, DiscreteLine, LatticeKind, SegmentLine,
    TracePoint, Tracer,
};
use proptest::prelude::*;
use std::collections::HashSet;

/// Largest distance, in cube sides, from a point of the paper's line to the real line,
/// for a line between two lattice points. Measured over 10^5 random segments
/// (`measure_closeness_bounds`): CC 0.866 (= √3/2, exact: each axis rounds to ½), BCC 0.707,
/// FCC 0.612 cube sides, as LATTICE_NOTES.md says.
fn segment_bound(kind: LatticeKind) -> f64 {
    match kind {
        LatticeKind::Cc => 0.867,
        LatticeKind::Bcc => 0.71,
        LatticeKind::Fcc => 0.615,
    }
}

/// The same for a ray from a real origin (the renderer's case): the start offset inside
/// the cell adds to the rounding in the cone basis. Measured over 10^5 random rays: CC 0.865,
/// BCC 0.828, FCC 0.820 cube sides; asserted with a margin.
const RAY_BOUND: f64 = 0.9;

/// Lattice units per cube side.
fn stride(kind: LatticeKind) -> f64 {
    kind.coset_stride() as f64
}

fn check_path(kind: LatticeKind, pts: &[TracePoint]) -> Result<(), TestCaseError> {
    let mut seen = HashSet::new();
    for w in pts.windows(2) {
        prop_assert!(
            is_face_step(kind, w[0].point, w[1].point),
            "{kind}: {:?}",
            w
        );
        prop_assert!(w[1].t >= w[0].t - 1e-9, "{kind}: t decreases {:?}", w);
    }
    for p in pts {
        prop_assert!(kind.contains(p.point));
        prop_assert!(seen.insert(p.point), "{kind}: {:?} repeats", p.point);
    }
    Ok(())
}

fn position() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-30.0f64..30.0)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn line_along_a_ray_is_connected_close_and_starts_in_the_origin_cell(
        o in position(), d in prop::array::uniform3(-1.0f64..1.0), len in 0.0f64..40.0
    ) {
        prop_assume!(norm(d) > 1e-3);
        for kind in LatticeKind::ALL {
            let pts: Vec<_> = DiscreteLine::new(kind, o, d, 0.0, len).unwrap().collect();
            prop_assert!(cell_holds(kind, pts[0].point, o, 1e-9));
            check_path(kind, &pts)?;
            let bound = RAY_BOUND * stride(kind);
            for p in &pts {
                prop_assert!(dist_to_line(f(p.point), o, d) <= bound, "{kind}: {:?}", p);
                prop_assert!(p.t <= len + 1e-9);
            }
            // It goes the whole way: the last point is within the bound of the end point.
            let end = [o[0] + len * d[0], o[1] + len * d[1], o[2] + len * d[2]];
            let last = f(pts[pts.len() - 1].point);
            prop_assert!(norm(sub(last, end)) <= 2.0 * bound + 2.0, "{kind}");
        }
    }

    #[test]
    fn segment_line_ends_at_q_with_the_cone_step_counts(a in position(), b in position()) {
        for kind in LatticeKind::ALL {
            let (p, q) = (nearest(kind, a), nearest(kind, b));
            let pts: Vec<_> = SegmentLine::new(kind, p, q).unwrap().collect();
            prop_assert_eq!(pts[0].point, p);
            prop_assert_eq!(pts[pts.len() - 1].point, q);
            let (_, n) = decompose_integer(kind, [q[0] - p[0], q[1] - p[1], q[2] - p[2]]);
            prop_assert!(n.iter().all(|&c| c >= 0));
            prop_assert_eq!(pts.len() as i64 - 1, n.iter().sum::<i64>());
            check_path(kind, &pts)?;
            if p != q {
                let d = sub(f(q), f(p));
                for x in &pts {
                    let e = dist_to_line(f(x.point), f(p), d) / stride(kind);
                    prop_assert!(e <= segment_bound(kind), "{kind}: {e}");
                }
            }
        }
    }

    #[test]
    fn walk_cells_hold_the_ray_and_end_in_the_end_cell(
        o in position(), d in prop::array::uniform3(-20.0f64..20.0)
    ) {
        prop_assume!(norm(d) > 1e-3);
        for kind in LatticeKind::ALL {
            let pts: Vec<_> = CellWalk::new(kind, o, d, 0.0, 1.0).unwrap().collect();
            check_path(kind, &pts)?;
            for p in &pts {
                // The ray enters the cell at t: the point there is in the cell.
                let x = [o[0] + p.t * d[0], o[1] + p.t * d[1], o[2] + p.t * d[2]];
                prop_assert!(cell_holds(kind, p.point, x, 1e-9), "{kind}: {:?}", p);
            }
            let end = [o[0] + d[0], o[1] + d[1], o[2] + d[2]];
            prop_assert!(cell_holds(kind, pts[pts.len() - 1].point, end, 1e-9));
        }
    }

    #[test]
    fn walk_equals_brute_force_on_short_segments(
        o in prop::array::uniform3(-4.0f64..4.0), d in prop::array::uniform3(-6.0f64..6.0)
    ) {
        prop_assume!(norm(d) > 1e-3);
        for kind in LatticeKind::ALL {
            let walk: Vec<_> = CellWalk::new(kind, o, d, 0.0, 1.0).unwrap().map(|p| p.point).collect();
            prop_assert_eq!(walk, brute_walk(kind, o, d), "{}", kind);
        }
    }
}

#[test]
fn trace_segment_uses_the_paper_line_or_the_walk() {
    for kind in LatticeKind::ALL {
        let (a, b) = ([0.3, -1.2, 2.6], [9.7, 4.1, -3.3]);
        let line = trace_segment(kind, a, b, Tracer::Line).unwrap();
        let walk = trace_segment(kind, a, b, Tracer::Walk).unwrap();
        assert_eq!(line[0].point, nearest(kind, a));
        assert_eq!(line.last().unwrap().point, nearest(kind, b));
        assert_eq!(walk[0].point, nearest(kind, a));
        assert!(cell_holds(kind, walk.last().unwrap().point, b, 1e-12));
        // The walk visits every cell the segment crosses, the line only a connected subset.
        assert!(walk.len() >= line.len(), "{kind}");
    }
}

/// Measures the closeness figures quoted in `segment_bound` and `ray_bound`:
/// `cargo test --test integration measure_closeness_bounds -- --ignored --nocapture`.
#[test]
#[ignore = "measurement, prints the figures behind the bounds"]
fn measure_closeness_bounds() {
    let mut rng = 0x2545f4914f6cdd1du64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for kind in LatticeKind::ALL {
        let (mut seg, mut ray) = (0.0f64, 0.0f64);
        for _ in 0..100_000 {
            let a = [next() * 30.0, next() * 30.0, next() * 30.0];
            let b = [next() * 30.0, next() * 30.0, next() * 30.0];
            let (p, q) = (nearest(kind, a), nearest(kind, b));
            if p != q {
                let d = sub(f(q), f(p));
                for x in SegmentLine::new(kind, p, q).unwrap() {
                    seg = seg.max(dist_to_line(f(x.point), f(p), d) / stride(kind));
                }
            }
            let d = sub(b, a);
            for x in DiscreteLine::new(kind, a, d, 0.0, 1.0).unwrap() {
                ray = ray.max(dist_to_line(f(x.point), a, d) / stride(kind));
            }
        }
        println!("{kind}: segment line {seg:.3}, ray line {ray:.3} cube sides");
    }
}
