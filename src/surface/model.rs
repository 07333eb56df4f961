//! The local model of the smooth surface around a band cell: a weighted least-squares
//! quadratic through the coefficients (signed distances) of the band cells within 2.1 cube
//! sides, m(w) = c0 + g·w + ½ wᵀHw, w the offset from the cell centre in cube sides. The
//! surface near the cell is m = 0 and its outward normal −∇m/|∇m|: this is how "surface
//! normals are easily evaluated by using the coefficients" (paper, section 4), and how a
//! ray finds a sub-voxel hit without seeing the facets of the Voronoi cells. A quadratic
//! follows curvature where a plane would leave a bias of the order of the curvature
//! (LATTICE_NOTES.md measured both); where too few cells surround a cell the fit falls
//! back to a plane. Models are fitted lazily, once per band cell, and cached.

use crate::geometry::{add_i, dot, length};
use crate::lattice::{Lattice, LatticeGrid, LatticeLayout, StorageWindow};

use super::band::SurfaceBand;
use super::coefficient::{dequantize, is_saturated};
use super::solve::solve_spd;

/// Band cells within this many cube sides take part in a cell's fit.
pub const MODEL_RADIUS: f64 = 2.1;

/// The ridge on the quadratic terms, relative to the total weight of the fit.
const RIDGE: f64 = 1e-3;

/// A fitted model: [c0, gx, gy, gz, hxx, hyy, hzz, hxy, hxz, hyz] with
/// m(w) = c0 + g·w + ½(hxx wx² + hyy wy² + hzz wz²) + hxy wx wy + hxz wx wz + hyz wy wz.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalModel {
    pub coeffs: [f32; 10],
}

impl LocalModel {
    /// m(w).
    #[inline]
    pub fn value(&self, w: [f64; 3]) -> f64 {
        let c = self.coeffs.map(|v| v as f64);
        c[0] + c[1] * w[0]
            + c[2] * w[1]
            + c[3] * w[2]
            + 0.5 * (c[4] * w[0] * w[0] + c[5] * w[1] * w[1] + c[6] * w[2] * w[2])
            + c[7] * w[0] * w[1]
            + c[8] * w[0] * w[2]
            + c[9] * w[1] * w[2]
    }

    /// m(w + s·d) = A·s² + B·s + C as [A, B, C]: the model along a line, with the
    /// coefficients widened once, not once per evaluation as three `value` calls would.
    #[inline]
    pub fn along(&self, w: [f64; 3], d: [f64; 3]) -> [f64; 3] {
        let c = self.coeffs.map(|v| v as f64);
        // H·d, H = [[hxx, hxy, hxz], [hxy, hyy, hyz], [hxz, hyz, hzz]].
        let hd = [
            c[4] * d[0] + c[7] * d[1] + c[8] * d[2],
            c[7] * d[0] + c[5] * d[1] + c[9] * d[2],
            c[8] * d[0] + c[9] * d[1] + c[6] * d[2],
        ];
        let g = [c[1], c[2], c[3]];
        [0.5 * dot(d, hd), dot(g, d) + dot(w, hd), self.value(w)]
    }

    /// ∇m(w), per cube side.
    #[inline]
    pub fn gradient(&self, w: [f64; 3]) -> [f64; 3] {
        let c = self.coeffs.map(|v| v as f64);
        [
            c[1] + c[4] * w[0] + c[7] * w[1] + c[8] * w[2],
            c[2] + c[5] * w[1] + c[7] * w[0] + c[9] * w[2],
            c[3] + c[6] * w[2] + c[8] * w[0] + c[9] * w[1],
        ]
    }

    /// The outward unit normal −∇m/|∇m| at w, None where the model is flat.
    pub fn normal(&self, w: [f64; 3]) -> Option<[f64; 3]> {
        let g = self.gradient(w);
        let m = length(g);
        (m > 1e-9).then(|| g.map(|c| -c / m))
    }
}

/// The neighbourhood used by every fit: lattice offsets and their positions in cube sides.
#[derive(Debug, Clone)]
pub struct ModelFit {
    taps: Vec<Tap>,
    /// Σ over every tap of its outer product: the normal matrix when every neighbour is a
    /// usable band cell.
    full: [f64; PACKED],
    /// Every sample's coefficient, NOT_BAND where it is not a band cell: a fit whose
    /// neighbourhood lies inside the box reads its taps from here at fixed storage offsets
    /// (`StorageWindow`), one addition a tap instead of the band's own look-up.
    coefficients: LatticeGrid<i8>,
    window: StorageWindow,
}

