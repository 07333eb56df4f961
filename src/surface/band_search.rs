//! The band's cells from a classification's object bits, 64 points a word: a point is a
//! band cell when it is object with a non-object face neighbour, or non-object with an
//! object one; points just outside the box are non-object, so those beside the object's
//! samples on the box's faces are band cells too (the bits' clear margin holds them).
//! Each face neighbour of a row's points lies in one nearby row, at most one column off,
//! so a row's band is a few shifted words per neighbour row. The band's bounding box, which
//! fixes its bricks, is the object's widened by the face vectors; the bricks are marked in
//! parallel over rows of bricks that no two threads share.

use rayon::prelude::*;

use crate::lattice::{bits_at, Coset, LatticeBits, LatticeKind};

use super::band::{BrickGrid, SurfaceBand, BRICK_STEPS, PER_COSET};
use super::classify::Classification;

/// Face neighbour rows of one coset's points: the neighbour's coset and the offset of its
/// sub-grid coordinates (each in −1..=1).
type Steps = Vec<(usize, [i64; 3])>;

/// The band of `classification` and, per brick of its grid, the object bits of the
/// brick's points (`grid().words()` words a brick, placed as the band's marks) where the
/// brick holds band cells; a brick that holds none is on one side throughout (see
/// `TraceCells`), and its words are non-zero exactly when that side is the object.
pub fn band_of(classification: &Classification) -> (SurfaceBand, Vec<u64>) {
    let bits = classification.bits();
    let layout = bits.layout();
    let kind = layout.kind();
    let cosets = layout.cosets();
    let steps: Vec<Steps> = (0..cosets.len())
        .map(|c| layout.face_neighbour_steps(c))
        .collect();
    let stride = kind.coset_stride();
    let (lo, hi) = band_bounds(bits);
    let grid = BrickGrid::covering(kind, lo, hi);
    let words = grid.words();
    let [bricks_x, bricks_y, _] = grid.dims();
    let brick_row = bricks_x * words;
    let mut marks = vec![0u64; grid.len() * words];
    let mut objects = vec![0u64; grid.len() * words];
    marks
        .par_chunks_mut(brick_row)
        .zip(objects.par_chunks_mut(brick_row))
        .enumerate()
        .for_each_init(
            || (Vec::new(), Vec::new()),
            |(band, decided), (r, (marks, objects))| {
                let (by, bz) = ((r % bricks_y) as i64, (r / bricks_y) as i64);
                let grid = &grid;
                let rows = || {
                    cosets.iter().enumerate().flat_map(move |(c, coset)| {
                        let (ys, zs) = (rows_in(grid, coset, 1, by), rows_in(grid, coset, 2, bz));
                        zs.flat_map(move |k| ys.clone().map(move |j| (c, coset, j, k)))
                    })
                };
                // Where a row's bits go: its coset's word and its 4 bits of 64 there.
                let place = |coset: &Coset, j: i64, k: i64| {
                    let ly = grid.step_column(1, coset.first[1] + stride * j) & 3;
                    let lz = grid.step_column(2, coset.first[2] + stride * k) & 3;
                    (
                        grid.coset_of(coset.first),
                        4 * (lz * BRICK_STEPS + ly) as u32,
                    )
                };
                for (c, coset, j, k) in rows() {
                    band_row(bits, &steps[c], c, j, k, band);
                    let (word, shift) = place(coset, j, k);
                    let columns = grid.step_column(0, coset.first[0]);
                    // Column i of the row is bit i + 1.
                    for b in set_bits(band) {
                        let q = columns + b as i64 - 1;
                        let bx = (q >> 2) as usize;
                        marks[bx * words + word] |= 1 << (shift + (q & 3) as u32);
                    }
                }
                // Object bits: every point of a brick holding band cells, one point's
                // of each other brick (it is on one side throughout, so one row decides).
                decided.clear();
                decided.extend(
                    marks
                        .chunks(words)
                        .map(|m| m.iter().all(|&w| w == 0))
                        .map(|unbanded| (unbanded, false)),
                );
                for (c, coset, j, k) in rows() {
                    let own = bits.row(c, j, k).expect("a row of the margin or the box");
                    let (word, shift) = place(coset, j, k);
                    let columns = grid.step_column(0, coset.first[0]);
                    let n = coset.dims[0] as i64;
                    let first = (columns - 1).div_euclid(BRICK_STEPS).max(0);
                    let last = (columns + n)
                        .div_euclid(BRICK_STEPS)
                        .min(bricks_x as i64 - 1);
                    for bx in first..=last {
                        let at = bx as usize;
                        let (unbanded, seen) = &mut decided[at];
                        if *unbanded && *seen {
                            continue;
                        }
                        *seen = true;
                        let nibble = bits_at(own, bx * BRICK_STEPS - columns + 1, 4);
                        objects[at * words + word] |= nibble << shift;
                    }
                }
            },
        );
    debug_assert_eq!(PER_COSET, 64, "a coset's places in a brick are one word");
    (SurfaceBand::from_marks(grid, &marks, (lo, hi)), objects)
}

