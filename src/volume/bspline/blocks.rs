//! The spline block by block: a bound on its values over blocks of cells (the convex hull
//! property: β³ weights are non-negative and sum to one, so the spline over a cell lies
//! between the least and the greatest of the 4×4×4 coefficients it reads), and its values
//! on the part of a product grid inside one block, summed exactly as
//! `evaluate_product_grid` sums them, so a sparse evaluation gives the dense one's bits.

use std::ops::Range;

use rayon::prelude::*;

use super::separable::{combine4, ProductGrid};
use super::{BSpline, Tap};

/// Cells per block side.
pub const BLOCK_CELLS: usize = 8;

/// The least and greatest coefficient that each block of `BLOCK_CELLS`³ cells reads.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockRanges {
    blocks: [usize; 3],
    /// (min, max) per block, x fastest.
    ranges: Vec<(f32, f32)>,
}

/// Where the spline over a block lies against an iso-value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlockSide {
    /// Every value is ≥ iso.
    Above,
    /// Every value is < iso.
    Below,
    /// Values on both sides are possible: the block has to be evaluated.
    Straddles,
}

/// Blocks along a line of n coefficients: its cells are 0 ..= max(n − 2, 0).
fn block_count(n: usize) -> usize {
    n.max(2).saturating_sub(2) / BLOCK_CELLS + 1
}

/// The coefficients block b of a line of n reads: cells 8b .. 8b + 7 read coefficients
/// 8b − 1 ..= 8b + 9, whose mirrored indices lie in the same range clamped to the line.
fn window(b: usize, n: usize) -> Range<usize> {
    let lo = (b * BLOCK_CELLS).saturating_sub(1);
    let hi = (b * BLOCK_CELLS + BLOCK_CELLS + 1).min(n - 1);
    lo..hi + 1
}

fn widen(acc: (f32, f32), v: (f32, f32)) -> (f32, f32) {
    (acc.0.min(v.0), acc.1.max(v.1))
}

/// The least and greatest of `values` (finite: the spline's samples are checked), in
/// compares that vectorise.
fn span(values: &[f32]) -> (f32, f32) {
    let (mut lo, mut hi) = EMPTY;
    for &v in values {
        lo = if v < lo { v } else { lo };
        hi = if v > hi { v } else { hi };
    }
    (lo, hi)
}

const EMPTY: (f32, f32) = (f32::INFINITY, f32::NEG_INFINITY);

/// The element-wise least and greatest of some rows of coefficients.
#[derive(Default)]
struct RowSpans {
    lo: Vec<f32>,
    hi: Vec<f32>,
}

impl RowSpans {
    /// Reduces the rows of length `n` in `rows` element-wise, in compares that vectorise
    /// along the rows (a block's y-window first, so its x-windows are spanned once).
    fn reduce(&mut self, rows: &[f32], n: usize) {
        let mut rows = rows.chunks_exact(n);
        let first = rows.next().unwrap_or(&[]);
        self.lo.clear();
        self.lo.extend_from_slice(first);
        self.hi.clear();
        self.hi.extend_from_slice(first);
        for row in rows {
            for ((lo, hi), &v) in self.lo.iter_mut().zip(&mut self.hi).zip(row) {
                *lo = if v < *lo { v } else { *lo };
                *hi = if v > *hi { v } else { *hi };
            }
        }
    }

    /// The least and greatest of the reduced rows over the entries `r`.
    fn span(&self, r: Range<usize>) -> (f32, f32) {
        (span(&self.lo[r.clone()]).0, span(&self.hi[r]).1)
    }
}

impl BlockRanges {
    /// The ranges of every block of `spline`: one pass over the coefficients (y then x per
    /// z-slice, in parallel over slices), then z over the slices' block ranges.
    pub fn of(spline: &BSpline) -> BlockRanges {
        let [nx, ny, nz] = spline.dims();
        let blocks = [nx, ny, nz].map(block_count);
        let [bx, by, bz] = blocks;
        let c = spline.coefficients();
        let slices: Vec<Vec<(f32, f32)>> = c
            .par_chunks(nx * ny)
            .map_init(RowSpans::default, |rows, slice| {
                let mut out = Vec::with_capacity(by * bx);
                for b in 0..by {
                    let w = window(b, ny);
                    rows.reduce(&slice[w.start * nx..w.end * nx], nx);
                    out.extend((0..bx).map(|x| rows.span(window(x, nx))));
                }
                out
            })
            .collect();
        let mut ranges = vec![EMPTY; bx * by * bz];
        for b in 0..bz {
            let plane = &mut ranges[b * bx * by..(b + 1) * bx * by];
            for slice in &slices[window(b, nz)] {
                for (r, &v) in plane.iter_mut().zip(slice) {
                    *r = widen(*r, v);
                }
            }
        }
        BlockRanges { blocks, ranges }
    }

    /// Blocks per axis.
    pub fn blocks(&self) -> [usize; 3] {
        self.blocks
    }