/// A sample that is not a band cell. Fits skip it as they skip a saturated coefficient.
const NOT_BAND: i8 = i8::MIN;
const _: () = assert!(is_saturated(NOT_BAND), "a fit skips a non-band sample");

/// Neighbours of a fit at most (FCC within 2.1 cube sides has about 160).
const MAX_TAPS: usize = 256;

/// Entries of the upper triangle of the 10×10 normal matrix.
const PACKED: usize = 55;

/// One neighbour of the fit, with its weighted monomials and their outer product
/// precomputed: a band cell then adds 55 + 10 numbers to the normal equations.
#[derive(Debug, Clone)]
struct Tap {
    offset: [i64; 3],
    weighted: [f64; 10],
    outer: [f64; PACKED],
}

fn monomials(w: [f64; 3]) -> [f64; 10] {
    [
        1.0,
        w[0],
        w[1],
        w[2],
        0.5 * w[0] * w[0],
        0.5 * w[1] * w[1],
        0.5 * w[2] * w[2],
        w[0] * w[1],
        w[0] * w[2],
        w[1] * w[2],
    ]
}

impl ModelFit {
    /// The fit for `band` on a lattice whose samples have layout `samples`.
    pub fn new(lattice: &Lattice, samples: &LatticeLayout, band: &SurfaceBand) -> Self {
        let per_cube = lattice.unit_length() / lattice.spacing();
        let reach = (MODEL_RADIUS / per_cube).ceil() as i64;
        let mut taps = Vec::new();
        for i in -reach..=reach {
            for j in -reach..=reach {
                for k in -reach..=reach {
                    let off = [i, j, k];
                    let w = off.map(|c| c as f64 * per_cube);
                    let r = length(w);
                    if lattice.kind.contains(off) && r <= MODEL_RADIUS {
                        // Nearer cells count more: they describe the surface at this cell.
                        let weight = (1.0 - (r / MODEL_RADIUS).powi(2)).powi(2) + 0.05;
                        let row = monomials(w);
                        let mut outer = [0.0; PACKED];
                        let mut k = 0;
                        for a in 0..10 {
                            for b in a..10 {
                                outer[k] = weight * row[a] * row[b];
                                k += 1;
                            }
                        }
                        taps.push(Tap {
                            offset: off,
                            weighted: row.map(|m| m * weight),
                            outer,
                        });
                    }
                }
            }
        }
        assert!(taps.len() <= MAX_TAPS, "{} taps", taps.len());
        let mut full = [0.0; PACKED];
        for t in &taps {
            for (f, v) in full.iter_mut().zip(&t.outer) {
                *f += v;
            }
        }
        // The samples' box widened by the fit's reach and the band's overhang (band cells
        // just outside the box close objects that touch it): every fit then reads the dense
        // grid, the box border's too, where an object that fills the box has many of its
        // fits.
        let reach = taps
            .iter()
            .flat_map(|t| t.offset)
            .fold(0, |m, c| m.max(c.abs()));
        let margin = reach + 2 * lattice.kind.coset_stride();
        let layout = LatticeLayout::new(
            lattice.kind,
            samples.lo().map(|c| c - margin),
            samples.hi().map(|c| c + margin),
        )
        .expect("a widened box is not empty");
        let mut coefficients = vec![NOT_BAND; layout.len()];
        for (p, &c) in band.points().zip(band.coefficients()) {
            if let Some(i) = layout.index(p) {
                coefficients[i] = c;
            }
        }
        let offsets: Vec<[i64; 3]> = taps.iter().map(|t| t.offset).collect();
        let window = StorageWindow::new(&layout, &offsets);
        let coefficients =
            LatticeGrid::from_vec(layout, coefficients).expect("one coefficient per sample");
        ModelFit {
            window,
            taps,
            full,
            coefficients,
        }
    }

    /// Bytes held: the dense coefficients (one a sample) and the taps.
    pub fn bytes(&self) -> usize {
        self.coefficients.bytes() + self.taps.len() * std::mem::size_of::<Tap>()
    }

