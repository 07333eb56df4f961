//! The tracers' view of the classification: the object and band bits of every integer
//! point of a box, lattice point or not, one byte each. A tracer step's look-up is then a
//! subtraction and a compare per axis, two multiply-adds and one load; the lattice's coset
//! storage also needs a parity test, a coset table and three shifts, 40 of a step's 93
//! instructions on the paper's case (callgrind). BCC and FCC fill half the points, so this
//! takes 2 bytes per sample there (1 on CC); the classification it replaces took 1.

use crate::lattice::LatticeLayout;

use super::classify::{Classification, OBJECT};

/// The band bit: the point is a band cell.
pub const BAND: u8 = 2;

#[derive(Debug, Clone)]
pub struct TraceFlags {
    lo: [i64; 3],
    /// Points per axis, as unsigned for the one-compare box test.
    dims: [u64; 3],
    /// Storage strides of y and z (x is 1).
    strides: [usize; 2],
    flags: Vec<u8>,
}

impl TraceFlags {
    /// The classification's object bits over its box widened by one coset stride (the
    /// reach of a face neighbour, so that every band cell has a place), with the band bit
    /// of every given point. The points must be samples or face neighbours of samples, as
    /// band cells are.
    pub fn new(classification: &Classification, band: impl Iterator<Item = [i64; 3]>) -> Self {
        let layout: &LatticeLayout = classification.layout();
        let s = layout.kind().coset_stride();
        let lo = layout.lo().map(|c| c - s);
        let hi = layout.hi().map(|c| c + s);
        let dims = [0, 1, 2].map(|a| (hi[a] - lo[a] + 1) as u64);
        let strides = [dims[0] as usize, (dims[0] * dims[1]) as usize];
        let mut grid = TraceFlags {
            lo,
            dims,
            strides,
            flags: vec![0; (dims[0] * dims[1] * dims[2]) as usize],
        };
        // Coset rows along x: every stride-th point of a dense row.
        let data = classification.flags();
        for coset in layout.cosets() {
            let [nx, ny, nz] = coset.dims;
            for k in 0..nz {
                for j in 0..ny {
                    let from = coset.base + (k * ny + j) * nx;
                    let first = [
                        coset.first[0],
                        coset.first[1] + s * j as i64,
                        coset.first[2] + s * k as i64,
                    ];
                    let to = grid.index(first).expect("a sample lies in the widened box");
                    for (i, &f) in data[from..from + nx].iter().enumerate() {
                        grid.flags[to + i * s as usize] = f & OBJECT;
                    }
                }
            }
        }
        let mut outside = 0;
        for p in band {
            match grid.index(p) {
                Some(i) => grid.flags[i] |= BAND,
                None => outside += 1,
            }
        }
        debug_assert_eq!(outside, 0, "band cells beyond a face neighbour of the box");
        grid
    }

    #[inline(always)]
    fn index(&self, p: [i64; 3]) -> Option<usize> {
        // A point below lo wraps to a huge offset: one compare per axis.
        let r = [0, 1, 2].map(|a| p[a].wrapping_sub(self.lo[a]) as u64);
        if (r[0] >= self.dims[0]) | (r[1] >= self.dims[1]) | (r[2] >= self.dims[2]) {
            return None;
        }
        Some(r[0] as usize + r[1] as usize * self.strides[0] + r[2] as usize * self.strides[1])
    }

    /// The flags of point p (`OBJECT`, `BAND`); 0 outside the box, where no band cell is.
    #[inline(always)]
    pub fn get(&self, p: [i64; 3]) -> u8 {
        self.index(p).map_or(0, |i| self.flags[i])
    }

    pub fn bytes(&self) -> usize {
        self.flags.len()
    }
}
