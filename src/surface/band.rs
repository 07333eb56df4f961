//! The smooth surface's storage: only the band cells (every cell touching an object
//! surface face, on either side, including cells just outside the lattice box), each with
//! its int8 coefficient, found in O(1) through a two-level grid of bricks.
//!
//! The band's bounding box is cut into bricks of 4 cube sides. A brick table (4 bytes per
//! brick) names each brick holding band cells, and such a brick keeps one bit per lattice
//! point in it (64 per coset: CC 64, BCC 128, FCC 256) and the slot of the first band cell
//! of each word: a cell's slot is that plus the marked bits before it (one popcount).
//! Cells are numbered brick by brick, so the rays of one tile, which meet the same few
//! bricks, find their cells, coefficients and models close together. Bricks rather than a
//! hash of the packed points: a hash scatters neighbouring cells, so its probes would miss
//! the cache on every step.
//!
//! Memory per band cell: 8 bytes of key and 1 of coefficient, plus 48 bytes per brick
//! holding band cells (`SurfaceBand::bytes` counts it, and `cargo bench --bench surface`
//! reports it).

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
/// Coset steps along a brick's side.
pub(super) const BRICK_STEPS: i64 = BRICK_CUBES;
/// Points per coset in a brick.
pub(super) const PER_COSET: usize = (BRICK_CUBES * BRICK_CUBES * BRICK_CUBES) as usize;
/// A brick that holds no band cell.
const NONE: u32 = u32::MAX;

/// The grid of bricks over a box of lattice points: where a point's brick is and its place
/// in the brick (coset, then the coset's 4³ points x fastest), one bit of the brick's
/// words (64 places a word: one word a coset).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BrickGrid {
    kind: LatticeKind,
    /// log2 of the coset stride (0 for CC, 1 for BCC and FCC).
    shift: u32,
    /// Lowest corner (lattice units, a multiple of the brick side) and size in bricks.
    origin: [i64; 3],
    dims: [usize; 3],
}

impl BrickGrid {
    /// The bricks covering the lattice points in [lo, hi] (inclusive, lattice units); one
    /// brick at the origin when the box is empty (lo > hi).
    pub fn covering(kind: LatticeKind, lo: [i64; 3], hi: [i64; 3]) -> Self {
        let shift = kind.coset_stride().trailing_zeros();
        let side = BRICK_CUBES << shift;
        let (lo, hi) = if (0..3).any(|a| lo[a] > hi[a]) {
            ([0; 3], [0; 3])
        } else {
            (lo, hi)
        };
        let origin = lo.map(|c| c.div_euclid(side) * side);
        let dims = [0, 1, 2].map(|a| ((hi[a] - origin[a]) / side + 1) as usize);
        BrickGrid {
            kind,
            shift,
            origin,
            dims,
        }
    }

    /// Bricks along each axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Bricks in the grid.
    pub fn len(&self) -> usize {
        self.dims.iter().product()
    }

    /// Words of places per brick: one per coset.
    pub fn words(&self) -> usize {
        self.kind.cosets().len()
    }

    /// Lattice points a brick holds.
    pub fn points_per_brick(&self) -> usize {
        PER_COSET * self.words()
    }

    /// The brick's coset index (its word) of a lattice point, from its parities (the
    /// grid's origin is even, so offsets from it keep them).
    #[inline(always)]
    pub fn coset_of(&self, p: [i64; 3]) -> usize {
        match self.kind {
            LatticeKind::Cc => 0,
            LatticeKind::Bcc => (p[0] & 1) as usize,
            LatticeKind::Fcc => (((p[0] & 1) << 1) | (p[1] & 1)) as usize,
        }
    }

    /// Lattice coordinate c's column along axis `a`, in coset steps from the grid's
    /// origin: its brick column is this over `BRICK_STEPS` (floor), its column within
    /// the brick the remainder.
    #[inline(always)]
    pub fn step_column(&self, a: usize, c: i64) -> i64 {
        (c - self.origin[a]) >> self.shift
    }

