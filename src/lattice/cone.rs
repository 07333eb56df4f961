//! The partition of directions into cones (paper, section 5): each cone is spanned by the
//! normals A, B, C of the three Voronoi faces that meet at one vertex, and any direction in
//! it is d = a·A + b·B + c·C with a, b, c ≥ 0. CC has 8 cones, BCC 24, FCC 20.

use crate::geometry::{add_i, cross, dot};

use super::LatticeKind;

/// One direction cone: an id in 0..cone_count and its three step vectors (face neighbours).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Cone {
    pub id: u8,
    pub steps: [[i64; 3]; 3],
}

/// A direction expressed in its cone: d = Σ coeffs[i] · cone.steps[i], coeffs ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConeDecomposition {
    pub cone: Cone,
    pub coeffs: [f64; 3],
    /// The inverse of the cone's step matrix, by rows: coordinate i of v in the cone's
    /// basis is rows[i]·v. Its entries are 0, ±½ and ±1, so it is exact.
    rows: [[f64; 3]; 3],
}

impl ConeDecomposition {
    /// Coordinates of `v` in the cone's basis (`in_cone_basis` without Cramer's rule:
    /// the tracer needs them once per ray).
    #[inline]
    pub fn coordinates(&self, v: [f64; 3]) -> [f64; 3] {
        self.rows.map(|r| dot(r, v))
    }
}

/// A row with entries `x` at the given axes (the others zero).
fn row(entries: &[(usize, f64)]) -> [f64; 3] {
    let mut r = [0.0; 3];
    for &(axis, x) in entries {
        r[axis] = x;
    }
    r
}

fn sign(x: f64) -> i64 {
    // −0.0 counts as positive: one rule, and its coefficient is zero anyway.
    if x >= 0.0 {
        1
    } else {
        -1
    }
}

fn unit(axis: usize, s: i64) -> [i64; 3] {
    let mut e = [0; 3];
    e[axis] = s;
    e
}

/// Axes sorted by decreasing |d|, ties by axis index: one fixed rule. (A three-element
/// sorting network: this runs once per ray.)
fn sorted_axes(d: [f64; 3]) -> [usize; 3] {
    let m = d.map(f64::abs);
    // "i before j": larger magnitude first, the lower axis on ties.
    let before = |i: usize, j: usize| m[i] > m[j] || (m[i] == m[j] && i < j);
    let mut a = [0, 1, 2];
    if before(a[1], a[0]) {
        a.swap(0, 1);
    }
    if before(a[2], a[1]) {
        a.swap(1, 2);
    }
    if before(a[1], a[0]) {
        a.swap(0, 1);
    }
    a
}