/// The band's lowest and highest coordinates: the object points', widened by the face
/// vectors' least and greatest components (the object point furthest along an axis has
/// a face neighbour further still, not object and so a band cell; no band cell lies
/// further). lo > hi when nothing is object.
fn band_bounds(bits: &LatticeBits) -> ([i64; 3], [i64; 3]) {
    let layout = bits.layout();
    let stride = layout.kind().coset_stride();
    let empty = ([i64::MAX; 3], [i64::MIN; 3]);
    let widen = |(l0, h0): ([i64; 3], [i64; 3]), (l1, h1): ([i64; 3], [i64; 3])| {
        (
            [0, 1, 2].map(|a| l0[a].min(l1[a])),
            [0, 1, 2].map(|a| h0[a].max(h1[a])),
        )
    };
    let rows: Vec<_> = layout
        .cosets()
        .iter()
        .enumerate()
        .flat_map(|(c, coset)| {
            let [_, ny, nz] = coset.dims.map(|n| n as i64);
            (0..nz).flat_map(move |k| (0..ny).map(move |j| (c, coset, j, k)))
        })
        .collect();
    let (lo, hi) = rows
        .par_iter()
        .with_min_len(256)
        .filter_map(|&(c, coset, j, k)| {
            let row = bits.row(c, j, k)?;
            let (first, last) = set_bit_range(row)?;
            let at = |b: usize| point(coset, stride, b as i64 - 1, j, k);
            Some((at(first), at(last)))
        })
        .reduce(|| empty, widen);
    if lo[0] > hi[0] {
        return empty;
    }
    let (reach_lo, reach_hi) = face_reach(layout.kind());
    (
        [0, 1, 2].map(|a| lo[a] + reach_lo[a]),
        [0, 1, 2].map(|a| hi[a] + reach_hi[a]),
    )
}

/// The least and greatest component of the face vectors along each axis.
fn face_reach(kind: LatticeKind) -> ([i64; 3], [i64; 3]) {
    let faces = kind.faces();
    (
        [0, 1, 2].map(|a| faces.iter().map(|f| f[a]).min().unwrap_or(0)),
        [0, 1, 2].map(|a| faces.iter().map(|f| f[a]).max().unwrap_or(0)),
    )
}

/// Lattice point of coset sub-grid coordinates (i, j, k).
fn point(coset: &Coset, stride: i64, i: i64, j: i64, k: i64) -> [i64; 3] {
    [0, 1, 2].map(|a| coset.first[a] + stride * [i, j, k][a])
}

/// The sub-grid rows (−1..=dims along axis `a`) of `coset` whose points lie in brick
/// row `b` of `grid` along that axis.
fn rows_in(grid: &BrickGrid, coset: &Coset, a: usize, b: i64) -> std::ops::Range<i64> {
    let first = grid.step_column(a, coset.first[a]);
    let lo = (b * BRICK_STEPS - first).max(-1);
    let hi = ((b + 1) * BRICK_STEPS - first).min(coset.dims[a] as i64 + 1);
    lo..hi.max(lo)
}

