//! The tracers' view of the surface: per lattice point of a box, its object bit and, for a
//! band cell, its band slot, in one 32-bit word. A lattice point is stored at
//! (x, y >> sy, z >> sz), its other coordinates' parities following from x's (BCC: all
//! three share one parity, sy = sz = 1) or from x + y (FCC: the sum is even, sz = 1). A
//! tracer step's look-up is then a subtraction, a shift and a compare per axis, two
//! multiply-adds and one load, where the lattice's coset storage would also need a parity
//! test, a coset table and a multiply per coset. The slot is here because a model's
//! look-up through the band's bricks is two dependent loads, the second often a cache miss
//! on a large band: the step's own load already brings it. Memory: four bytes per sample,
//! over the box widened to hold the band cells just outside the volume.

use rayon::prelude::*;

use crate::lattice::{LatticeKind, LatticeLayout};

use super::band::SurfaceBand;
use super::classify::{Classification, OBJECT};

/// One lattice point's word: bit 0 the object bit, the rest the band slot + 1 (0: not a
/// band cell).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TraceCell(u32);

impl TraceCell {
    /// Outside the box: no object, no band cell.
    const EMPTY: TraceCell = TraceCell(0);

    #[inline(always)]
    pub fn is_object(self) -> bool {
        self.0 & OBJECT as u32 != 0
    }

    #[inline(always)]
    pub fn is_band(self) -> bool {
        self.0 > 1
    }

    /// The band slot (`SurfaceBand::slot`) of a band cell.
    #[inline(always)]
    pub fn slot(self) -> Option<usize> {
        (self.0 >> 1).checked_sub(1).map(|s| s as usize)
    }
}

#[derive(Debug, Clone)]
pub struct TraceCells {
    /// The box's lowest corner, even on BCC and FCC (so an offset from it has the point's
    /// parities).
    lo: [i64; 3],
    /// Per axis, the shift of the offset from lo.
    shifts: [u32; 3],
    /// Per axis, the number of shifted offsets, as unsigned for the one-compare box test.
    dims: [u64; 3],
    /// Storage strides along y and z (x is 1).
    strides: [usize; 2],
    cells: Vec<TraceCell>,
}

impl TraceCells {
    /// The classification's object bits over its box widened by one coset stride (the
    /// reach of a face neighbour, so that every band cell has a place), with the slot of
    /// every band cell. Band cells are samples or face neighbours of samples.
    pub fn new(classification: &Classification, band: &SurfaceBand) -> Self {
        let layout: &LatticeLayout = classification.layout();
        let kind = layout.kind();
        let s = kind.coset_stride();
        let lo = layout.lo().map(|c| (c - s).div_euclid(s) * s);
        let hi = layout.hi().map(|c| c + s);
        let shifts = match kind {
            LatticeKind::Cc => [0, 0, 0],
            LatticeKind::Bcc => [0, 1, 1],
            LatticeKind::Fcc => [0, 0, 1],
        };
        let dims = [0, 1, 2].map(|a| (((hi[a] - lo[a]) >> shifts[a]) + 1) as u64);
        let strides = [dims[0] as usize, (dims[0] * dims[1]) as usize];
        let mut grid = TraceCells {
            lo,
            shifts,
            dims,
            strides,
            cells: Vec::new(),
        };
        // Coset rows along x: a coset's points are a stride apart in x, so 2 (BCC, FCC) or
        // 1 (CC) apart in storage. Each coset z-slice fills rows of one storage plane, so
        // the planes fill in parallel.
        let data = classification.flags();
        let plane = grid.strides[1];
        let mut slices_of_plane = vec![Vec::new(); dims[2] as usize];
        for coset in layout.cosets() {
            for k in 0..coset.dims[2] {
                let z = coset.first[2] + s * k as i64;
                slices_of_plane[((z - lo[2]) >> shifts[2]) as usize].push((coset, k));
            }
        }
        // A band cell holds at least 60 bytes elsewhere (key, models, bricks): 2³¹ of
        // them cannot be in memory.
        assert!(band.len() < (1 << 31) - 1, "{} band cells", band.len());
        // The band cells' words by plane, so that each plane's fill also sets its slots.
        let mut band_of_plane: Vec<Vec<(u32, u32)>> = vec![Vec::new(); dims[2] as usize];
        let mut outside = 0;
        for (slot, p) in band.points().enumerate() {
            match grid.index(p) {
                Some(i) => band_of_plane[i / plane].push(((i % plane) as u32, slot as u32)),
                None => outside += 1,
            }
        }
        debug_assert_eq!(outside, 0, "band cells beyond a face neighbour of the box");
        let placed = &grid;
        let mut cells = vec![TraceCell::EMPTY; (dims[0] * dims[1] * dims[2]) as usize];
        cells
            .par_chunks_mut(plane)
            .zip(slices_of_plane.par_iter().zip(&band_of_plane))
            .enumerate()
            .for_each(|(r2, (out, (slices, band_cells)))| {
                for &(coset, k) in slices {
                    let [nx, ny, _] = coset.dims;
                    for j in 0..ny {
                        let from = coset.base + (k * ny + j) * nx;
                        let first = [
                            coset.first[0],
                            coset.first[1] + s * j as i64,
                            coset.first[2] + s * k as i64,
                        ];
                        let to = placed
                            .index(first)
                            .expect("a sample lies in the widened box")
                            - r2 * plane;
                        for (i, &f) in data[from..from + nx].iter().enumerate() {
                            out[to + i * s as usize] = TraceCell((f & OBJECT) as u32);
                        }
                    }
                }
                for &(i, slot) in band_cells {
                    out[i as usize].0 |= (slot + 1) << 1;
                }
            });
        grid.cells = cells;
        grid
    }

    /// Where lattice point p's flags are (p must be a lattice point).
    #[inline(always)]
    fn index(&self, p: [i64; 3]) -> Option<usize> {
        // A point below lo wraps to a huge offset: one compare per axis.
        let r = [0, 1, 2].map(|a| p[a].wrapping_sub(self.lo[a]) as u64 >> self.shifts[a]);
        if (r[0] >= self.dims[0]) | (r[1] >= self.dims[1]) | (r[2] >= self.dims[2]) {
            return None;
        }
        Some(r[0] as usize + r[1] as usize * self.strides[0] + r[2] as usize * self.strides[1])
    }

    /// Lattice point p's word; empty outside the box, where no band cell is.
    #[inline(always)]
    pub fn get(&self, p: [i64; 3]) -> TraceCell {
        self.index(p).map_or(TraceCell::EMPTY, |i| self.cells[i])
    }

    pub fn bytes(&self) -> usize {
        self.cells.len() * std::mem::size_of::<TraceCell>()
    }
}
