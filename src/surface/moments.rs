//! The `moments` estimator: the moment-based 3-D edge operator of Luo, Hamitouche et al.
//! (IEEE TBME 1993) that the paper uses for its coefficients. Over a ball window of radius
//! R around a cell centre, with coordinates scaled by R and the ideal step
//! f = h + k·[n·x > l]:
//!   M1 = (M100, M010, M001) has the direction n, |M1| = kπ(1−l²)²/4,
//!   M0 = h·4π/3 + k(π/3)(2 − 3l + l³),  M'2 = nᵀM2n = h·4π/15 + k(π/15)(2 − 5l³ + 3l⁵),
//!   l = (5M'2 − M0)/(4|M1|),
//! and the edge lies at l·R from the centre along n (n points to the brighter side, so a
//! centre inside a bright object has l < 0 and the coefficient is −l·R).
//!
//! Discretely the moments are weighted sums over the lattice points of the window (a soft
//! rim of half a cube side keeps them smooth as the window moves). The 5 above is the ratio
//! of the ball's zeroth and second moments; the discrete window's own ratio replaces it so
//! that a constant h cancels exactly. The remaining bias (the window is a finite set of
//! points and real edges are not steps) is corrected, as in the 2-D original (Lyvers et al.,
//! PAMI 1989), by a table built from synthetic planar edges: l_true as a function of the
//! operator's l, averaged over directions. The synthetic edges have the profile
//! ½ + ½·tanh(s/w), w = `edge_width` (1 world unit by default, the width of the synthetic
//! volumes' edges and about that of a CT edge after resampling).
//!
//! A curved edge leaves a bias that a planar table cannot know: the bright side of a convex
//! edge fills less of the window than a plane at the same l, so the operator puts the edge
//! too far into it, by about a quarter of H·R² (H the mean curvature, (κ1 + κ2)/2). The
//! window's own second-order moments measure that curvature (the Hessian of its
//! least-squares quadratic across n over the slope along n), and the table holds, per l,
//! the l shift per unit of that measure, built from synthetic spherical edges as the planar
//! part is from planes.

use rayon::prelude::*;

use crate::geometry::{add_i, dot, length};
use crate::lattice::{Lattice, LatticeGrid, StorageWindow};

use super::estimator::Estimate;
use super::solve::solve_spd;

/// Between these shares of the window's variance explained by a quadratic, the estimate
/// passes from the step edge to the quadratic's iso crossing (see `MomentOperator::choose`):
/// a centred step gives about 0.7, a planar tanh edge as wide as the window up to 0.999
/// (where the step model with its bias table, built from such edges, is better, so the
/// blend starts above it), a ramp or a distance field all but 1.
const SMOOTH_FROM: f64 = 0.9999;
const SMOOTH_TO: f64 = 0.99999;

/// The window's curvature measure is clamped to this (window radii⁻¹): an edge bent more
/// tightly than the window is not one the operator can place.
const CURVATURE_LIMIT: f64 = 1.0;

/// The radius of the table's spherical edges, in window radii: curved enough to measure the
/// shift, flat enough to stay where it is linear in the curvature.
const TABLE_SPHERE_RADIUS: f64 = 8.0;

/// Directions the curvature gains average over, and the table entries between two measured
/// gains: a gain varies slowly with the direction and with l, and each direction costs two
/// windows.
const GAIN_DIRECTIONS: usize = 16;
const GAIN_STRIDE: usize = 2;

/// One lattice point of the window: its offset (lattice units), its position scaled by
/// 1/R (world), and its weight.
#[derive(Debug, Clone, Copy)]
struct Tap {
    offset: [i64; 3],
    x: [f64; 3],
    w: f64,
}

/// The ten moment weights of a tap: w·(1, x, y, z, xx, xy, xz, yy, yz, zz).
type Basis = [f64; 10];

fn basis(t: &Tap) -> Basis {
    let [x, y, z] = t.x;
    [1.0, x, y, z, x * x, x * y, x * z, y * y, y * z, z * z].map(|b| b * t.w)
}