/// The band bits of coset c's padded row (j, k) into `band` (one word per row word):
/// object points with a non-object face neighbour, non-object points with an object one.
/// Neighbour row by neighbour row, each shifted by its column offset (−1, 0 or 1).
fn band_row(bits: &LatticeBits, steps: &Steps, c: usize, j: i64, k: i64, band: &mut Vec<u64>) {
    let own = bits.row(c, j, k).expect("a row of the margin or the box");
    let n = own.len();
    // band holds `any` (some neighbour is object) then, past n, `all` (every one is).
    band.clear();
    band.resize(2 * n, 0);
    band[n..].fill(u64::MAX);
    let (any, all) = band.split_at_mut(n);
    for &(c2, d) in steps {
        let Some(row) = bits.row(c2, j + d[1], k + d[2]) else {
            // Beyond the margin: nothing there is object.
            all.fill(0);
            continue;
        };
        let word = |w: usize| row.get(w).copied().unwrap_or(0);
        for w in 0..n {
            let x = match d[0] {
                0 => word(w),
                1 => (word(w) >> 1) | (word(w + 1) << 63),
                _ => (word(w) << 1) | if w == 0 { 0 } else { word(w - 1) >> 63 },
            };
            any[w] |= x;
            all[w] &= x;
        }
    }
    for w in 0..n {
        let o = own[w];
        any[w] = (o & !all[w]) | (!o & any[w]);
    }
    band.truncate(n);
    // Bits past the row's last margin column are not points.
    let used = bits.rows(c).row_width() - 64 * (n - 1);
    if used < 64 {
        band[n - 1] &= (1u64 << used) - 1;
    }
}

/// The positions of the set bits of a row, in order.
fn set_bits(row: &[u64]) -> impl Iterator<Item = usize> + '_ {
    row.iter().enumerate().flat_map(|(w, &word)| {
        let mut bits = word;
        std::iter::from_fn(move || {
            (bits != 0).then(|| {
                let b = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                64 * w + b
            })
        })
    })
}

/// The lowest and highest set bit positions of a row, if any.
fn set_bit_range(row: &[u64]) -> Option<(usize, usize)> {
    let first = row.iter().position(|&w| w != 0)?;
    let last = row.iter().rposition(|&w| w != 0)?;
    Some((
        64 * first + row[first].trailing_zeros() as usize,
        64 * last + 63 - row[last].leading_zeros() as usize,
    ))
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use super::*;
    use crate::geometry::add_i;
    use crate::lattice::{LatticeGrid, LatticeKind, LatticeLayout};
    use crate::surface::band::{pack, BandKey};

    /// The band by its definition, point by point.
    fn band_by_definition(classification: &Classification) -> BTreeSet<BandKey> {
        let layout = classification.layout();
        let faces = layout.kind().faces();
        let mut band = BTreeSet::new();
        for i in 0..layout.len() {
            let p = layout.point(i);
            let object = classification.is_object(p);
            for f in faces {
                let q = add_i(p, *f);
                let inside = layout.index(q).is_some();
                let other = classification.is_object(q);
                if object && !other {
                    band.insert(pack(p));
                    if !inside {
                        band.insert(pack(q));
                    }
                }
                if !object && other {
                    band.insert(pack(p));
                }
            }
        }
        band
    }

    #[test]
    fn the_band_of_slabs_and_noise_is_the_band_by_definition() {
        for kind in [LatticeKind::Cc, LatticeKind::Bcc, LatticeKind::Fcc] {
            let layout = LatticeLayout::new(kind, [-6, -5, -8], [9, 7, 10]).unwrap();
            let mut state = 7u64;
            // Wholly inside below z = -3, wholly outside above z = 4, noise between: rows of
            // every state, and rows inside beside rows of noise.
            let objects: Vec<bool> = (0..layout.len())
                .map(|i| {
                    let z = layout.point(i)[2];
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    z < -3 || (z <= 4 && (state >> 33).is_multiple_of(3))
                })
                .collect();
            let grid = LatticeGrid::from_vec(layout.clone(), objects).unwrap();
            let classification = Classification::from_grid(grid);
            let (band, objects) = band_of(&classification);
            let found: BTreeSet<BandKey> = band.keys().iter().copied().collect();
            assert_eq!(found, band_by_definition(&classification), "{kind:?}");
            // The bricks' object bits are the classification's: every point's in a brick
            // holding band cells, the brick's side in the others.
            let grid = band.grid();
            let words = grid.words();
            for (brick, bits) in objects.chunks(words).enumerate() {
                let corner = grid.brick_corner(brick);
                let banded = band.brick_ordinal(brick).is_some();
                for (local, d) in grid.brick_offsets().iter().enumerate() {
                    let p = [0, 1, 2].map(|a| corner[a] + d[a]);
                    let bit = if banded {
                        bits[local / 64] >> (local % 64) & 1 != 0
                    } else {
                        bits.iter().any(|&w| w != 0)
                    };
                    assert_eq!(bit, classification.is_object(p), "{kind:?} {p:?}");
                }
            }
        }
    }
}