    /// The block along axis `a` of a tap's cell.
    pub fn block_of(&self, a: usize, tap: &Tap) -> usize {
        (tap.cell / BLOCK_CELLS).min(self.blocks[a] - 1)
    }

    /// The (min, max) of block b.
    pub fn range(&self, b: [usize; 3]) -> (f32, f32) {
        self.ranges[(b[2] * self.blocks[1] + b[1]) * self.blocks[0] + b[0]]
    }

    /// Where block b lies against `iso`. The bound is widened by 1e-4 of the block's
    /// magnitude, far more than the rounding of the f32 sums that evaluate the spline, so
    /// a block called one-sided never holds a value evaluated on the other side.
    pub fn side(&self, b: [usize; 3], iso: f64) -> BlockSide {
        let (lo, hi) = self.range(b);
        let margin = 1e-4 * f64::from(lo.abs().max(hi.abs()));
        if f64::from(lo) - margin >= iso {
            BlockSide::Above
        } else if f64::from(hi) + margin < iso {
            BlockSide::Below
        } else {
            BlockSide::Straddles
        }
    }
}

/// Reusable buffers of `evaluate_product_box`.
#[derive(Debug, Default)]
pub struct BoxScratch {
    x: Vec<f32>,
    y: Vec<f32>,
}

/// The smallest and largest coefficient index the taps read.
fn index_span(taps: &[Tap]) -> Range<usize> {
    let lo = taps.iter().flat_map(|t| t.index).min().unwrap_or(0);
    let hi = taps.iter().flat_map(|t| t.index).max().unwrap_or(0);
    lo..hi + 1
}

/// The four length-`len` rows of `buf`, which starts at row `first`, that a tap reads.
#[inline]
fn rows_from<'a>(buf: &'a [f32], first: usize, tap: &Tap, len: usize) -> [&'a [f32]; 4] {
    tap.index.map(|i| &buf[(i - first) * len..][..len])
}

/// Whether a tap reads four consecutive coefficients (it is not folded at a face).
fn unfolded(t: &Tap) -> bool {
    let i = t.index[0];
    t.index == [i, i + 1, i + 2, i + 3]
}

/// The X-pass reads of a box's taps: those in `middle` are unfolded, the others (the
/// taps near the faces, at either end of the increasing positions) are gathered.
#[derive(Debug, Clone, PartialEq)]
struct XReads {
    middle: Range<usize>,
}

impl XReads {
    fn of(taps: &[Tap]) -> XReads {
        let start = taps.iter().position(unfolded).unwrap_or(taps.len());
        let end = taps.iter().rposition(unfolded).map_or(start, |i| i + 1);
        let middle = if taps[start..end].iter().all(unfolded) {
            start..end
        } else {
            0..0
        };
        XReads { middle }
    }

    /// The X pass of one coefficient row: out[i] = Σ_q w[q]·row[index[q]] for tap i,
    /// read as one 4-wide slice in the middle.
    #[inline]
    fn pass(&self, row: &[f32], taps: &[Tap], out: &mut [f32]) {
        let m = self.middle.clone();
        for (o, t) in out[m.clone()].iter_mut().zip(&taps[m.clone()]) {
            let v = &row[t.index[0]..][..4];
            *o = t.w[0] * v[0] + t.w[1] * v[1] + t.w[2] * v[2] + t.w[3] * v[3];
        }
        let (head, tail) = (0..m.start, m.end..taps.len());
        for i in head.chain(tail) {
            let (t, v) = (&taps[i], taps[i].index.map(|i| row[i]));
            out[i] = t.w[0] * v[0] + t.w[1] * v[1] + t.w[2] * v[2] + t.w[3] * v[3];
        }
    }
}

/// The values of `spline` at the points of `grid` whose indices lie in `range` (x
/// fastest, into `out`): the X, Y and Z passes of `evaluate_product_grid` restricted to
/// the coefficients these points read, with the same products summed in the same order.
pub fn evaluate_product_box(
    spline: &BSpline,
    grid: &ProductGrid,
    range: [Range<usize>; 3],
    out: &mut Vec<f32>,
    s: &mut BoxScratch,
) {
    let [nx, ny, _] = spline.dims();
    let c = spline.coefficients();
    let [tx, ty, tz] = [0, 1, 2].map(|a| &grid.taps(a)[range[a].clone()]);
    let (ys, zs) = (index_span(ty), index_span(tz));
    let [mx, my, mz] = [tx.len(), ty.len(), tz.len()];
    if mx * my * mz == 0 {
        out.clear();
        return;
    }
    // X pass over the rows the box reads: xv[(z, y), i].
    let x_reads = XReads::of(tx);
    s.x.resize(zs.len() * ys.len() * mx, 0.0);
    let mut xv = s.x.chunks_exact_mut(mx);
    for z in zs.clone() {
        let plane = &c[z * ny * nx..][..ny * nx];
        for (row, out) in plane[ys.start * nx..ys.end * nx]
            .chunks_exact(nx)
            .zip(&mut xv)
        {
            x_reads.pass(row, tx, out);
        }
    }
    // Y pass per slice: yv[z, j, i].
    let row_len = ys.len() * mx;
    s.y.resize(zs.len() * my * mx, 0.0);
    for (slice, yz) in s.x.chunks_exact(row_len).zip(s.y.chunks_exact_mut(my * mx)) {
        for (o, t) in yz.chunks_exact_mut(mx).zip(ty) {
            combine4(o, rows_from(slice, ys.start, t, mx), t.w);
        }
    }
    // Z pass: out[k, j, i].
    let slab = my * mx;
    out.resize(mz * slab, 0.0);
    for (o, t) in out.chunks_exact_mut(slab).zip(tz) {
        combine4(o, rows_from(&s.y, zs.start, t, slab), t.w);
    }
}

