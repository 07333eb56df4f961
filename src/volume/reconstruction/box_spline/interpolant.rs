//! The interpolating box spline of a lattice volume: f(x) = Σ_q c[q]·M_c(x − q) over the
//! box's lattice points q, with c solved so that f passes through every sample.

use rayon::prelude::*;

use crate::lattice::{Lattice, LatticeLayout};
use crate::volume::{Cancel, LatticeVolume, VolumeError};

use super::super::build::{check_samples, SolveOptions, SolveReport};
use super::super::cg::conjugate_gradients;
use super::filter::BoxFilter;
use super::polynomial::{monomial_sum, MAX_DEGREE};
use super::stencil::{Stencil, FRAME};
use super::table::BoxSplineTable;

/// Monomials of a polynomial of `MAX_DEGREE` in three variables.
const MAX_MONOMIALS: usize = (MAX_DEGREE + 1) * (MAX_DEGREE + 2) * (MAX_DEGREE + 3) / 6;

/// The box spline of `filter` through every sample of a lattice volume of its lattice.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxSpline {
    filter: BoxFilter,
    lattice: Lattice,
    layout: LatticeLayout,
    /// One per lattice point of the box, in the layout's order.
    coefficients: Vec<f32>,
    table: &'static BoxSplineTable,
    stencil: Stencil,
    /// Lattice-unit box beyond which every term is 0: the box grown by the support.
    reach_lo: [f64; 3],
    reach_hi: [f64; 3],
    report: SolveReport,
}

/// (A·c)[p] = Σ_s M_c(s)·c[p − s] over the taps s with p − s in the box: the centred box
/// spline at lattice points, symmetric because M_c is.
fn apply_taps(layout: &LatticeLayout, taps: &[([i64; 3], f64)], c: &[f64], out: &mut [f64]) {
    let stride = layout.kind().coset_stride();
    for coset in layout.cosets() {
        let [nx, ny, nz] = coset.dims;
        if nx * ny * nz == 0 {
            continue;
        }
        out[coset.base..coset.base + nx * ny * nz]
            .par_chunks_mut(nx)
            .enumerate()
            .for_each(|(row, o)| {
                let (j, k) = ((row % ny) as i64, (row / ny) as i64);
                for (i, o) in o.iter_mut().enumerate() {
                    let p = [
                        coset.first[0] + stride * i as i64,
                        coset.first[1] + stride * j,
                        coset.first[2] + stride * k,
                    ];
                    *o = taps
                        .iter()
                        .filter_map(|(s, w)| {
                            layout
                                .index([p[0] - s[0], p[1] - s[1], p[2] - s[2]])
                                .map(|q| w * c[q])
                        })
                        .sum();
                }
            });
    }
}

impl BoxSpline {
    /// The spline of `filter` through every sample of `volume` (finite samples, on the
    /// filter's lattice), its coefficients by conjugate gradients as `options` say.
    pub fn interpolate(
        volume: &LatticeVolume,
        filter: BoxFilter,
        options: SolveOptions,
    ) -> Result<BoxSpline, VolumeError> {
        BoxSpline::interpolate_with(volume, filter, options, Cancel::NEVER)
    }

    /// `interpolate`, asking `cancel` once per conjugate-gradient iteration (a cancelled
    /// solve ends with `VolumeError::Cancelled`).
    pub fn interpolate_with(
        volume: &LatticeVolume,
        filter: BoxFilter,
        options: SolveOptions,
        cancel: Cancel<'_>,
    ) -> Result<BoxSpline, VolumeError> {
        if volume.lattice.kind != filter.lattice() {
            return Err(VolumeError::Invalid(format!(
                "the {filter:?} box spline is for {} volumes, got a {} volume",
                filter.lattice(),
                volume.lattice.kind
            )));
        }
        options.check()?;
        check_samples(volume)?;
        let table = filter
            .table()
            .as_ref()
            .map_err(|e| VolumeError::Invalid(e.clone()))?;
        let stencil = Stencil::new(table, filter.lattice());
        let layout = volume.grid.layout().clone();
        let samples: Vec<f64> = volume.grid.data().iter().map(|&v| v as f64).collect();
        let centre = stencil
            .taps
            .iter()
            .find(|(s, _)| *s == [0; 3])
            .map_or(1.0, |t| t.1);
        let mut x = samples.clone();
        let target = options.tolerance * samples.iter().map(|s| s * s).sum::<f64>().sqrt();
        let outcome = conjugate_gradients(
            |v, out| apply_taps(&layout, &stencil.taps, v, out),
            |r, z| z.iter_mut().zip(r).for_each(|(z, r)| *z = r / centre),
            &samples,
            &mut x,
            target,
            options.max_iterations,
            cancel,
        )?;
        let coefficients: Vec<f32> = x.iter().map(|&v| v as f32).collect();
        let stored: Vec<f64> = coefficients.iter().map(|&v| v as f64).collect();
        let mut fitted = vec![0.0; samples.len()];
        apply_taps(&layout, &stencil.taps, &stored, &mut fitted);
        let report = SolveReport::measure(&samples, &fitted, outcome, target);
        let (lo, hi) = super::table::support_box(&table.directions);
        let reach = (0..3).fold(0.0f64, |m, a| m.max(hi[a] - lo[a]));
        let (blo, bhi) = (layout.lo(), layout.hi());
        Ok(BoxSpline {
            filter,
            lattice: volume.lattice,
            reach_lo: blo.map(|v| v as f64 - reach),
            reach_hi: bhi.map(|v| v as f64 + reach),
            layout,
            coefficients,
            table,
            stencil,
            report,
        })
    }

    pub fn filter(&self) -> BoxFilter {
        self.filter
    }

    /// Bytes of coefficient storage.
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(self.coefficients.as_slice())
    }

    pub fn report(&self) -> SolveReport {
        self.report
    }

    /// Most coefficients one evaluation reads (the box spline's shifts overlapping a cell).
    pub fn taps_per_evaluation(&self) -> usize {
        self.stencil.max_entries
    }

    /// The spline's value at world position `w`: 0 beyond the support outside the box,
    /// NaN for a NaN position.
    pub fn value(&self, w: [f64; 3]) -> f64 {
        self.value_and_gradient(w).0
    }

    /// Value and gradient (world units) at world position `w`.
    pub fn value_and_gradient(&self, w: [f64; 3]) -> (f64, [f64; 3]) {
        let u = self.lattice.to_lattice(w);
        if u.iter().any(|v| v.is_nan()) {
            return (f64::NAN, [f64::NAN; 3]);
        }
        if (0..3).any(|a| !(self.reach_lo[a] < u[a] && u[a] < self.reach_hi[a])) {
            return (0.0, [0.0; 3]);
        }
        let (b, r, entries, first) = self.stencil.locate(u);
        let n = self.table.exps.len();
        let mut sum = [0.0f64; MAX_MONOMIALS];
        for (k, e) in entries.iter().enumerate() {
            let q = [b[0] + e.offset[0], b[1] + e.offset[1], b[2] + e.offset[2]];
            let Some(i) = self.layout.index(q) else {
                continue;
            };
            let c = self.coefficients[i] as f64;
            let row = &self.stencil.rows[(first + k) * n..][..n];
            for (s, a) in sum[..n].iter_mut().zip(row) {
                *s += c * a;
            }
        }
        let v = [0, 1, 2].map(|a| r[a] - FRAME[a]);
        let (v, g) = monomial_sum(&sum[..n], v, &self.table.exps);
        let to_world = 1.0 / self.lattice.unit_length();
        (v, g.map(|d| d * to_world))
    }
}