    /// The brick of lattice point p and p's place in it, or None when p lies outside the
    /// grid or is not a lattice point. The brick side is a power of two (4 or 8 lattice
    /// units), so this is shifts and masks: it runs on every tracer step near the surface
    /// and some sixty times per model fit.
    #[inline(always)]
    pub fn place(&self, p: [i64; 3]) -> Option<(usize, usize)> {
        let log_side = BRICK_CUBES.trailing_zeros() + self.shift;
        let r = [0, 1, 2].map(|a| p[a].wrapping_sub(self.origin[a]) as u64);
        // A negative offset wraps to a huge one: one unsigned compare per axis.
        let b = r.map(|c| (c >> log_side) as usize);
        if b[0] >= self.dims[0] || b[1] >= self.dims[1] || b[2] >= self.dims[2] {
            return None;
        }
        let parity_ok = match self.kind {
            LatticeKind::Cc => true,
            LatticeKind::Bcc => ((r[0] ^ r[1]) | (r[1] ^ r[2])) & 1 == 0,
            LatticeKind::Fcc => (r[0] ^ r[1] ^ r[2]) & 1 == 0,
        };
        if !parity_ok {
            return None;
        }
        let mask = (1u64 << log_side) - 1;
        let l = r.map(|c| ((c & mask) >> self.shift) as usize);
        let brick = (b[2] * self.dims[1] + b[1]) * self.dims[0] + b[0];
        Some((brick, self.coset_of(p) * PER_COSET + local_of(l)))
    }

    /// The lowest corner of `brick`, a lattice point (the grid's origin is even).
    pub fn brick_corner(&self, brick: usize) -> [i64; 3] {
        let side = BRICK_CUBES << self.shift;
        let b = [
            brick % self.dims[0],
            (brick / self.dims[0]) % self.dims[1],
            brick / (self.dims[0] * self.dims[1]),
        ];
        [0, 1, 2].map(|a| self.origin[a] + b[a] as i64 * side)
    }

    /// Per place of a brick, its point's offset from the brick's corner: the inverse of
    /// `place`.
    pub fn brick_offsets(&self) -> Vec<[i64; 3]> {
        let n = BRICK_CUBES as usize;
        (0..self.points_per_brick())
            .map(|local| {
                let (coset, l) = (local / PER_COSET, local % PER_COSET);
                let l = [l % n, (l / n) % n, l / (n * n)];
                // The parities `coset_of` reads the coset from.
                let parity = match self.kind {
                    LatticeKind::Cc => [0, 0, 0],
                    LatticeKind::Bcc => [coset as i64; 3],
                    LatticeKind::Fcc => [[0, 0, 0], [0, 1, 1], [1, 0, 1], [1, 1, 0]][coset],
                };
                [0, 1, 2].map(|a| ((l[a] as i64) << self.shift) + parity[a])
            })
            .collect()
    }
}

/// A point's place within its coset's 4³ points of a brick, from its columns there.
#[inline(always)]
fn local_of(l: [usize; 3]) -> usize {
    let n = BRICK_CUBES as usize;
    (l[2] * n + l[1]) * n + l[0]
}

/// A brick holding band cells: which of its places are band cells, and the slot of the
/// first band cell of each word (the others follow in place order).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct BandBrick {
    marks: [u64; 4],
    first: [u32; 4],
    /// Its index in the grid.
    brick: u32,
}

