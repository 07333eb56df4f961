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

use crate::lattice::{Lattice, LatticeGrid};

use super::estimator::Estimate;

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
    /// The largest |offset| component of the taps, lattice units.
    reach: i64,
    radius: f64,
    ratio: f64,
    /// (operator l, true l), sorted by the operator's l.
    table: Vec<(f64, f64)>,
}

/// The raw moments of one window.
struct Moments {
    m0: f64,
    m1: [f64; 3],
    m2: [[f64; 3]; 3],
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
                    let r = norm(world);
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
            reach,
            taps,
            radius,
            ratio: s0 / s2,
            table: Vec::new(),
        };
        op.table = op.bias_table(edge_width);
        op
    }

    pub fn tap_count(&self) -> usize {
        self.taps.len()
    }

    /// The operator's l for each true l of planar edges of the given width, averaged over
    /// 64 directions spread over the sphere.
    fn bias_table(&self, edge_width: f64) -> Vec<(f64, f64)> {
        let dirs = fibonacci_sphere(64);
        let mut table = Vec::new();
        for step in -19..=19 {
            let l_true = step as f64 * 0.05;
            let mut sum = 0.0;
            let mut count = 0;
            for n in &dirs {
                let m = self.moments(|tap| {
                    let s = (dot(*n, tap.x) - l_true) * self.radius;
                    0.5 + 0.5 * (s / edge_width).tanh()
                });
                if let Some((l, _)) = self.edge(&m) {
                    sum += l;
                    count += 1;
                }
            }
            if count > 0 {
                table.push((sum / count as f64, l_true));
            }
        }
        table.sort_by(|a, b| a.0.total_cmp(&b.0));
        table
    }

    fn moments(&self, value: impl Fn(&Tap) -> f64) -> Moments {
        moments_of(self.taps.iter().map(value), &self.bases)
    }

    /// The operator's l and the unit normal n (towards the brighter side), or None for a
    /// window with no first moment.
    fn edge(&self, m: &Moments) -> Option<(f64, [f64; 3])> {
        let m1 = norm(m.m1);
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
    fn corrected(&self, l: f64) -> Option<f64> {
        let t = &self.table;
        let first = t.first()?;
        let last = t.last()?;
        if l < first.0 || l > last.0 {
            return None;
        }
        let i = t.partition_point(|e| e.0 < l).clamp(1, t.len() - 1);
        let (a, b) = (t[i - 1], t[i]);
        let f = if b.0 > a.0 {
            (l - a.0) / (b.0 - a.0)
        } else {
            0.0
        };
        Some(a.1 + f * (b.1 - a.1))
    }

    /// The operator over one grid of values: each tap's place in storage, per coset, so a
    /// window wholly inside the box reads its samples by one addition each.
    pub fn window<'a>(&'a self, values: &'a LatticeGrid<f32>) -> MomentWindow<'a> {
        let layout = values.layout();
        let offsets: Vec<[i64; 3]> = self.taps.iter().map(|t| t.offset).collect();
        let steps = (0..layout.cosets().len())
            .map(|c| {
                layout
                    .offset_steps(c, &offsets)
                    .into_iter()
                    .map(|(c2, d)| {
                        let n = layout.cosets()[c2].dims;
                        let delta = (d[2] * n[1] as i64 + d[1]) * n[0] as i64 + d[0];
                        (c2, delta as isize)
                    })
                    .collect()
            })
            .collect();
        MomentWindow {
            op: self,
            values,
            steps,
        }
    }
}

/// A `MomentOperator` over one grid of values (see `MomentOperator::window`).
pub struct MomentWindow<'a> {
    op: &'a MomentOperator,
    values: &'a LatticeGrid<f32>,
    /// Per coset of the centre: per tap, the coset it falls in and its storage offset from
    /// that coset's point at the centre's sub-grid coordinates.
    steps: Vec<Vec<(usize, isize)>>,
}

impl MomentWindow<'_> {
    /// The estimate at lattice point p. Samples outside the box read as a value as far
    /// below iso as the window's brightest sample is above it (the box border closes the
    /// object).
    pub fn estimate(&self, p: [i64; 3], iso: f64) -> Option<Estimate> {
        let op = self.op;
        let layout = self.values.layout();
        let data = self.values.data();
        let r = op.reach;
        let (lo, hi) = (layout.lo(), layout.hi());
        let interior = (0..3).all(|a| lo[a] <= p[a] - r && p[a] + r <= hi[a]);
        let m = match layout.index(p) {
            Some(i) if interior => {
                // Each tap's coset holds the point at the centre's sub-grid coordinates
                // (the window is inside the box), so its index is that point's plus a
                // constant.
                let c = layout.kind().coset_of(p);
                let cosets = layout.cosets();
                let local = i - cosets[c].base;
                let (x, rest) = (local % cosets[c].dims[0], local / cosets[c].dims[0]);
                let (y, z) = (rest % cosets[c].dims[1], rest / cosets[c].dims[1]);
                // At most four cosets (FCC); no allocation per cell.
                let mut origin = [0usize; 4];
                for (o, q) in origin.iter_mut().zip(cosets) {
                    *o = q.base + (z * q.dims[1] + y) * q.dims[0] + x;
                }
                let values = self.steps[c]
                    .iter()
                    .map(|&(c2, d)| data[(origin[c2] as isize + d) as usize] as f64);
                moments_of(values, &op.bases)
            }
            _ => {
                let at = |tap: &Tap| {
                    let q = [0, 1, 2].map(|a| p[a] + tap.offset[a]);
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
        let (l, n) = op.edge(&m)?;
        let l = op.corrected(l)?;
        Some(Estimate {
            distance: -l * op.radius,
            normal: n.map(|c| -c),
        })
    }
}

/// The moments of a window from its tap values and bases, in tap order.
fn moments_of(values: impl Iterator<Item = f64>, bases: &[Basis]) -> Moments {
    let mut acc = [0.0f64; 10];
    for (v, b) in values.zip(bases) {
        for (a, w) in acc.iter_mut().zip(b) {
            *a += v * w;
        }
    }
    let [m0, x, y, z, xx, xy, xz, yy, yz, zz] = acc;
    Moments {
        m0,
        m1: [x, y, z],
        m2: [[xx, xy, xz], [0.0, yy, yz], [0.0, 0.0, zz]],
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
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