/// The operator for one lattice: window taps, the discrete moment ratio and the bias table.
#[derive(Debug, Clone)]
pub struct MomentOperator {
    taps: Vec<Tap>,
    /// `basis` of each tap, in tap order.
    bases: Vec<Basis>,
    radius: f64,
    ratio: f64,
    /// Σw of the window.
    s0: f64,
    /// The inverse of the window's Gram matrix of the ten `Basis` monomials: it turns the
    /// moments into the window's weighted least-squares quadratic.
    gram_inverse: [[f64; 10]; 10],
    /// The unit edges' entries, sorted by the operator's l.
    table: Vec<TableEntry>,
    /// The width w of the edges the table is built from (world units).
    edge_width: f64,
}

/// One entry of the bias table: for planar edges 0 → 1 of the table's width at a true l,
/// averaged over directions, the operator's l, M0 and |M1|. The moments are linear in the
/// values, so an edge h → h + k has M0 = h·Σw + k·m0 and |M1| = k·m1: they give its levels.
/// And for spherical edges at that l, how far the planar correction's l lies beyond the
/// true one per unit of the window's curvature measure.
#[derive(Debug, Clone, Copy)]
struct TableEntry {
    operator_l: f64,
    true_l: f64,
    m0: f64,
    m1: f64,
    curvature_gain: f64,
}

/// The raw moments of one window.
struct Moments {
    m0: f64,
    m1: [f64; 3],
    m2: [[f64; 3]; 3],
    /// Σ w·v²: with M0 and M1 it says how much of the window a linear field explains.
    sq: f64,
}

impl MomentOperator {
    /// Window radius 1.6 cube sides, edge width 1 world unit.
    pub fn for_lattice(lattice: &Lattice) -> Self {
        Self::new(lattice, 1.6, 1.0)
    }

    /// An operator with a window of `radius_cubes` cube sides, its bias table built from
    /// edges of width `edge_width` (world units).
    pub fn new(lattice: &Lattice, radius_cubes: f64, edge_width: f64) -> Self {
        let a = lattice.spacing();
        let radius = radius_cubes * a;
        let rim = 0.5 * a;
        let reach = ((radius + rim) / lattice.unit_length()).ceil() as i64;
        let h = lattice.unit_length();
        let mut taps = Vec::new();
        for i in -reach..=reach {
            for j in -reach..=reach {
                for k in -reach..=reach {
                    let off = [i, j, k];
                    if !lattice.kind.contains(off) {
                        continue;
                    }
                    let world = off.map(|c| c as f64 * h);
                    let r = length(world);
                    let w = ((radius + rim / 2.0 - r) / rim).clamp(0.0, 1.0);
                    if w > 0.0 {
                        taps.push(Tap {
                            offset: off,
                            x: world.map(|c| c / radius),
                            w,
                        });
                    }
                }
            }
        }
        let s0: f64 = taps.iter().map(|t| t.w).sum();
        let s2: f64 = taps.iter().map(|t| t.w * t.x[0] * t.x[0]).sum();
        let mut op = MomentOperator {
            bases: taps.iter().map(basis).collect(),
            taps,
            radius,
            ratio: s0 / s2,
            s0,
            gram_inverse: [[0.0; 10]; 10],
            table: Vec::new(),
            edge_width,
        };
        op.gram_inverse = gram_inverse(&op.taps);
        op.table = op.bias_table(edge_width);
        op.add_curvature_gains(edge_width);
        op
    }