#[derive(Debug, Clone)]
pub struct SurfaceBand {
    grid: BrickGrid,
    /// The band cells' lowest and highest coordinates (lattice units).
    bounds: ([i64; 3], [i64; 3]),
    /// Band cells in all.
    len: usize,
    /// Every band cell's packed point in slot order, made when first asked for: hits
    /// marched on the reconstruction never ask.
    keys: OnceLock<Vec<BandKey>>,
    /// In slot order; set when the band is built from estimates, or later by
    /// `set_coefficients` when they are computed on first use.
    coeffs: OnceLock<Vec<i8>>,
    /// Per brick, its ordinal among the bricks holding band cells, or NONE.
    bricks: Vec<u32>,
    /// Per brick holding band cells, by ordinal.
    banded: Vec<BandBrick>,
}

impl SurfaceBand {
    /// The band whose cells are the set bits of `marks` (`grid.words()` words per brick
    /// of `grid`, in brick order), numbered brick by brick in place order, with the cells'
    /// lowest and highest coordinates `bounds`; its coefficients are set later
    /// (`set_coefficients`), until then `coefficient` answers None.
    pub fn from_marks(grid: BrickGrid, marks: &[u64], bounds: ([i64; 3], [i64; 3])) -> Self {
        let words = grid.words();
        debug_assert_eq!(marks.len(), grid.len() * words);
        let mut bricks = vec![NONE; grid.len()];
        let mut banded = Vec::new();
        let mut count = 0u32;
        for (brick, ordinal) in bricks.iter_mut().enumerate() {
            let m = &marks[brick * words..][..words];
            if m.iter().all(|&w| w == 0) {
                continue;
            }
            *ordinal = banded.len() as u32;
            let mut b = BandBrick {
                marks: [0; 4],
                first: [0; 4],
                brick: brick as u32,
            };
            for (w, &word) in m.iter().enumerate() {
                b.marks[w] = word;
                b.first[w] = count;
                count += word.count_ones();
            }
            banded.push(b);
        }
        SurfaceBand {
            grid,
            bounds,
            len: count as usize,
            keys: OnceLock::new(),
            coeffs: OnceLock::new(),
            bricks,
            banded,
        }
    }

    /// Every band cell's packed point, brick by brick in place order.
    fn collect_keys(&self) -> Vec<BandKey> {
        let offsets = self.grid.brick_offsets();
        self.banded
            .par_iter()
            .flat_map_iter(|b| {
                let corner = self.grid.brick_corner(b.brick as usize);
                let offsets = &offsets;
                marked(b.marks)
                    .map(move |local| pack([0, 1, 2].map(|a| corner[a] + offsets[local][a])))
            })
            .collect()
    }

    /// `f` on every brick holding band cells, in parallel: the brick's corner and its
    /// cells' places (offsets from the corner by `BrickGrid::brick_offsets`).
    pub(super) fn for_each_brick(
        &self,
        f: impl Fn([i64; 3], &mut dyn Iterator<Item = usize>) + Sync + Send,
    ) {
        self.banded.par_iter().with_min_len(256).for_each(|b| {
            let corner = self.grid.brick_corner(b.brick as usize);
            f(corner, &mut marked(b.marks));
        });
    }

    /// The band cells' lowest and highest coordinates (lattice units); lo > hi when the
    /// band is empty.
    pub fn bounds(&self) -> ([i64; 3], [i64; 3]) {
        self.bounds
    }

    /// The band of the points `keys` of a `kind` lattice, in any order and repeated or not.
    #[cfg(test)]
    pub fn from_points(kind: LatticeKind, keys: &[BandKey]) -> Self {
        let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
        for &k in keys {
            let p = unpack(k);
            lo = [0, 1, 2].map(|a| lo[a].min(p[a]));
            hi = [0, 1, 2].map(|a| hi[a].max(p[a]));
        }
        let grid = BrickGrid::covering(kind, lo, hi);
        let mut marks = vec![0u64; grid.len() * grid.words()];
        for &k in keys {
            let (brick, local) = grid.place(unpack(k)).expect("a point of the grid");
            marks[brick * grid.words() + local / 64] |= 1 << (local % 64);
        }
        SurfaceBand::from_marks(grid, &marks, (lo, hi))
    }

