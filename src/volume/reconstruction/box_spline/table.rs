//! A box spline as a table of polynomial pieces, one per cell of its knot-plane
//! arrangement, built at start-up from its definition: the three-direction box spline is
//! the indicator of a parallelepiped over its volume, and every further direction ξ is a
//! convolution with a segment, M_{Ξ∪ξ}(x) = ∫₀¹ M_Ξ(x − tξ) dt, integrated exactly (Gauss–
//! Legendre between the knot planes the segment crosses, where the integrand is one
//! polynomial) at points spread over each cell, and fitted there by the polynomial of one
//! degree more. The fit's residual checks that each piece is that polynomial.

use super::arrangement::{families, Family, KeyBox};
use super::polynomial::{exponents, Polynomial};

/// Marks a cell where the box spline is 0.
const EMPTY: u32 = u32::MAX;

/// Four-point Gauss–Legendre on [0, 1]: exact for polynomials of degree ≤ 7.
const GAUSS: [(f64, f64); 4] = [
    (0.069_431_844_202_973_71, 0.173_927_422_568_726_93),
    (0.330_009_478_207_571_87, 0.326_072_577_431_273_07),
    (0.669_990_521_792_428_1, 0.326_072_577_431_273_07),
    (0.930_568_155_797_026_3, 0.173_927_422_568_726_93),
];

/// A fit whose residual exceeds this (relative to the cell's largest value) means the
/// cell is not one polynomial of the degree: the table would be wrong.
const FIT_TOLERANCE: f64 = 1e-9;

/// The uncentred box spline M_Ξ (support Ξ·[0,1]ⁿ) as polynomial pieces per cell, scaled
/// so that its shifts over the lattice sum to 1.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct BoxSplineTable {
    pub directions: Vec<[i64; 3]>,
    pub degree: usize,
    pub exps: Vec<[usize; 3]>,
    pub keys: KeyBox,
    /// Per dense key, its piece in `pieces` or `EMPTY`.
    cell_piece: Vec<u32>,
    pub pieces: Vec<Polynomial>,
    /// Largest fit residual over all pieces of the last stage.
    pub fit_residual: f64,
}

