//! The band's cells from a classification's object bits, 64 points a word: a point is a
//! band cell when it is object with a non-object face neighbour, or non-object with an
//! object one; points just outside the box are non-object, so those beside the object's
//! samples on the box's faces are band cells too (the bits' clear margin holds them).
//! Each face neighbour of a row's points lies in one nearby row, at most one column off,
//! so a row's band is a few shifted words per neighbour row, computed twice: once for the
//! band's bounding box, which fixes its bricks, and once to mark the bricks, in parallel
//! over rows of bricks that no two threads share.

use rayon::prelude::*;

use crate::lattice::{bits_at, shifted_word, Coset, LatticeBits};

use super::band::{BrickGrid, SurfaceBand, BRICK_STEPS, PER_COSET};
use super::classify::Classification;

/// Face neighbour rows of one coset's points: the neighbour's coset and the offset of its
/// sub-grid coordinates (each in −1..=1).
type Steps = Vec<(usize, [i64; 3])>;

/// The band of `classification` and, per brick of its grid, the object bits of the
/// brick's points (`grid().words()` words a brick, placed as the band's marks).
pub fn band_of(classification: &Classification) -> (SurfaceBand, Vec<u64>) {
    let bits = classification.bits();
    let layout = bits.layout();
    let cosets = layout.cosets();
    let steps: Vec<Steps> = (0..cosets.len())
        .map(|c| layout.face_neighbour_steps(c))
        .collect();
    let stride = layout.kind().coset_stride();
    // Every padded row of every coset: its band can hold points, the margin's included.
    let rows: Vec<(usize, i64, i64)> = cosets
        .iter()
        .enumerate()
        .flat_map(|(c, coset)| {
            let [_, ny, nz] = coset.dims.map(|n| n as i64);
            (-1..=nz).flat_map(move |k| (-1..=ny).map(move |j| (c, j, k)))
        })
        .collect();
    let empty = || ([i64::MAX; 3], [i64::MIN; 3]);
    let widen = |(l0, h0): ([i64; 3], [i64; 3]), (l1, h1): ([i64; 3], [i64; 3])| {
        (
            [0, 1, 2].map(|a| l0[a].min(l1[a])),
            [0, 1, 2].map(|a| h0[a].max(h1[a])),
        )
    };
    let (lo, hi) = rows
        .par_iter()
        .with_min_len(64)
        .fold(
            || (Vec::new(), empty()),
            |(mut band, bounds), &(c, j, k)| {
                band_row(bits, &steps[c], c, j, k, &mut band);
                let Some((first, last)) = set_bit_range(&band) else {
                    return (band, bounds);
                };
                let coset = &cosets[c];
                let at = |b: usize| point(coset, stride, b as i64 - 1, j, k);
                let row = (at(first), at(last));
                (band, widen(bounds, row))
            },
        )
        .map(|(_, bounds)| bounds)
        .reduce(empty, widen);
    let grid = BrickGrid::covering(layout.kind(), lo, hi);
    let words = grid.words();
    let [bricks_x, bricks_y, _] = grid.dims();
    let brick_row = bricks_x * words;
    let mut marks = vec![0u64; grid.len() * words];
    let mut objects = vec![0u64; grid.len() * words];
    marks
        .par_chunks_mut(brick_row)
        .zip(objects.par_chunks_mut(brick_row))
        .enumerate()
        .for_each_init(Vec::new, |band, (r, (marks, objects))| {
            let (by, bz) = ((r % bricks_y) as i64, (r / bricks_y) as i64);
            for (c, coset) in cosets.iter().enumerate() {
                let word = grid.coset_of(coset.first);
                let columns = grid.step_column(0, coset.first[0]);
                for k in rows_in(&grid, coset, 2, bz) {
                    for j in rows_in(&grid, coset, 1, by) {
                        let own = bits.row(c, j, k).expect("a row of the margin or the box");
                        band_row(bits, &steps[c], c, j, k, band);
                        // The row's place within its bricks: which 4 of their 64 bits a word.
                        let ly = grid.step_column(1, coset.first[1] + stride * j) & 3;
                        let lz = grid.step_column(2, coset.first[2] + stride * k) & 3;
                        let shift = 4 * (lz * BRICK_STEPS + ly) as u32;
                        let rows = [(&band[..], &mut *marks), (own, &mut *objects)];
                        for (row, out) in rows {
                            if row.iter().all(|&w| w == 0) {
                                continue;
                            }
                            scatter(row, columns, coset.dims[0], word, shift, words, out);
                        }
                    }
                }
            }
        });
    debug_assert_eq!(PER_COSET, 64, "a coset's places in a brick are one word");
    (SurfaceBand::from_marks(grid, &marks, (lo, hi)), objects)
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

/// ORs the bits of a padded row into the bricks along it: each brick takes the row's 4
/// columns in it, at `shift` of its word `word` (`words` words a brick of `out`).
/// `columns` is the step column (`BrickGrid::step_column`) of the row's sub-grid column
/// 0; `n` the row's points in the box.
fn scatter(
    row: &[u64],
    columns: i64,
    n: usize,
    word: usize,
    shift: u32,
    words: usize,
    out: &mut [u64],
) {
    let bricks = (out.len() / words) as i64;
    let first = (columns - 1).div_euclid(BRICK_STEPS).max(0);
    let last = (columns + n as i64).div_euclid(BRICK_STEPS).min(bricks - 1);
    for bx in first..=last {
        // Column i of the row is bit i + 1; the brick's columns start at bx · 4 − columns.
        let nibble = bits_at(row, bx * BRICK_STEPS - columns + 1, BRICK_STEPS as u32);
        out[bx as usize * words + word] |= nibble << shift;
    }
}

/// The band bits of coset c's padded row (j, k) into `band` (one word per row word):
/// object points with a non-object face neighbour, non-object points with an object one.
fn band_row(bits: &LatticeBits, steps: &Steps, c: usize, j: i64, k: i64, band: &mut Vec<u64>) {
    let own = bits.row(c, j, k).expect("a row of the margin or the box");
    // At most fourteen neighbour rows (BCC); None beyond the margin, where all is clear.
    let mut neighbours: [(Option<&[u64]>, i64); 14] = [(None, 0); 14];
    for (slot, &(c2, d)) in neighbours.iter_mut().zip(steps) {
        *slot = (bits.row(c2, j + d[1], k + d[2]), d[0]);
    }
    let neighbours = &neighbours[..steps.len()];
    band.clear();
    for (w, &o) in own.iter().enumerate() {
        let (mut any, mut all) = (0u64, u64::MAX);
        for &(row, dx) in neighbours {
            let x = row.map_or(0, |r| shifted_word(r, w, dx));
            any |= x;
            all &= x;
        }
        band.push((o & !all) | (!o & any));
    }
    // Bits past the row's last margin column are not points.
    let width = bits.rows(c).row_width();
    if let Some(last) = band.last_mut() {
        let used = width - 64 * (own.len() - 1);
        if used < 64 {
            *last &= (1u64 << used) - 1;
        }
    }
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
            // The bricks' object bits are the classification's.
            let grid = band.grid();
            let words = grid.words();
            for (brick, bits) in objects.chunks(words).enumerate() {
                let corner = grid.brick_corner(brick);
                for (local, d) in grid.brick_offsets().iter().enumerate() {
                    let p = [0, 1, 2].map(|a| corner[a] + d[a]);
                    let bit = bits[local / 64] >> (local % 64) & 1 != 0;
                    assert_eq!(bit, classification.is_object(p), "{kind:?} {p:?}");
                }
            }
        }
    }
}