    /// The operator's l for each true l of planar edges of the given width, averaged over
    /// 64 directions spread over the sphere.
    fn bias_table(&self, edge_width: f64) -> Vec<TableEntry> {
        let dirs = fibonacci_sphere(64);
        let mut table = Vec::new();
        for step in -19..=19 {
            let l_true = step as f64 * 0.05;
            let (mut sum, mut m0, mut m1) = (0.0, 0.0, 0.0);
            let mut count = 0;
            for n in &dirs {
                let m = self.moments(|tap| {
                    let s = (dot(*n, tap.x) - l_true) * self.radius;
                    0.5 + 0.5 * (s / edge_width).tanh()
                });
                if let Some((l, _)) = self.edge(&m) {
                    sum += l;
                    m0 += m.m0;
                    m1 += length(m.m1);
                    count += 1;
                }
            }
            if count > 0 {
                let c = count as f64;
                table.push(TableEntry {
                    operator_l: sum / c,
                    true_l: l_true,
                    m0: m0 / c,
                    m1: m1 / c,
                    curvature_gain: 0.0,
                });
            }
        }
        table.sort_by(|a, b| a.operator_l.total_cmp(&b.operator_l));
        table
    }

    /// Each entry's `curvature_gain`: over `GAIN_DIRECTIONS` directions, a convex and a concave
    /// spherical edge of radius `TABLE_SPHERE_RADIUS` through the entry's true l; the gain is
    /// the difference of their planar-corrected l over that of their curvature measures
    /// (the pair cancels what is even in the curvature). Measured at every `GAIN_STRIDE`-th
    /// entry and the last, linear in the operator's l between them.
    fn add_curvature_gains(&mut self, edge_width: f64) {
        let last = self.table.len().saturating_sub(1);
        let measured: Vec<(usize, f64)> = (0..self.table.len())
            .filter(|&i| i % GAIN_STRIDE == 0 || i == last)
            .collect::<Vec<_>>()
            .par_iter()
            .map(|&i| (i, self.curvature_gain(self.table[i].true_l, edge_width)))
            .collect();
        for pair in measured.windows(2) {
            let ((i, gi), (j, gj)) = (pair[0], pair[1]);
            let (li, lj) = (self.table[i].operator_l, self.table[j].operator_l);
            for entry in &mut self.table[i..=j] {
                let f = if lj > li {
                    (entry.operator_l - li) / (lj - li)
                } else {
                    0.0
                };
                entry.curvature_gain = gi + f * (gj - gi);
            }
        }
        if let [(i, g)] = measured[..] {
            self.table[i].curvature_gain = g;
        }
    }

    /// The curvature gain of spherical edges through `l_true` (see `add_curvature_gains`).
    fn curvature_gain(&self, l_true: f64, edge_width: f64) -> f64 {
        let rho = TABLE_SPHERE_RADIUS;
        let (mut dl, mut dk) = (0.0, 0.0);
        for n in &fibonacci_sphere(GAIN_DIRECTIONS) {
            let sided = |convex: f64| {
                // The sphere's centre lies on the bright side for a convex edge.
                let c = n.map(|v| v * (l_true + convex * rho));
                let m = self.moments(|tap| {
                    let r = length([0, 1, 2].map(|i| tap.x[i] - c[i]));
                    let s = convex * (rho - r) * self.radius;
                    0.5 + 0.5 * (s / edge_width).tanh()
                });
                let (l, n) = self.edge(&m)?;
                let entry = self.corrected(l)?;
                // The level the edge's middle crosses: the iso shift's own curvature bias
                // (its levels come from the moments) counts too.
                let l = entry.true_l + self.iso_shift(&m, &entry, 0.5) / self.radius;
                Some((l, Self::curvature(&self.quadratic(&m), n)))
            };
            if let (Some(a), Some(b)) = (sided(1.0), sided(-1.0)) {
                dl += a.0 - b.0;
                dk += a.1 - b.1;
            }
        }
        if dk.abs() > 1e-12 {
            dl / dk
        } else {
            0.0
        }
    }

    /// The window's weighted least-squares quadratic, as weights of the ten `Basis`
    /// monomials: the moments are that fit's right-hand side, so it costs one 10×10 product.
    fn quadratic(&self, m: &Moments) -> [f64; 10] {
        let b = m.as_basis();
        let mut beta = [0.0; 10];
        for (row, out) in self.gram_inverse.iter().zip(beta.iter_mut()) {
            *out = row.iter().zip(&b).map(|(a, v)| a * v).sum();
        }
        beta
    }

