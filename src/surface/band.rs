//! The smooth surface's storage: only the band cells (every cell touching an object
//! surface face, on either side, including cells just outside the lattice box), each with
//! its int8 coefficient, found in O(1) through a two-level grid of bricks.
//!
//! The band's bounding box is cut into bricks of 4 cube sides. A brick table (4 bytes per
//! brick) names each brick holding band cells, and such a brick has a slot table with one
//! u32 per lattice point in it (64 per coset: CC 64, BCC 128, FCC 256). A look-up is two
//! loads, and cells are numbered brick by brick, so the rays of one tile, which meet the
//! same few bricks, find their cells, coefficients and models close together. Bricks
//! rather than a hash of the packed points: a hash scatters neighbouring cells, so its
//! probes would miss the cache on every step.
//!
//! Memory per band cell: 8 bytes of key and 1 of coefficient, plus the slot tables of the
//! bricks it shares with its neighbours (`SurfaceBand::bytes` counts it, and
//! `cargo bench --bench surface` reports it).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

use rayon::prelude::*;

use crate::lattice::LatticeKind;

use super::coefficient::dequantize;

/// A lattice point packed in 63 bits: 21 bits per axis with an offset of 2^20.
pub type BandKey = u64;

const AXIS_BITS: u32 = 21;
const AXIS_OFFSET: i64 = 1 << 20;

/// Packs a lattice point with every coordinate in [−2^20, 2^20).
#[inline]
pub fn pack(p: [i64; 3]) -> BandKey {
    let m = (1u64 << AXIS_BITS) - 1;
    let f = |c: i64| ((c + AXIS_OFFSET) as u64) & m;
    f(p[0]) | (f(p[1]) << AXIS_BITS) | (f(p[2]) << (2 * AXIS_BITS))
}

#[inline]
pub fn unpack(k: BandKey) -> [i64; 3] {
    let m = (1u64 << AXIS_BITS) - 1;
    let f = |v: u64| (v & m) as i64 - AXIS_OFFSET;
    [f(k), f(k >> AXIS_BITS), f(k >> (2 * AXIS_BITS))]
}

/// Whether every coordinate can be packed.
pub fn packable(p: [i64; 3]) -> bool {
    p.iter().all(|&c| (-AXIS_OFFSET..AXIS_OFFSET).contains(&c))
}

/// Brick side in cube sides: 4³ points per coset.
const BRICK_CUBES: i64 = 4;
const _: () = assert!(
    BRICK_CUBES.count_ones() == 1,
    "the brick side is a power of two"
);
/// Points per coset in a brick.
const PER_COSET: usize = (BRICK_CUBES * BRICK_CUBES * BRICK_CUBES) as usize;
/// A slot or brick that holds nothing.
const NONE: u32 = u32::MAX;

#[derive(Debug, Clone)]
pub struct SurfaceBand {
    kind: LatticeKind,
    keys: Vec<BandKey>,
    /// In slot order; set when the band is built from estimates, or later by
    /// `set_coefficients` when they are computed on first use.
    coeffs: OnceLock<Vec<i8>>,
    /// log2 of the coset stride (0 for CC, 1 for BCC and FCC).
    shift: u32,
    /// The brick grid: lowest corner (lattice units, a multiple of the brick side) and
    /// size in bricks.
    origin: [i64; 3],
    dims: [usize; 3],
    /// Per brick, its ordinal among the bricks holding band cells, or NONE.
    bricks: Vec<u32>,
    /// Per occupied brick, `points_per_brick` slots (NONE for a point not in the band).
    slots: Vec<u32>,
}

impl SurfaceBand {
    /// A band of the points `keys` of a `kind` lattice, in any order and repeated or not,
    /// whose coefficients are set later (`set_coefficients`); until then `coefficient`
    /// answers None. The keys are dropped once placed (each point is rebuilt from its
    /// place), so a large band's placing holds its points once.
    pub fn without_coefficients(kind: LatticeKind, keys: Vec<BandKey>) -> Self {
        Self::placed(kind, keys)
    }

