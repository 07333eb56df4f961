//! Which cells of the spline stay below an iso-value: a bit per cell, decided block by
//! block. A block whose coefficients all lie on one side of iso is decided whole; in a
//! block that straddles iso, each cell's ceiling is the greatest Bézier coefficient of its
//! polynomial (the convex hull property), bounded separably x, then y, then z, as
//! `BSpline::cell_range` bounds one cell.

use rayon::prelude::*;

use super::blocks::{BlockRanges, BlockSide, BLOCK_CELLS};
use super::{mirror, BSpline};

/// Cells per block side, and the coefficients a block's cells read per axis.
const B: usize = BLOCK_CELLS;
const W: usize = BLOCK_CELLS + 3;

/// One bit per cell of a spline (x fastest, a row of cells padded to whole bytes): set
/// where every value the spline's `value` returns in the cell is below iso.
#[derive(Debug, Clone, PartialEq)]
pub struct CellsBelow {
    cells: [usize; 3],
    row_bytes: usize,
    bits: Vec<u8>,
}

impl CellsBelow {
    /// The cells of `spline` below `iso`, in parallel over layers of blocks.
    pub fn of(spline: &BSpline, iso: f64) -> CellsBelow {
        let cells = spline.cells();
        let [cx, cy, cz] = cells;
        let row_bytes = cx.div_ceil(8);
        let ranges = BlockRanges::of(spline);
        let [bx, by, _] = ranges.blocks();
        let layer = row_bytes * cy * B;
        let mut bits = vec![0u8; row_bytes * cy * cz];
        bits.par_chunks_mut(layer)
            .enumerate()
            .for_each(|(bz, out)| {
                let mut ceilings = Box::new([[[0.0f32; B]; B]; B]);
                for yb in 0..by {
                    for xb in 0..bx {
                        let block = [xb, yb, bz];
                        let side = ranges.side(block, iso);
                        if side == BlockSide::Above {
                            continue;
                        }
                        let lo = block.map(|b| b * B);
                        let hi = [0, 1, 2].map(|a| (lo[a] + B).min(cells[a]));
                        if side == BlockSide::Straddles {
                            let (least, greatest) = ranges.range(block);
                            let largest = least.abs().max(greatest.abs());
                            block_ceilings(spline, lo, hi, largest, &mut ceilings);
                        }
                        for k in lo[2]..hi[2] {
                            for j in lo[1]..hi[1] {
                                let row = ((k - lo[2]) * cy + j) * row_bytes;
                                let local = &ceilings[k - lo[2]][j - lo[1]];
                                for i in lo[0]..hi[0] {
                                    let below = side == BlockSide::Below
                                        || f64::from(local[i - lo[0]]) < iso;
                                    out[row + i / 8] |= (below as u8) << (i % 8);
                                }
                            }
                        }
                    }
                }
            });
        CellsBelow {
            cells,
            row_bytes,
            bits,
        }
    }

    /// Cells per axis.
    pub fn cells(&self) -> [usize; 3] {
        self.cells
    }

    /// Whether every value in `cell` is below iso.
    #[inline]
    pub fn below(&self, cell: [usize; 3]) -> bool {
        let byte = self.bits[(cell[2] * self.cells[1] + cell[1]) * self.row_bytes + cell[0] / 8];
        byte >> (cell[0] % 8) & 1 == 1
    }

    pub fn bytes(&self) -> usize {
        self.bits.len()
    }
}

/// The greatest Bézier coefficient of cubic segments whose B-spline coefficients are at
/// most c (the Bézier coefficients are non-negative combinations of them), in lanes.
#[inline(always)]
fn bezier_max<const N: usize>(c: [&[f32; N]; 4]) -> [f32; N] {
    const SIXTH: f32 = 1.0 / 6.0;
    const THIRD: f32 = 1.0 / 3.0;
    let greater = |a: f32, b: f32| if a > b { a } else { b };
    std::array::from_fn(|i| {
        let b0 = (c[0][i] + 4.0 * c[1][i] + c[2][i]) * SIXTH;
        let b1 = (2.0 * c[1][i] + c[2][i]) * THIRD;
        let b2 = (c[1][i] + 2.0 * c[2][i]) * THIRD;
        let b3 = (c[1][i] + 4.0 * c[2][i] + c[3][i]) * SIXTH;
        greater(greater(b0, b1), greater(b2, b3))
    })
}