    /// The window's curvature measure across n (the unit normal towards the bright side),
    /// in window radii⁻¹: minus the trace of its quadratic's Hessian in the plane across n,
    /// over the quadratic's slope along n. Positive where the bright side is convex. With
    /// the exact Hessian and gradient of a field whose level sets are spheres of radius r it
    /// would be 2R/r at any profile; the window's quadratic only approximates them, which
    /// the table's curvature gains calibrate.
    fn curvature(beta: &[f64; 10], n: [f64; 3]) -> f64 {
        let h = [
            [2.0 * beta[4], beta[5], beta[6]],
            [beta[5], 2.0 * beta[7], beta[8]],
            [beta[6], beta[8], 2.0 * beta[9]],
        ];
        let slope = dot([beta[1], beta[2], beta[3]], n);
        let along: f64 = (0..3)
            .map(|a| (0..3).map(|b| n[a] * h[a][b] * n[b]).sum::<f64>())
            .sum();
        let across = h[0][0] + h[1][1] + h[2][2] - along;
        let k = -across / slope;
        // Also 0 for NaN: a window without slope has no edge to bend.
        if k.is_finite() {
            k.clamp(-CURVATURE_LIMIT, CURVATURE_LIMIT)
        } else {
            0.0
        }
    }

    fn moments(&self, value: impl Fn(&Tap) -> f64) -> Moments {
        moments_of(self.taps.iter().map(value), &self.bases)
    }

    /// The operator's l and the unit normal n (towards the brighter side), or None for a
    /// window with no first moment.
    fn edge(&self, m: &Moments) -> Option<(f64, [f64; 3])> {
        let m1 = length(m.m1);
        if m1.is_nan() || m1 <= 1e-12 * m.m0.abs().max(1e-300) {
            return None;
        }
        let n = m.m1.map(|c| c / m1);
        let mut m2n = 0.0;
        for a in 0..3 {
            for b in 0..3 {
                let v = if a <= b { m.m2[a][b] } else { m.m2[b][a] };
                m2n += n[a] * v * n[b];
            }
        }
        Some(((self.ratio * m2n - m.m0) / (4.0 * m1), n))
    }

    /// The bias-corrected l for the operator's l (linear in the table; None outside it,
    /// where the edge is not inside the window).
    fn corrected(&self, l: f64) -> Option<TableEntry> {
        let t = &self.table;
        let first = t.first()?;
        let last = t.last()?;
        if l < first.operator_l || l > last.operator_l {
            return None;
        }
        let i = t
            .partition_point(|e| e.operator_l < l)
            .clamp(1, t.len() - 1);
        let (a, b) = (t[i - 1], t[i]);
        let f = if b.operator_l > a.operator_l {
            (l - a.operator_l) / (b.operator_l - a.operator_l)
        } else {
            0.0
        };
        let mix = |x: f64, y: f64| x + f * (y - x);
        Some(TableEntry {
            operator_l: l,
            true_l: mix(a.true_l, b.true_l),
            m0: mix(a.m0, b.m0),
            m1: mix(a.m1, b.m1),
            curvature_gain: mix(a.curvature_gain, b.curvature_gain),
        })
    }

    /// Where, along n from the edge's centre (world units), an edge of the table's width
    /// with the levels the moments imply crosses iso: the table locates the edge's middle,
    /// which is the iso surface only for iso halfway between the levels (at iso 0.1 on a
    /// 0 → 1 edge of width 1 the middle lies 1.1 world units off it). Clamped to three
    /// widths either way.
    fn iso_shift(&self, m: &Moments, entry: &TableEntry, iso: f64) -> f64 {
        let k = length(m.m1) / entry.m1;
        let h = (m.m0 - k * entry.m0) / self.s0;
        let y = 2.0 * (iso - h) / k - 1.0;
        if !y.is_finite() {
            return 0.0;
        }
        self.edge_width * y.clamp(-0.995, 0.995).atanh()
    }