    /// The band's points brick by brick, each brick's in its slot-table order: a bit per
    /// place of every brick's table marks the points (repeats fall together), and the
    /// marked places in brick order are the slot order; linear in the points, in
    /// parallel, holding the keys only until they are marked.
    fn placed(kind: LatticeKind, keys: Vec<BandKey>) -> Self {
        let shift = kind.coset_stride().trailing_zeros();
        let side = BRICK_CUBES << shift;
        // The points' bounding box, each thread's then merged.
        let widen = |(l0, h0): ([i64; 3], [i64; 3]), (l1, h1): ([i64; 3], [i64; 3])| {
            (
                [0, 1, 2].map(|a| l0[a].min(l1[a])),
                [0, 1, 2].map(|a| h0[a].max(h1[a])),
            )
        };
        let empty = || ([i64::MAX; 3], [i64::MIN; 3]);
        let (lo, hi) = keys
            .par_iter()
            .with_min_len(1 << 14)
            .map(|&k| (unpack(k), unpack(k)))
            .reduce(empty, widen);
        let (lo, hi) = if keys.is_empty() {
            ([0; 3], [0; 3])
        } else {
            (lo, hi)
        };
        let origin = lo.map(|c| c.div_euclid(side) * side);
        let dims = [0, 1, 2].map(|a| ((hi[a] - origin[a]) / side + 1) as usize);
        let mut band = SurfaceBand {
            kind,
            keys: Vec::new(),
            coeffs: OnceLock::new(),
            shift,
            origin,
            dims,
            bricks: vec![NONE; dims[0] * dims[1] * dims[2]],
            slots: Vec::new(),
        };
        let per_brick = band.points_per_brick();
        // At most four words: 64 places a coset, at most four cosets (FCC).
        let words = per_brick / 64;
        let marks: Vec<AtomicU64> = (0..band.bricks.len() * words)
            .map(|_| AtomicU64::new(0))
            .collect();
        keys.par_iter().with_min_len(1 << 14).for_each(|&k| {
            let (brick, local) = band
                .place(unpack(k))
                .expect("every band point is in the grid");
            marks[brick * words + local / 64].fetch_or(1 << (local % 64), Ordering::Relaxed);
        });
        drop(keys);
        let mask = |brick: usize| -> [u64; 4] {
            std::array::from_fn(|w| {
                if w < words {
                    marks[brick * words + w].load(Ordering::Relaxed)
                } else {
                    0
                }
            })
        };
        // Occupied bricks numbered in brick order, with the slot of each one's first point.
        let mut occupied = Vec::new();
        let mut count = 0u32;
        for (brick, ordinal) in band.bricks.iter_mut().enumerate() {
            let points: u32 = mask(brick).iter().map(|w| w.count_ones()).sum();
            if points > 0 {
                *ordinal = occupied.len() as u32;
                occupied.push((brick, count));
                count += points;
            }
        }
        let mut slots = vec![NONE; occupied.len() * per_brick];
        slots
            .par_chunks_mut(per_brick)
            .zip(&occupied)
            .for_each(|(table, &(brick, first))| {
                for (slot, local) in (first..).zip(marked(mask(brick))) {
                    table[local] = slot;
                }
            });
        let offsets = band.brick_offsets();
        band.keys = occupied
            .par_iter()
            .flat_map_iter(|&(brick, _)| {
                let corner = band.brick_corner(brick);
                let offsets = &offsets;
                marked(mask(brick))
                    .map(move |local| pack([0, 1, 2].map(|a| corner[a] + offsets[local][a])))
            })
            .collect();
        band.slots = slots;
        band
    }

    /// Sets the coefficients, one per slot in slot order, unless they are set already.
    pub fn set_coefficients(&self, coeffs: Vec<i8>) {
        debug_assert_eq!(coeffs.len(), self.keys.len());
        let _ = self.coeffs.set(coeffs);
    }

    /// Whether the coefficients are set.
    pub fn has_coefficients(&self) -> bool {
        self.coeffs.get().is_some()
    }

    fn points_per_brick(&self) -> usize {
        PER_COSET * self.kind.cosets().len()
    }