/// The cone holding direction `d` (finite, not zero; any scale) and its coefficients.
/// Directions on a cone boundary go to one cone by fixed rules, with a zero coefficient.
/// Coefficients that rounding makes slightly negative are clamped to 0.
pub fn decompose(kind: LatticeKind, d: [f64; 3]) -> ConeDecomposition {
    let s = d.map(sign);
    let m = d.map(f64::abs);
    let (cone, coeffs, rows) = match kind {
        LatticeKind::Cc => {
            let id = ((s[0] < 0) as u8) | (((s[1] < 0) as u8) << 1) | (((s[2] < 0) as u8) << 2);
            let steps = [unit(0, s[0]), unit(1, s[1]), unit(2, s[2])];
            let rows = [0, 1, 2].map(|a| row(&[(a, s[a] as f64)]));
            (Cone { id, steps }, m, rows)
        }
        LatticeKind::Bcc => {
            let [p, q, r] = sorted_axes(d);
            let a_vec = unit(p, 2 * s[p]);
            let pq = add_i(unit(p, s[p]), unit(q, s[q]));
            let b_vec = add_i(pq, unit(r, 1));
            let c_vec = add_i(pq, unit(r, -1));
            // q is one of the two other axes: index 0 or 1 among them.
            let q_rank = if q == (p + 1) % 3 { 0 } else { 1 };
            let id = ((p * 2 + q_rank) * 4 + ((s[p] < 0) as usize) * 2 + (s[q] < 0) as usize) as u8;
            let coeffs = [
                (m[p] - m[q]) / 2.0,
                (m[q] + d[r]) / 2.0,
                (m[q] - d[r]) / 2.0,
            ];
            let (hp, hq) = (s[p] as f64 / 2.0, s[q] as f64 / 2.0);
            let rows = [
                row(&[(p, hp), (q, -hq)]),
                row(&[(q, hq), (r, 0.5)]),
                row(&[(q, hq), (r, -0.5)]),
            ];
            (
                Cone {
                    id,
                    steps: [a_vec, b_vec, c_vec],
                },
                coeffs,
                rows,
            )
        }
        LatticeKind::Fcc => {
            let [p, _, _] = sorted_axes(d);
            let (q, r) = match p {
                0 => (1, 2),
                1 => (0, 2),
                _ => (0, 1),
            };
            if m[p] >= m[q] + m[r] {
                // Axis cone: the four-face vertex ±e_p, split along one diagonal by the sign of d_r.
                let ep = unit(p, s[p]);
                let steps = [
                    add_i(ep, unit(q, 1)),
                    add_i(ep, unit(q, -1)),
                    add_i(ep, unit(r, s[r])),
                ];
                let id = (8 + p * 4 + ((s[p] < 0) as usize) * 2 + (s[r] < 0) as usize) as u8;
                let coeffs = [(m[p] - m[r] + d[q]) / 2.0, (m[p] - m[r] - d[q]) / 2.0, m[r]];
                let (hp, hr) = (s[p] as f64 / 2.0, s[r] as f64 / 2.0);
                let rows = [
                    row(&[(p, hp), (q, 0.5), (r, -hr)]),
                    row(&[(p, hp), (q, -0.5), (r, -hr)]),
                    row(&[(r, s[r] as f64)]),
                ];
                (Cone { id, steps }, coeffs, rows)
            } else {
                let steps = [[s[0], s[1], 0], [s[0], 0, s[2]], [0, s[1], s[2]]];
                let id = ((s[0] < 0) as u8) | (((s[1] < 0) as u8) << 1) | (((s[2] < 0) as u8) << 2);
                let coeffs = [
                    (m[0] + m[1] - m[2]) / 2.0,
                    (m[0] - m[1] + m[2]) / 2.0,
                    (-m[0] + m[1] + m[2]) / 2.0,
                ];
                let h = s.map(|c| c as f64 / 2.0);
                let rows = [
                    [h[0], h[1], -h[2]],
                    [h[0], -h[1], h[2]],
                    [-h[0], h[1], h[2]],
                ];
                (Cone { id, steps }, coeffs, rows)
            }
        }
    };
    ConeDecomposition {
        cone,
        coeffs: coeffs.map(|c| c.max(0.0)),
        rows,
    }
}

/// The same decomposition for an integer direction, with exact integer coefficients
/// (they exist because each cone's three vectors generate the whole lattice).
/// `d` must be a lattice vector; returns the cone and (n_A, n_B, n_C) ≥ 0.
pub fn decompose_integer(kind: LatticeKind, d: [i64; 3]) -> (Cone, [i64; 3]) {
    let cone = decompose(kind, d.map(|c| c as f64)).cone;
    let n = solve_integer(cone.steps, d);
    (cone, n)
}

/// Solves Σ n_i · steps[i] = d exactly by Cramer's rule (|det| is 1, 4 or 2).
fn solve_integer(steps: [[i64; 3]; 3], d: [i64; 3]) -> [i64; 3] {
    let det3 = |a: [i64; 3], b: [i64; 3], c: [i64; 3]| {
        a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0])
    };
    let [a, b, c] = steps;
    let det = det3(a, b, c);
    [
        det3(d, b, c) / det,
        det3(a, d, c) / det,
        det3(a, b, d) / det,
    ]
}

/// Continuous coordinates of `v` in a cone's basis (Cramer's rule in f64).
pub fn in_cone_basis(steps: [[i64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    let f = |a: [i64; 3]| a.map(|c| c as f64);
    let det3 = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| dot(a, cross(b, c));
    let (a, b, c) = (f(steps[0]), f(steps[1]), f(steps[2]));
    let det = det3(a, b, c);
    [
        det3(v, b, c) / det,
        det3(a, v, c) / det,
        det3(a, b, v) / det,
    ]
}