    /// Sets the coefficients, one per slot in slot order, unless they are set already.
    pub fn set_coefficients(&self, coeffs: Vec<i8>) {
        debug_assert_eq!(coeffs.len(), self.len);
        let _ = self.coeffs.set(coeffs);
    }

    /// Whether the coefficients are set.
    pub fn has_coefficients(&self) -> bool {
        self.coeffs.get().is_some()
    }

    /// The band's bricks.
    pub fn grid(&self) -> &BrickGrid {
        &self.grid
    }

    /// The brick of lattice point p and p's place in it (see `BrickGrid::place`).
    #[inline(always)]
    pub(super) fn place(&self, p: [i64; 3]) -> Option<(usize, usize)> {
        self.grid.place(p)
    }

    /// The ordinal of a brick holding band cells, None for one that holds none.
    #[inline(always)]
    pub(super) fn brick_ordinal(&self, brick: usize) -> Option<usize> {
        let ordinal = self.bricks[brick];
        (ordinal != NONE).then_some(ordinal as usize)
    }

    /// Bricks holding band cells.
    pub(super) fn banded_bricks(&self) -> usize {
        self.banded.len()
    }

    /// The slot at `local` in the brick with that ordinal, if a band cell: the first slot
    /// of its word plus the band cells before it there.
    #[inline(always)]
    pub(super) fn slot_in(&self, ordinal: usize, local: usize) -> Option<usize> {
        let b = &self.banded[ordinal];
        let (w, bit) = (local / 64, local % 64);
        let word = b.marks[w];
        ((word >> bit) & 1 != 0)
            .then(|| (b.first[w] + (word & ((1u64 << bit) - 1)).count_ones()) as usize)
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The slot of lattice point p, if it is a band cell. Inlined into its callers: the
    /// model fits call it per neighbour, where a call's register saves would cost a good
    /// part of the look-up.
    #[inline(always)]
    pub fn slot(&self, p: [i64; 3]) -> Option<usize> {
        let (brick, local) = self.place(p)?;
        self.slot_in(self.brick_ordinal(brick)?, local)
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

    /// Every band cell's packed point, in slot order (made on first use).
    pub fn keys(&self) -> &[BandKey] {
        self.keys.get_or_init(|| self.collect_keys())
    }

    pub fn point(&self, slot: usize) -> [i64; 3] {
        unpack(self.keys()[slot])
    }

    /// The coefficients in slot order; empty while they are not set.
    pub fn coefficients(&self) -> &[i8] {
        self.coeffs.get().map_or(&[], Vec::as_slice)
    }

    /// Every band cell's lattice point, in slot order.
    pub fn points(&self) -> impl Iterator<Item = [i64; 3]> + '_ {
        self.keys().iter().map(|&k| unpack(k))
    }

    /// Bytes held: the keys (once made), coefficients and brick tables.
    pub fn bytes(&self) -> usize {
        self.keys.get().map_or(0, Vec::capacity) * 8
            + self.coeffs.get().map_or(0, Vec::capacity)
            + self.bricks.capacity() * 4
            + self.banded.capacity() * std::mem::size_of::<BandBrick>()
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
        let band = SurfaceBand::from_points(LatticeKind::Cc, &keys);
        keys.reverse();
        keys.extend(keys.clone());
        let again = SurfaceBand::from_points(LatticeKind::Cc, &keys);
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
            let band = SurfaceBand::from_points(kind, &keys);
            let grid = band.grid();
            let offsets = grid.brick_offsets();
            assert_eq!(offsets.len(), grid.points_per_brick());
            for brick in 0..grid.len() {
                let corner = grid.brick_corner(brick);
                for (local, d) in offsets.iter().enumerate() {
                    let p = [0, 1, 2].map(|a| corner[a] + d[a]);
                    assert_eq!(band.place(p), Some((brick, local)), "{kind:?} {p:?}");
                }
            }
        }
    }
}