    /// The brick of lattice point p and p's place in its slot table (coset, then the
    /// coset's 4³ points x fastest), or None when p lies outside the brick grid or is not
    /// a lattice point. The brick side is a power of two (4 or 8 lattice units), so this is
    /// shifts and masks: it runs on every tracer step near the surface and some sixty
    /// times per model fit.
    #[inline(always)]
    pub(super) fn place(&self, p: [i64; 3]) -> Option<(usize, usize)> {
        let log_side = BRICK_CUBES.trailing_zeros() + self.shift;
        let r = [0, 1, 2].map(|a| p[a].wrapping_sub(self.origin[a]) as u64);
        // A negative offset wraps to a huge one: one unsigned compare per axis.
        let b = r.map(|c| (c >> log_side) as usize);
        if b[0] >= self.dims[0] || b[1] >= self.dims[1] || b[2] >= self.dims[2] {
            return None;
        }
        // The coset from the parities (the grid origin is even, so r has p's parities).
        let coset = match self.kind {
            LatticeKind::Cc => 0,
            LatticeKind::Bcc if ((r[0] ^ r[1]) | (r[1] ^ r[2])) & 1 != 0 => return None,
            LatticeKind::Bcc => (r[0] & 1) as usize,
            LatticeKind::Fcc if (r[0] ^ r[1] ^ r[2]) & 1 != 0 => return None,
            LatticeKind::Fcc => (((r[0] & 1) << 1) | (r[1] & 1)) as usize,
        };
        let mask = (1u64 << log_side) - 1;
        let l = r.map(|c| ((c & mask) >> self.shift) as usize);
        let brick = (b[2] * self.dims[1] + b[1]) * self.dims[0] + b[0];
        let n = BRICK_CUBES as usize;
        Some((brick, coset * PER_COSET + (l[2] * n + l[1]) * n + l[0]))
    }

    /// Bricks in the band's grid.
    pub(super) fn brick_count(&self) -> usize {
        self.bricks.len()
    }

    /// Lattice points a brick holds: its slot table's length.
    pub(super) fn brick_points(&self) -> usize {
        self.points_per_brick()
    }

    /// The ordinal of a brick holding band cells, None for one that holds none.
    #[inline(always)]
    pub(super) fn brick_ordinal(&self, brick: usize) -> Option<usize> {
        let ordinal = self.bricks[brick];
        (ordinal != NONE).then_some(ordinal as usize)
    }

    /// The slot at `local` in the table of the brick with that ordinal, if a band cell.
    #[inline(always)]
    pub(super) fn slot_in(&self, ordinal: usize, local: usize) -> Option<usize> {
        let slot = self.slots[ordinal * self.points_per_brick() + local];
        (slot != NONE).then_some(slot as usize)
    }

    /// The lowest corner of `brick`, a lattice point (the grid's origin is even).
    pub(super) fn brick_corner(&self, brick: usize) -> [i64; 3] {
        let side = BRICK_CUBES << self.shift;
        let b = [
            brick % self.dims[0],
            (brick / self.dims[0]) % self.dims[1],
            brick / (self.dims[0] * self.dims[1]),
        ];
        [0, 1, 2].map(|a| self.origin[a] + b[a] as i64 * side)
    }

    /// Per place of a brick's slot table, its point's offset from the brick's corner: the
    /// inverse of `place`.
    pub(super) fn brick_offsets(&self) -> Vec<[i64; 3]> {
        let n = BRICK_CUBES as usize;
        (0..self.points_per_brick())
            .map(|local| {
                let (coset, l) = (local / PER_COSET, local % PER_COSET);
                let l = [l % n, (l / n) % n, l / (n * n)];
                // The parities `place` reads the coset from.
                let parity = match self.kind {
                    LatticeKind::Cc => [0, 0, 0],
                    LatticeKind::Bcc => [coset as i64; 3],
                    LatticeKind::Fcc => [[0, 0, 0], [0, 1, 1], [1, 0, 1], [1, 1, 0]][coset],
                };
                [0, 1, 2].map(|a| ((l[a] as i64) << self.shift) + parity[a])
            })
            .collect()
    }

    pub fn len(&self) -> usize {
        self.keys.len()
    }

    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// The slot of lattice point p, if it is a band cell. Inlined into its callers: the
    /// model fits call it per neighbour, where a call's register saves would cost a good
    /// part of the look-up.
    #[inline(always)]
    pub fn slot(&self, p: [i64; 3]) -> Option<usize> {
        let (brick, local) = self.place(p)?;
        let ordinal = self.bricks[brick];
        if ordinal == NONE {
            return None;
        }
        let slot = self.slots[ordinal as usize * self.points_per_brick() + local];
        (slot != NONE).then_some(slot as usize)
    }

