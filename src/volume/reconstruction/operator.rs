//! The coset-sum spline evaluated at lattice points: (A·c)[p] = Σ_q c[q]·B(p − q), B the
//! tensor cubic B-spline of cube side a, p over the target cosets' points and q over the
//! source cosets' (the box's points for the interpolation matrix; the box's points and a
//! margin of ghost coefficients for the stored spline).
//!
//! A coset pair (target T, source S) is a Kronecker product of three banded 1-D operators:
//! T's points sit at S's local coordinate i + δ per axis (δ a multiple of ½), so a block is
//! three passes of at most 4 taps (x, y, then z) instead of up to 64 taps per point. The
//! passes run in parallel over z-slabs and are deterministic (no reductions).

use rayon::prelude::*;

use crate::lattice::Coset;
use crate::volume::bspline::weights;

/// One axis of a block: out[i] = Σ_q w[q]·in[i + start + q] over the inputs on the line.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Band {
    start: i64,
    w: [f64; 4],
}

impl Band {
    /// The band of a target line whose point i lies at source coordinate i + δ.
    fn new(delta: f64) -> Band {
        let cell = delta.floor();
        Band {
            start: cell as i64 - 1,
            w: weights(delta - cell),
        }
    }

    /// The taps q whose input i + start + q lies on a line of n.
    #[inline]
    fn taps(&self, i: usize, n: usize) -> std::ops::Range<usize> {
        let first = i as i64 + self.start;
        let lo = (-first).clamp(0, 4) as usize;
        let hi = (n as i64 - first).clamp(0, 4) as usize;
        lo..hi.max(lo)
    }
}

/// The block from source coset `source` into a target coset.
#[derive(Debug, Clone, PartialEq)]
struct Block {
    source: usize,
    bands: [Band; 3],
}

/// One target coset and its blocks, one per source coset.
#[derive(Debug, Clone, PartialEq)]
struct TargetRow {
    target: usize,
    blocks: Vec<Block>,
}

/// The operator from one set of cosets to another, with the scratch its passes need.
#[derive(Debug, Clone)]
pub(super) struct CosetOperator {
    targets: Vec<Coset>,
    sources: Vec<Coset>,
    rows: Vec<TargetRow>,
    /// Per block of a row: its source after the x and y passes (target x and y, source z).
    after_xy: Vec<Vec<f64>>,
}

impl CosetOperator {
    /// From coefficients on `sources` to values at the points of `targets`, all cosets of
    /// one lattice with coset stride `stride` (lattice units per cube side).
    pub fn new(targets: &[Coset], sources: &[Coset], stride: i64) -> CosetOperator {
        let stride = stride as f64;
        let live = |c: &&Coset| c.dims.iter().all(|&n| n > 0);
        let live_sources: Vec<(usize, &Coset)> = sources
            .iter()
            .enumerate()
            .filter(|(_, c)| live(c))
            .collect();
        let mut after_xy = vec![0usize; live_sources.len()];
        let mut rows = Vec::new();
        for (t, ct) in targets.iter().enumerate().filter(|(_, c)| live(c)) {
            let mut blocks = Vec::with_capacity(live_sources.len());
            for (b, &(s, cs)) in live_sources.iter().enumerate() {
                let bands =
                    [0, 1, 2].map(|a| Band::new((ct.first[a] - cs.first[a]) as f64 / stride));
                blocks.push(Block { source: s, bands });
                after_xy[b] = after_xy[b].max(ct.dims[0] * ct.dims[1] * cs.dims[2]);
            }
            rows.push(TargetRow { target: t, blocks });
        }
        CosetOperator {
            targets: targets.to_vec(),
            sources: sources.to_vec(),
            rows,
            after_xy: after_xy.into_iter().map(|n| vec![0.0; n]).collect(),
        }
    }