/// The box [lo, hi] holding the support Ξ·[0,1]ⁿ.
pub(super) fn support_box(directions: &[[i64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [0.0; 3];
    let mut hi = [0.0; 3];
    for d in directions {
        for a in 0..3 {
            lo[a] += (d[a].min(0)) as f64;
            hi[a] += (d[a].max(0)) as f64;
        }
    }
    (lo, hi)
}

fn det(a: [i64; 3], b: [i64; 3], c: [i64; 3]) -> i64 {
    a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
        + a[2] * (b[0] * c[1] - b[1] * c[0])
}

/// Points spread evenly over a box (the additive recurrence of the plastic number's
/// powers, a low-discrepancy sequence in 3-D).
fn spread(lo: [f64; 3], hi: [f64; 3], count: usize) -> impl Iterator<Item = [f64; 3]> {
    const G: f64 = 1.220_744_084_605_759_5;
    let alpha = [1.0 / G, 1.0 / (G * G), 1.0 / (G * G * G)];
    (0..count).map(move |n| {
        [0, 1, 2].map(|a| lo[a] + (hi[a] - lo[a]) * (0.5 + alpha[a] * n as f64).fract())
    })
}

impl BoxSplineTable {
    /// The box spline of `directions` (at least three spanning R³; their first spanning
    /// triple starts the convolutions) scaled to the integral `integral`, knots on the
    /// lattice of `generators`.
    pub fn build(
        directions: &[[i64; 3]],
        generators: &[[i64; 3]],
        integral: f64,
    ) -> Result<Self, String> {
        let n = directions.len();
        if n > 3 + super::polynomial::MAX_DEGREE {
            return Err(format!(
                "{n} directions: degree above the polynomials' bound"
            ));
        }
        let fam = families(directions, generators);
        let triple = (0..n)
            .flat_map(|i| (i + 1..n).flat_map(move |j| (j + 1..n).map(move |k| [i, j, k])))
            .find(|t| det(directions[t[0]], directions[t[1]], directions[t[2]]) != 0)
            .ok_or("the directions do not span space")?;
        let mut order: Vec<[i64; 3]> = triple.iter().map(|&i| directions[i]).collect();
        order.extend(
            (0..n)
                .filter(|i| !triple.contains(i))
                .map(|i| directions[i]),
        );
        let [a, b, c] = [order[0], order[1], order[2]];
        let volume = det(a, b, c).abs() as f64;
        // x = a·t0 + b·t1 + c·t2 inside iff every t in [0, 1): by Cramer's rule.
        let indicator = move |x: [f64; 3]| {
            let d = det(a, b, c) as f64;
            let xs = |p: [f64; 3], q: [i64; 3], r: [i64; 3]| {
                let [q, r] = [q, r].map(|v| v.map(|c| c as f64));
                p[0] * (q[1] * r[2] - q[2] * r[1]) - p[1] * (q[0] * r[2] - q[2] * r[0])
                    + p[2] * (q[0] * r[1] - q[1] * r[0])
            };
            let t = [xs(x, b, c) / d, xs(x, c, a) / d, xs(x, a, b) / d];
            if t.iter().all(|&t| (0.0..1.0).contains(&t)) {
                integral / volume
            } else {
                0.0
            }
        };
        let mut table = BoxSplineTable::fit(&fam, order[..3].to_vec(), 0, indicator)?;
        for xi in order[3..].iter().copied() {
            let prev = table;
            let mut dirs = prev.directions.clone();
            dirs.push(xi);
            let degree = prev.degree + 1;
            table = BoxSplineTable::fit(&fam, dirs, degree, |x| prev.segment_integral(x, xi))?;
        }
        Ok(table)
    }

    /// Fits `reference` per cell of the support of `directions` by polynomials of `degree`.
    fn fit(
        fam: &[Family],
        directions: Vec<[i64; 3]>,
        degree: usize,
        reference: impl Fn([f64; 3]) -> f64,
    ) -> Result<Self, String> {
        let (lo, hi) = support_box(&directions);
        let keys = KeyBox::covering(fam, lo, hi);
        let exps = exponents(degree);
        // Cells are at least 1/6 of a cubic lattice unit: this density puts about 3 × the
        // points a piece is fitted through into the smallest.
        let wanted = exps.len() + exps.len() / 2 + 4;
        let box_volume: f64 = (0..3).map(|a| hi[a] - lo[a]).product();
        let count = (box_volume * 6.0 * 3.0 * wanted as f64) as usize;
        let mut points: Vec<Vec<[f64; 3]>> = vec![Vec::new(); keys.len()];
        for x in spread(lo, hi, count) {
            if let Some(i) = keys.index(&keys.key(x)) {
                if points[i].len() < wanted {
                    points[i].push(x);
                }
            }
        }
        let mut cell_piece = vec![EMPTY; keys.len()];
        let mut pieces = Vec::new();
        let mut fit_residual = 0.0f64;
        for (i, pts) in points.iter().enumerate() {
            // A box spline is positive inside its support, whose faces are knot planes: a
            // cell is inside or outside as a whole, so one point tells.
            if pts.is_empty() || reference(pts[0]) == 0.0 {
                continue;
            }
            let values: Vec<f64> = pts.iter().map(|&x| reference(x)).collect();
            let top = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if pts.len() < exps.len() {
                return Err(format!(
                    "a cell of the degree-{degree} box spline got {} points, needs {}",
                    pts.len(),
                    exps.len()
                ));
            }
            let (piece, residual) = Polynomial::fit(degree, pts, &values);
            if residual > FIT_TOLERANCE * top {
                return Err(format!(
                    "a cell of the degree-{degree} box spline is not one polynomial \
                     (fit residual {residual:e})"
                ));
            }
            fit_residual = fit_residual.max(residual);
            cell_piece[i] = pieces.len() as u32;
            pieces.push(piece);
        }
        Ok(BoxSplineTable {
            directions,
            degree,
            exps,
            keys,
            cell_piece,
            pieces,
            fit_residual,
        })
    }

    /// The piece of the cell with dense index `cell`, None where the spline is 0.
    #[inline]
    pub fn piece_of_cell(&self, cell: usize) -> Option<u32> {
        let p = self.cell_piece[cell];
        (p != EMPTY).then_some(p)
    }

    /// Value and gradient of the uncentred box spline at `x` (0 outside its support).
    pub fn value_gradient(&self, x: [f64; 3]) -> (f64, [f64; 3]) {
        match self
            .keys
            .index(&self.keys.key(x))
            .and_then(|c| self.piece_of_cell(c))
        {
            Some(p) => self.pieces[p as usize].value_gradient(x, &self.exps),
            None => (0.0, [0.0; 3]),
        }
    }

    /// ∫₀¹ M(x − t·ξ) dt, exactly: Gauss–Legendre between consecutive knot-plane crossings.
    fn segment_integral(&self, x: [f64; 3], xi: [i64; 3]) -> f64 {
        let mut breaks = Vec::with_capacity(24);
        breaks.extend([0.0, 1.0]);
        for f in &self.keys.families {
            let n = f.normal.map(|v| v as f64);
            let d = n[0] * xi[0] as f64 + n[1] * xi[1] as f64 + n[2] * xi[2] as f64;
            if d == 0.0 {
                continue;
            }
            let v0 = n[0] * x[0] + n[1] * x[1] + n[2] * x[2];
            let s = f.spacing as f64;
            let (a, b) = (v0.min(v0 - d), v0.max(v0 - d));
            let mut m = (a / s).ceil();
            while m * s <= b {
                let t = (v0 - m * s) / d;
                if t > 0.0 && t < 1.0 {
                    breaks.push(t);
                }
                m += 1.0;
            }
        }
        breaks.sort_by(f64::total_cmp);
        let mut sum = 0.0;
        for w in breaks.windows(2) {
            let h = w[1] - w[0];
            if h <= 0.0 {
                continue;
            }
            for (node, weight) in GAUSS {
                let t = w[0] + h * node;
                let p = [0, 1, 2].map(|a| x[a] - t * xi[a] as f64);
                sum += h * weight * self.value_gradient(p).0;
            }
        }
        sum
    }
}
