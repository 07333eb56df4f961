//! Surface normals from the coefficients (paper, section 4: "surface normals are easily
//! evaluated by using the coefficients"): the coefficients are signed distances, so a
//! least-squares plane c(q) ≈ c0 + g·(q − p) through the band cells around p has g ≈ −n.

use crate::lattice::Lattice;

use super::band::SurfaceBand;
use super::coefficient::{dequantize, is_saturated};

/// Band cells within this many cube sides take part in a normal's plane fit.
pub const NORMAL_FIT_RADIUS: f64 = 1.6;

/// The offsets (lattice units) and their world vectors within the fit radius.
#[derive(Debug, Clone)]
pub struct NormalFit {
    taps: Vec<([i64; 3], [f64; 3])>,
}

impl NormalFit {
    pub fn new(lattice: &Lattice) -> Self {
        let h = lattice.unit_length();
        let r = NORMAL_FIT_RADIUS * lattice.spacing();
        let reach = (r / h).ceil() as i64;
        let mut taps = Vec::new();
        for i in -reach..=reach {
            for j in -reach..=reach {
                for k in -reach..=reach {
                    let off = [i, j, k];
                    let w = off.map(|c| c as f64 * h);
                    if lattice.kind.contains(off)
                        && (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt() <= r
                    {
                        taps.push((off, w));
                    }
                }
            }
        }
        NormalFit { taps }
    }

    /// The outward unit normal at band cell p from its neighbours' coefficients, or None
    /// where too few unsaturated band cells surround it.
    pub fn normal(&self, band: &SurfaceBand, p: [i64; 3]) -> Option<[f64; 3]> {
        // Normal equations of c ≈ c0 + g·w in the unknowns (g, c0).
        let mut ata = [[0.0f64; 4]; 4];
        let mut atb = [0.0f64; 4];
        let mut count = 0;
        for (off, w) in &self.taps {
            let q = [p[0] + off[0], p[1] + off[1], p[2] + off[2]];
            let Some(c) = band.coefficient(q) else {
                continue;
            };
            if is_saturated(c) {
                continue;
            }
            let row = [w[0], w[1], w[2], 1.0];
            let c = dequantize(c);
            for a in 0..4 {
                for b in 0..4 {
                    ata[a][b] += row[a] * row[b];
                }
                atb[a] += row[a] * c;
            }
            count += 1;
        }
        if count < 4 {
            return None;
        }
        let x = solve4(ata, atb)?;
        let m = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        (m > 1e-12).then(|| [-x[0] / m, -x[1] / m, -x[2] / m])
    }
}

/// Gaussian elimination with partial pivoting; None for a singular system.
pub(crate) fn solve4(mut a: [[f64; 4]; 4], mut b: [f64; 4]) -> Option<[f64; 4]> {
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    for col in 0..4 {
        let piv = (col..4).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() <= 1e-12 * scale {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        let pivot_row = a[col];
        for r in col + 1..4 {
            let f = a[r][col] / pivot_row[col];
            for (x, p) in a[r][col..].iter_mut().zip(&pivot_row[col..]) {
                *x -= f * p;
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0.0; 4];
    for r in (0..4).rev() {
        let s: f64 = (r + 1..4).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}