/// Every cell's ceiling in the block of cells lo..hi: the block's coefficient window
/// (cells lo..hi read coefficients lo − 1 ..= hi + 1, mirrored at the faces), bounded
/// along x, then y, then z, each pass over the block's cells in lanes; `largest` is the
/// greatest magnitude of those coefficients. Widened by the rounding of `value` and of
/// these f32 sums.
fn block_ceilings(
    spline: &BSpline,
    lo: [usize; 3],
    hi: [usize; 3],
    largest: f32,
    ceilings: &mut [[[f32; B]; B]; B],
) {
    let dims = spline.dims();
    // Past a partial block's last cell the window repeats its last coefficient: those
    // lanes are computed and never read.
    let taps: [[usize; W]; 3] = [0, 1, 2].map(|a| {
        let last = hi[a] - lo[a] + 2;
        std::array::from_fn(|m| mirror(lo[a] as i64 - 1 + m.min(last) as i64, dims[a]))
    });
    let c = spline.coefficients();
    let (nx, ny) = (dims[0], dims[1]);
    let mut along_x = [[[0.0f32; B]; W]; W];
    for (z, plane) in along_x.iter_mut().enumerate() {
        for (y, out) in plane.iter_mut().enumerate() {
            let row = &c[(taps[2][z] * ny + taps[1][y]) * nx..][..nx];
            let line: [f32; W] = std::array::from_fn(|m| row[taps[0][m]]);
            let shifted: [[f32; B]; 4] =
                std::array::from_fn(|q| std::array::from_fn(|i| line[i + q]));
            *out = bezier_max([&shifted[0], &shifted[1], &shifted[2], &shifted[3]]);
        }
    }
    let mut along_y = [[[0.0f32; B]; B]; W];
    for (out, plane) in along_y.iter_mut().zip(&along_x) {
        for (j, row) in out.iter_mut().enumerate() {
            *row = bezier_max([&plane[j], &plane[j + 1], &plane[j + 2], &plane[j + 3]]);
        }
    }
    // `value` rounds to f32 lanes, and so do these sums, each by a few 1e-7 of the
    // largest coefficient read.
    let slack = 2e-5 * largest;
    for (k, out) in ceilings.iter_mut().enumerate() {
        for (j, row) in out.iter_mut().enumerate() {
            let p = |q: usize| &along_y[k + q][j];
            *row = bezier_max([p(0), p(1), p(2), p(3)]).map(|v| v + slack);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::CubicVolume;

    fn spline(dims: [usize; 3], spacing: [f64; 3], f: impl Fn([f64; 3]) -> f64) -> BSpline {
        let mut data = Vec::new();
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    data.push(f([i, j, k].map(|c| c as f64)) as f32);
                }
            }
        }
        BSpline::interpolate(&CubicVolume::new(dims, spacing, data)).unwrap()
    }

    #[test]
    fn cells_marked_below_hold_only_values_below_and_match_the_cell_bound() {
        // 21 cells along x: blocks of 8, 8 and 5 cells, rows of three bytes.
        let dims = [22, 11, 9];
        let spacing = [0.5, 1.0, 2.0];
        let s = spline(dims, spacing, |p| {
            let d = [p[0] - 10.0, p[1] - 5.0, p[2] - 4.0];
            8.0 - (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
                + 0.7 * (p[0] * 1.3 + p[1] * 0.7).sin()
        });
        let iso = 2.0;
        let below = CellsBelow::of(&s, iso);
        assert_eq!(below.cells(), s.cells());
        let [cx, cy, cz] = s.cells();
        let (mut marked, mut bounded) = (0, 0);
        for k in 0..cz {
            for j in 0..cy {
                for i in 0..cx {
                    let cell = [i, j, k];
                    let hi = s.cell_range(cell).1;
                    if below.below(cell) {
                        marked += 1;
                        assert!(hi < iso + 1e-3, "{cell:?}: ceiling {hi}");
                        for q in 0..64 {
                            let f = [q % 4, (q / 4) % 4, q / 16].map(|d| d as f64 / 3.999);
                            let x = [0, 1, 2].map(|a| (cell[a] as f64 + f[a]) * spacing[a]);
                            assert!(s.value(x) < iso, "{x:?} in {cell:?}");
                        }
                    }
                    if hi < iso - 1e-3 {
                        bounded += 1;
                        assert!(below.below(cell), "{cell:?}: ceiling {hi}");
                    }
                }
            }
        }
        // Both sides of iso occur, and the blocks wholly below are decided whole.
        assert!(bounded > 100 && marked < cx * cy * cz, "{marked} {bounded}");
    }

    #[test]
    fn a_spline_wholly_above_or_below_marks_every_cell_or_none() {
        let s = spline([5, 4, 3], [1.0; 3], |p| p[0] + p[1] + p[2]);
        let none = CellsBelow::of(&s, -1.0);
        let all = CellsBelow::of(&s, 100.0);
        for k in 0..2 {
            for j in 0..3 {
                for i in 0..4 {
                    assert!(!none.below([i, j, k]));
                    assert!(all.below([i, j, k]));
                }
            }
        }
    }
}