    /// The raw coefficient of lattice point p, if it is a band cell.
    #[inline(always)]
    pub fn coefficient(&self, p: [i64; 3]) -> Option<i8> {
        let slot = self.slot(p)?;
        self.coefficients().get(slot).copied()
    }

    /// The distance in cube sides (positive inside) of band cell p.
    pub fn distance(&self, p: [i64; 3]) -> Option<f64> {
        self.coefficient(p).map(dequantize)
    }

    /// Every band cell's packed point, in slot order.
    pub fn keys(&self) -> &[BandKey] {
        &self.keys
    }

    pub fn point(&self, slot: usize) -> [i64; 3] {
        unpack(self.keys[slot])
    }

    /// The coefficients in slot order; empty while they are not set.
    pub fn coefficients(&self) -> &[i8] {
        self.coeffs.get().map_or(&[], Vec::as_slice)
    }

    /// Every band cell's lattice point, in slot order.
    pub fn points(&self) -> impl Iterator<Item = [i64; 3]> + '_ {
        self.keys.iter().map(|&k| unpack(k))
    }

    /// Bytes held: the arrays plus the brick and slot tables.
    pub fn bytes(&self) -> usize {
        self.keys.capacity() * 8
            + self.coeffs.get().map_or(0, Vec::capacity)
            + self.bricks.capacity() * 4
            + self.slots.capacity() * 4
    }
}

/// The set bits of `words`, in order.
fn marked(words: [u64; 4]) -> impl Iterator<Item = usize> {
    words.into_iter().enumerate().flat_map(|(w, word)| {
        let mut bits = word;
        std::iter::from_fn(move || {
            (bits != 0).then(|| {
                let bit = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                w * 64 + bit
            })
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_in_any_order_and_repeated_give_one_band_in_brick_order() {
        let points: Vec<[i64; 3]> = (0..400)
            .map(|i| [(i * 7) % 23, (i * 5) % 19, (i * 3) % 17].map(|c| 2 * c - 18))
            .collect();
        let mut keys: Vec<BandKey> = points.iter().map(|&p| pack(p)).collect();
        let band = SurfaceBand::without_coefficients(LatticeKind::Cc, keys.clone());
        keys.reverse();
        keys.extend(keys.clone());
        let again = SurfaceBand::without_coefficients(LatticeKind::Cc, keys.clone());
        assert_eq!(band.keys(), again.keys());
        let mut distinct = keys.clone();
        distinct.sort_unstable();
        distinct.dedup();
        assert_eq!(band.len(), distinct.len());
        for (slot, p) in band.points().enumerate() {
            assert_eq!(band.slot(p), Some(slot));
        }
        // Slot order is brick order, each brick's points in their table's order.
        let places: Vec<_> = band.points().map(|p| band.place(p).unwrap()).collect();
        assert!(places.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(band.coefficient(points[0]), None);
        band.set_coefficients((0..band.len()).map(|i| (i % 100) as i8).collect());
        assert_eq!(band.coefficient(band.point(7)), Some(7));
    }

    #[test]
    fn brick_offsets_invert_place_on_every_lattice() {
        for kind in [LatticeKind::Cc, LatticeKind::Bcc, LatticeKind::Fcc] {
            let s = kind.coset_stride();
            let keys = [pack([-3 * s, 2 * s, 0]), pack([5 * s, -4 * s, 9 * s])];
            let band = SurfaceBand::without_coefficients(kind, keys.to_vec());
            let offsets = band.brick_offsets();
            assert_eq!(offsets.len(), band.brick_points());
            for brick in 0..band.brick_count() {
                let corner = band.brick_corner(brick);
                for (local, d) in offsets.iter().enumerate() {
                    let p = [0, 1, 2].map(|a| corner[a] + d[a]);
                    assert_eq!(band.place(p), Some((brick, local)), "{kind:?} {p:?}");
                }
            }
        }
    }
}