    /// The operator over one grid of values: each tap's place in storage, per coset, so a
    /// window wholly inside the box reads its samples by one addition each.
    pub fn window<'a>(&'a self, values: &'a LatticeGrid<f32>) -> MomentWindow<'a> {
        let offsets: Vec<[i64; 3]> = self.taps.iter().map(|t| t.offset).collect();
        MomentWindow {
            op: self,
            values,
            window: StorageWindow::new(values.layout(), &offsets),
        }
    }
}

/// A `MomentOperator` over one grid of values (see `MomentOperator::window`).
pub struct MomentWindow<'a> {
    op: &'a MomentOperator,
    values: &'a LatticeGrid<f32>,
    window: StorageWindow,
}

impl MomentWindow<'_> {
    /// The estimate at lattice point p. Samples outside the box read as a value as far
    /// below iso as the window's brightest sample is above it (the box border closes the
    /// object).
    pub fn estimate(&self, p: [i64; 3], iso: f64) -> Option<Estimate> {
        let op = self.op;
        let layout = self.values.layout();
        let data = self.values.data();
        let inside = self.window.indices(layout, p);
        let interior = inside.is_some();
        let m = match inside {
            Some(indices) => moments_of(indices.map(|i| data[i] as f64), &op.bases),
            _ => {
                let at = |tap: &Tap| {
                    let q = add_i(p, tap.offset);
                    layout.index(q).map(|i| data[i] as f64)
                };
                let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for v in op.taps.iter().filter_map(at) {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
                let outside = lo.min(2.0 * iso - hi);
                op.moments(|tap| at(tap).unwrap_or(outside))
            }
        };
        // A window reaching out of the box reads made-up samples there, as far below iso as
        // the box's brightest is above it: its edge is the border, whose middle is iso.
        op.choose(&m, iso, interior)
    }
}

impl MomentOperator {
    /// The step edge (the paper's operator) or, where a smooth field explains the window,
    /// the iso crossing of the window's least-squares quadratic. A step model puts the
    /// edge of any linear ramp at the window's centre whatever the iso value (its l is 0):
    /// on distance fields, and on edges much wider than the window (finely resampled CT),
    /// it alone would find no surface at all.
    fn choose(&self, m: &Moments, iso: f64, shift_to_iso: bool) -> Option<Estimate> {
        let beta = self.quadratic(m);
        let step = self.edge(m).and_then(|(l, n)| {
            let entry = self.corrected(l)?;
            let l = entry.true_l - entry.curvature_gain * Self::curvature(&beta, n);
            Some(Estimate {
                distance: -(l * self.radius
                    + if shift_to_iso {
                        self.iso_shift(m, &entry, iso)
                    } else {
                        0.0
                    }),
                normal: n.map(|c| -c),
            })
        });
        // Blended by how smooth the window is, so that neighbouring cells on either side
        // of the threshold do not disagree (their normals come from these distances).
        let smooth = self
            .smooth_crossing(m, &beta, iso)
            .map(|(e, share)| {
                let t = ((share - SMOOTH_FROM) / (SMOOTH_TO - SMOOTH_FROM)).clamp(0.0, 1.0);
                (e, t * t * (3.0 - 2.0 * t))
            })
            .filter(|&(_, t)| t > 0.0);
        match (smooth, step) {
            (Some((a, t)), Some(b)) => {
                let n: [f64; 3] = [0, 1, 2].map(|i| t * a.normal[i] + (1.0 - t) * b.normal[i]);
                let len = length(n);
                Some(Estimate {
                    distance: t * a.distance + (1.0 - t) * b.distance,
                    normal: if len > 0.0 {
                        n.map(|c| c / len)
                    } else {
                        a.normal
                    },
                })
            }
            (Some((a, _)), None) => Some(a),
            (None, step) => step,
        }
    }