    /// out = A·c, each coset at its `base`: per target, the x and y passes of every source
    /// in parallel over source z-slabs, then the z pass in parallel over target z-slabs.
    pub fn apply(&mut self, c: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        let sources = &self.sources;
        for row in &self.rows {
            let ct = self.targets[row.target];
            let [mx, my, mz] = ct.dims;
            let slab = mx * my;
            row.blocks
                .par_iter()
                .zip(self.after_xy.par_iter_mut())
                .for_each(|(b, xy)| {
                    let cs = sources[b.source];
                    let [nx, ny, nz] = cs.dims;
                    let src = &c[cs.base..cs.base + nx * ny * nz];
                    xy[..slab * nz]
                        .par_chunks_mut(slab)
                        .zip(src.par_chunks(nx * ny))
                        .for_each_init(Vec::new, |after_x, (xy_slab, src_slab)| {
                            after_x.resize(mx * ny, 0.0);
                            for (o, i) in
                                after_x.chunks_exact_mut(mx).zip(src_slab.chunks_exact(nx))
                            {
                                band_line(b.bands[0], i, o);
                            }
                            combine_rows(b.bands[1], after_x, xy_slab, mx);
                        });
                });
            let after_xy = &self.after_xy;
            out[ct.base..ct.base + slab * mz]
                .par_chunks_mut(slab)
                .enumerate()
                .for_each(|(k, o)| {
                    for (b, xy) in row.blocks.iter().zip(after_xy) {
                        let band = b.bands[2];
                        let first = k as i64 + band.start;
                        for q in band.taps(k, sources[b.source].dims[2]) {
                            let j = (first + q as i64) as usize;
                            axpy(o, band.w[q], &xy[j * slab..(j + 1) * slab]);
                        }
                    }
                });
        }
    }
}

/// One line: output[i] = Σ_q w[q]·input[i + start + q] over the taps on the line.
#[inline]
fn band_line(band: Band, input: &[f64], output: &mut [f64]) {
    let n = input.len();
    for (i, o) in output.iter_mut().enumerate() {
        let first = i as i64 + band.start;
        *o = if first >= 0 && first as usize + 4 <= n {
            let x = &input[first as usize..first as usize + 4];
            band.w[0] * x[0] + band.w[1] * x[1] + band.w[2] * x[2] + band.w[3] * x[3]
        } else {
            band.taps(i, n)
                .map(|q| band.w[q] * input[(first + q as i64) as usize])
                .sum()
        };
    }
}

/// Rows of `width`: output row i = Σ_q w[q]·input row (i + start + q).
fn combine_rows(band: Band, input: &[f64], output: &mut [f64], width: usize) {
    let n = input.len() / width;
    for (i, o) in output.chunks_exact_mut(width).enumerate() {
        o.fill(0.0);
        let first = i as i64 + band.start;
        for q in band.taps(i, n) {
            let j = (first + q as i64) as usize;
            axpy(o, band.w[q], &input[j * width..(j + 1) * width]);
        }
    }
}

/// y += w·x.
#[inline]
fn axpy(y: &mut [f64], w: f64, x: &[f64]) {
    for (v, x) in y.iter_mut().zip(x) {
        *v += w * x;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::{LatticeKind, LatticeLayout};

    /// B(d) for d in lattice units, cube side `stride` units.
    fn tensor_beta(d: [i64; 3], stride: i64) -> f64 {
        d.iter()
            .map(|&x| {
                let a = (x as f64 / stride as f64).abs();
                if a < 1.0 {
                    2.0 / 3.0 - a * a + a * a * a / 2.0
                } else if a < 2.0 {
                    (2.0 - a).powi(3) / 6.0
                } else {
                    0.0
                }
            })
            .product()
    }

    #[test]
    fn separable_blocks_equal_the_direct_sum_over_every_point_pair() {
        for kind in LatticeKind::ALL {
            // Odd and even extents, a box not starting at 0: every coset shape occurs.
            let layout = LatticeLayout::new(kind, [-3, 1, 0], [4, 7, 5]).unwrap();
            let n = layout.len();
            let c: Vec<f64> = (0..n)
                .map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0)
                .collect();
            let mut out = vec![f64::NAN; n];
            let cosets = layout.cosets();
            CosetOperator::new(cosets, cosets, kind.coset_stride()).apply(&c, &mut out);
            let stride = kind.coset_stride();
            for (i, got) in out.iter().enumerate() {
                let p = layout.point(i);
                let want: f64 = (0..n)
                    .map(|j| {
                        let q = layout.point(j);
                        c[j] * tensor_beta([p[0] - q[0], p[1] - q[1], p[2] - q[2]], stride)
                    })
                    .sum();
                assert!(
                    (got - want).abs() < 1e-12,
                    "{kind:?} point {p:?}: {got} vs {want}"
                );
            }
        }
    }
}
