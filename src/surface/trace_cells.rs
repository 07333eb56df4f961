//! The tracers' view of the surface: per lattice point its object bit and, for a band
//! cell, its band slot, in one 32-bit word, kept in the band's own bricks. A brick that
//! holds band cells stores one object bit per point beside the band's marks; a
//! brick that holds none is on one side of the surface throughout (two points of a brick
//! on both sides would be joined by a path of face neighbours inside it, and the step
//! where the path crosses would be a band cell), so one bit says which. Every object point
//! lies in the band's bounding box (the object point furthest along an axis, either way,
//! has a face neighbour further still that is not object, so it is a band cell), so
//! outside the brick grid nothing is object. Memory: a bit per point of the band's bricks
//! and a bit per brick, where a dense grid over the box would hold four bytes per sample.

use rayon::prelude::*;

use super::band::SurfaceBand;

/// One lattice point's word: bit 0 the object bit, the rest the band slot + 1 (0: not a
/// band cell).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TraceCell(u32);

impl TraceCell {
    /// Outside the band's bricks: no object, no band cell.
    const EMPTY: TraceCell = TraceCell(0);

    #[inline(always)]
    pub fn is_object(self) -> bool {
        self.0 & 1 != 0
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
    /// Per brick holding band cells (by the band's ordinal), its points' object bits in
    /// the order of its places.
    object: Vec<u64>,
    words_per_brick: usize,
    /// Per brick of the band's grid holding no band cell, whether its points are object.
    uniform: Vec<u64>,
}

impl TraceCells {
    /// The object bits of every brick of the band's grid (`objects`, as `band_of` gives
    /// them): point by point in the bricks that hold band cells, one bit for the others.
    pub fn from_objects(band: &SurfaceBand, objects: &[u64]) -> Self {
        let grid = band.grid();
        let words_per_brick = grid.words();
        let bricks = grid.len();
        let banded: Vec<usize> = (0..bricks)
            .filter(|&b| band.brick_ordinal(b).is_some())
            .collect();
        debug_assert_eq!(banded.len(), band.banded_bricks());
        let object = banded
            .iter()
            .flat_map(|&b| &objects[b * words_per_brick..][..words_per_brick])
            .copied()
            .collect();
        let mut uniform = vec![0u64; bricks.div_ceil(64)];
        uniform.par_iter_mut().enumerate().for_each(|(w, word)| {
            for brick in 64 * w..(64 * w + 64).min(bricks) {
                let bits = &objects[brick * words_per_brick..][..words_per_brick];
                let object = band.brick_ordinal(brick).is_none() && bits.iter().any(|&b| b != 0);
                *word |= (object as u64) << (brick % 64);
            }
        });
        TraceCells {
            object,
            words_per_brick,
            uniform,
        }
    }

    /// Lattice point p's word (p must be a lattice point of the band's kind).
    #[inline(always)]
    pub fn get(&self, band: &SurfaceBand, p: [i64; 3]) -> TraceCell {
        let Some((brick, local)) = band.place(p) else {
            return TraceCell::EMPTY;
        };
        match band.brick_ordinal(brick) {
            None => TraceCell((self.uniform[brick / 64] >> (brick % 64)) as u32 & 1),
            Some(ordinal) => {
                let word = self.object[ordinal * self.words_per_brick + local / 64];
                let object = (word >> (local % 64)) as u32 & 1;
                let slot = band
                    .slot_in(ordinal, local)
                    .map_or(0, |s| (s as u32 + 1) << 1);
                TraceCell(object | slot)
            }
        }
    }

    pub fn bytes(&self) -> usize {
        (self.object.len() + self.uniform.len()) * std::mem::size_of::<u64>()
    }
}