    /// The iso crossing, along its gradient at the centre, of the window's weighted
    /// least-squares quadratic when it lies inside the window, and the share of the
    /// window's variance that quadratic explains.
    fn smooth_crossing(&self, m: &Moments, beta: &[f64; 10], iso: f64) -> Option<(Estimate, f64)> {
        let b = m.as_basis();
        let mean_square = m.m0 * m.m0 / self.s0;
        let variance = m.sq - mean_square;
        let explained: f64 = beta.iter().zip(&b).map(|(x, v)| x * v).sum::<f64>() - mean_square;
        // Also false for NaN: no variance, no fit.
        if variance.is_nan() || variance <= 0.0 {
            return None;
        }
        let share = explained / variance;
        let g = [beta[1], beta[2], beta[3]];
        let slope = length(g);
        if slope.is_nan() || slope <= 0.0 {
            return None;
        }
        let n = g.map(|c| c / slope);
        // q(s·n) = β0 + |g|·s + c2·s², s in window radii.
        let c2 = beta[4] * n[0] * n[0]
            + beta[5] * n[0] * n[1]
            + beta[6] * n[0] * n[2]
            + beta[7] * n[1] * n[1]
            + beta[8] * n[1] * n[2]
            + beta[9] * n[2] * n[2];
        let s = nearest_root(c2, slope, beta[0] - iso)?;
        // n points up the field, into the object: a centre inside crosses at s < 0.
        (s.abs() <= 1.0).then(|| {
            let e = Estimate {
                distance: -s * self.radius,
                normal: n.map(|c| -c),
            };
            (e, share)
        })
    }
}

/// The root of a·s² + b·s + c nearest 0 (b > 0), stable for small a.
fn nearest_root(a: f64, b: f64, c: f64) -> Option<f64> {
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    // -2c / (b + √disc) is the root nearest 0 for b > 0, without cancellation.
    Some(-2.0 * c / (b + disc.sqrt()))
}

/// The inverse of Σ w·m·mᵀ over the taps, m their ten monomials.
fn gram_inverse(taps: &[Tap]) -> [[f64; 10]; 10] {
    let mut gram = [[0.0; 10]; 10];
    for t in taps {
        let m = basis(&Tap { w: 1.0, ..*t });
        for (row, &ma) in gram.iter_mut().zip(&m) {
            for (g, &mb) in row.iter_mut().zip(&m) {
                *g += t.w * ma * mb;
            }
        }
    }
    let mut inverse = [[0.0; 10]; 10];
    for c in 0..10 {
        let mut e = [0.0; 10];
        e[c] = 1.0;
        // The window holds far more than ten points in general position: positive definite.
        let col = solve_spd::<10>(gram, e).expect("the window's Gram matrix is positive definite");
        for (r, v) in col.iter().enumerate() {
            inverse[r][c] = *v;
        }
    }
    inverse
}

impl Moments {
    /// The ten moments in `Basis` order.
    fn as_basis(&self) -> [f64; 10] {
        let (m1, m2) = (self.m1, self.m2);
        [
            self.m0, m1[0], m1[1], m1[2], m2[0][0], m2[0][1], m2[0][2], m2[1][1], m2[1][2],
            m2[2][2],
        ]
    }
}

/// The moments of a window from its tap values and bases, in tap order.
fn moments_of(values: impl Iterator<Item = f64>, bases: &[Basis]) -> Moments {
    let mut acc = [0.0f64; 10];
    let mut sq = 0.0;
    for (v, b) in values.zip(bases) {
        for (a, w) in acc.iter_mut().zip(b) {
            *a += v * w;
        }
        sq += v * v * b[0];
    }
    let [m0, x, y, z, xx, xy, xz, yy, yz, zz] = acc;
    Moments {
        m0,
        m1: [x, y, z],
        m2: [[xx, xy, xz], [0.0, yy, yz], [0.0, 0.0, zz]],
        sq,
    }
}

/// n nearly uniform unit vectors (the Fibonacci lattice on the sphere).
fn fibonacci_sphere(n: usize) -> Vec<[f64; 3]> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            [r * phi.cos(), r * phi.sin(), z]
        })
        .collect()
}
