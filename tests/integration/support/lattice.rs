//! Reference computations shared by the lattice tests: brute force, no cleverness.

use latticeray::lattice::LatticeKind;

pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

pub fn f(p: [i64; 3]) -> [f64; 3] {
    p.map(|c| c as f64)
}

pub fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = sub(a, b);
    dot(d, d)
}

/// All lattice points within `r` lattice units (per axis) of x.
pub fn points_near(kind: LatticeKind, x: [f64; 3], r: i64) -> Vec<[i64; 3]> {
    let c = x.map(|v| v.floor() as i64);
    let mut out = Vec::new();
    for i in -r..=r {
        for j in -r..=r {
            for k in -r..=r {
                let p = [c[0] + i, c[1] + j, c[2] + k];
                if kind.contains(p) {
                    out.push(p);
                }
            }
        }
    }
    out
}

/// Squared distance from x to the nearest lattice point, by brute force.
pub fn min_dist2(kind: LatticeKind, x: [f64; 3]) -> f64 {
    points_near(kind, x, 3)
        .into_iter()
        .map(|p| dist2(x, f(p)))
        .fold(f64::INFINITY, f64::min)
}

/// Whether the Voronoi cell of p holds x (up to a relative tolerance for ties).
pub fn cell_holds(kind: LatticeKind, p: [i64; 3], x: [f64; 3], tol: f64) -> bool {
    dist2(x, f(p)) <= min_dist2(kind, x) + tol * (1.0 + dot(x, x).sqrt())
}

/// Distance from x to the infinite line o + t·d.
pub fn dist_to_line(x: [f64; 3], o: [f64; 3], d: [f64; 3]) -> f64 {
    let v = sub(x, o);
    let t = dot(v, d) / dot(d, d);
    norm(sub(v, d.map(|c| c * t)))
}

/// The parameter interval in which o + t·d lies in the Voronoi cell of p (half-space
/// clipping against every face), or None.
pub fn cell_interval(
    kind: LatticeKind,
    p: [i64; 3],
    o: [f64; 3],
    d: [f64; 3],
) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for &n in kind.faces() {
        let nf = f(n);
        // x·n ≤ p·n + |n|²/2
        let rhs = dot(f(p), nf) + dot(nf, nf) / 2.0 - dot(o, nf);
        let nd = dot(d, nf);
        if nd.abs() < 1e-300 {
            if rhs < 0.0 {
                return None;
            }
        } else if nd > 0.0 {
            hi = hi.min(rhs / nd);
        } else {
            lo = lo.max(rhs / nd);
        }
    }
    (lo < hi).then_some((lo, hi))
}

/// The exact cell walk by brute force: every cell the segment o + t·d, t ∈ [0, 1], passes
/// through for a positive length, in order.
pub fn brute_walk(kind: LatticeKind, o: [f64; 3], d: [f64; 3]) -> Vec<[i64; 3]> {
    let lo = [0, 1, 2].map(|a| o[a].min(o[a] + d[a]).floor() as i64 - 3);
    let hi = [0, 1, 2].map(|a| o[a].max(o[a] + d[a]).ceil() as i64 + 3);
    let mut cells = Vec::new();
    for i in lo[0]..=hi[0] {
        for j in lo[1]..=hi[1] {
            for k in lo[2]..=hi[2] {
                let p = [i, j, k];
                if !kind.contains(p) {
                    continue;
                }
                if let Some((a, b)) = cell_interval(kind, p, o, d) {
                    let (a, b) = (a.max(0.0), b.min(1.0));
                    if b - a > 1e-9 {
                        cells.push((a, p));
                    }
                }
            }
        }
    }
    cells.sort_by(|x, y| x.0.total_cmp(&y.0));
    cells.into_iter().map(|c| c.1).collect()
}

pub fn is_face_step(kind: LatticeKind, a: [i64; 3], b: [i64; 3]) -> bool {
    let s = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    kind.faces().contains(&s)
}