    /// The model of band cell p, or None where fewer than four unsaturated band cells
    /// surround it (no plane is defined).
    // Matrix code: row and column indices say more than iterator chains.
    #[allow(clippy::needless_range_loop)]
    pub fn fit(&self, band: &SurfaceBand, p: [i64; 3]) -> Option<LocalModel> {
        // Each neighbour's coefficient (NOT_BAND where there is none).
        let mut raw = [NOT_BAND; MAX_TAPS];
        let layout = self.coefficients.layout();
        match self.window.indices(layout, p) {
            Some(indices) => {
                let data = self.coefficients.data();
                for (r, i) in raw.iter_mut().zip(indices) {
                    *r = data[i];
                }
            }
            // A centre whose taps leave the widened box. Band cells lie within a cube side
            // of the samples' box, so this does not happen; it stays correct if it does.
            None => {
                for (r, tap) in raw.iter_mut().zip(&self.taps) {
                    let off = tap.offset;
                    let q = add_i(p, off);
                    *r = band.coefficient(q).unwrap_or(NOT_BAND);
                }
            }
        }
        // The usable band cells among the neighbours (NaN for the others).
        let mut value = [f64::NAN; MAX_TAPS];
        let mut atb = [0.0f64; 10];
        let mut count = 0;
        for ((tap, v), &c) in self.taps.iter().zip(value.iter_mut()).zip(&raw) {
            if is_saturated(c) {
                continue;
            }
            let c = dequantize(c);
            *v = c;
            for (acc, w) in atb.iter_mut().zip(&tap.weighted) {
                *acc += w * c;
            }
            count += 1;
        }
        // The normal matrix sums the outer products of the usable cells: add those, or,
        // when they are the majority, take the others from the precomputed sum over all.
        let taps = &self.taps[..];
        let mut packed = [0.0f64; PACKED];
        if 2 * count <= taps.len() {
            for (tap, v) in taps.iter().zip(&value) {
                if !v.is_nan() {
                    for (acc, o) in packed.iter_mut().zip(&tap.outer) {
                        *acc += o;
                    }
                }
            }
        } else {
            packed = self.full;
            for (tap, v) in taps.iter().zip(&value) {
                if v.is_nan() {
                    for (acc, o) in packed.iter_mut().zip(&tap.outer) {
                        *acc -= o;
                    }
                }
            }
        }
        let mut ata = [[0.0f64; 10]; 10];
        let mut k = 0;
        for a in 0..10 {
            for b in a..10 {
                ata[a][b] = packed[k];
                ata[b][a] = packed[k];
                k += 1;
            }
        }
        // A thin band (two layers of cells, as on CC) leaves the curvature across the
        // surface undetermined: w_n² is nearly constant there. A small ridge on the
        // second-order terms settles those at zero instead of making the system singular.
        let ridge = RIDGE * ata[0][0];
        for (a, row) in ata.iter_mut().enumerate().skip(4) {
            row[a] += ridge;
        }
        // More cells than unknowns for a quadratic (the ridge keeps it posed); else a plane.
        if count >= 12 {
            if let Some(x) = solve_spd::<10>(ata, atb) {
                return Some(LocalModel {
                    coeffs: x.map(|v| v as f32),
                });
            }
        }
        if count < 4 {
            return None;
        }
        let mut a4 = [[0.0f64; 4]; 4];
        let mut b4 = [0.0f64; 4];
        for a in 0..4 {
            b4[a] = atb[a];
            a4[a][..4].copy_from_slice(&ata[a][..4]);
        }
        let x = solve_spd::<4>(a4, b4)?;
        let mut coeffs = [0.0f32; 10];
        for (c, v) in coeffs.iter_mut().zip(x) {
            *c = v as f32;
        }
        Some(LocalModel { coeffs })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::at;

    #[test]
    fn along_is_the_model_on_the_line() {
        let m = LocalModel {
            coeffs: [0.3, -0.7, 0.2, 1.1, 0.9, -0.4, 0.6, 0.25, -0.35, 0.15],
        };
        let (w, d) = ([0.2, -0.5, 0.4], [0.6, -0.3, 0.74]);
        let [a, b, c] = m.along(w, d);
        for s in [-1.5, -0.2, 0.0, 0.7, 2.0] {
            let p = at(w, d, s);
            let direct = m.value(p);
            assert!((a * s * s + b * s + c - direct).abs() < 1e-9, "s {s}");
        }
    }
}