#[cfg(test)]
mod tests {
    use super::super::evaluate_product_grid;
    use super::*;
    use crate::volume::{Cancel, CubicVolume};

    fn spline(dims: [usize; 3]) -> BSpline {
        let data = (0..dims.iter().product::<usize>())
            .map(|i| ((i * 7919) % 113) as f32 / 113.0 - 0.3)
            .collect();
        BSpline::interpolate(&CubicVolume::new(dims, [1.0, 0.8, 1.3], data)).unwrap()
    }

    #[test]
    fn every_value_lies_in_its_blocks_range() {
        let s = spline([21, 18, 10]);
        let ranges = BlockRanges::of(&s);
        assert_eq!(ranges.blocks(), [3, 3, 2]);
        let grid = ProductGrid::new(&s, [0.05, 0.0, 0.1], [0.37, 0.41, 0.5], [54, 34, 23]);
        let mut values = vec![0.0; grid.len()];
        evaluate_product_grid(&s, &grid, &mut values, None, Cancel::NEVER).unwrap();
        let [mx, my, _] = grid.dims();
        for (n, v) in values.iter().enumerate() {
            let ijk = [n % mx, (n / mx) % my, n / (mx * my)];
            let b = [0, 1, 2].map(|a| ranges.block_of(a, &grid.taps(a)[ijk[a]]));
            let (lo, hi) = ranges.range(b);
            let slack = 1e-6 * lo.abs().max(hi.abs());
            assert!(
                lo - slack <= *v && *v <= hi + slack,
                "{v} outside [{lo}, {hi}] at {ijk:?}"
            );
            assert_eq!(ranges.side(b, f64::from(*v)), BlockSide::Straddles);
        }
        assert_eq!(ranges.side([0; 3], 5.0), BlockSide::Below);
        assert_eq!(ranges.side([0; 3], -5.0), BlockSide::Above);
    }

    #[test]
    fn the_ranges_are_the_extremes_of_the_coefficients_each_block_reads() {
        let s = spline([21, 18, 10]);
        let ranges = BlockRanges::of(&s);
        let [nx, ny, _] = s.dims();
        let c = s.coefficients();
        let [bx, by, bz] = ranges.blocks();
        for b in (0..bz).flat_map(|z| (0..by).flat_map(move |y| (0..bx).map(move |x| [x, y, z]))) {
            let mut want = EMPTY;
            for z in window(b[2], s.dims()[2]) {
                for y in window(b[1], ny) {
                    for x in window(b[0], nx) {
                        let v = c[(z * ny + y) * nx + x];
                        want = widen(want, (v, v));
                    }
                }
            }
            assert_eq!(ranges.range(b), want, "block {b:?}");
        }
    }

    #[test]
    fn a_box_gives_the_bits_of_the_whole_grid() {
        let s = spline([17, 12, 9]);
        let grid = ProductGrid::new(&s, [0.0, 0.2, 0.0], [0.5, 0.45, 0.7], [33, 25, 16]);
        let mut whole = vec![0.0; grid.len()];
        evaluate_product_grid(&s, &grid, &mut whole, None, Cancel::NEVER).unwrap();
        let [mx, my, _] = grid.dims();
        // The whole x range reads both ways: folded taps at the faces, unfolded between.
        let middle = XReads::of(grid.taps(0)).middle;
        assert!(
            middle.start > 0 && middle.end < 33 && middle.len() > 20,
            "{middle:?}"
        );
        let (mut out, mut scratch) = (Vec::new(), BoxScratch::default());
        for range in [
            [0..33, 0..25, 0..16],
            [3..9, 20..25, 0..2],
            [32..33, 0..1, 15..16],
        ] {
            evaluate_product_box(&s, &grid, range.clone(), &mut out, &mut scratch);
            let mut n = 0;
            for k in range[2].clone() {
                for j in range[1].clone() {
                    for i in range[0].clone() {
                        assert_eq!(out[n].to_bits(), whole[(k * my + j) * mx + i].to_bits());
                        n += 1;
                    }
                }
            }
            assert_eq!(n, out.len());
        }
    }
}
