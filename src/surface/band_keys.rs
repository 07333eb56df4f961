//! The band's cells from a classification: object samples with a non-object face
//! neighbour, non-object samples with an object one, and the face neighbours outside the
//! box of object samples on its faces.

use rayon::prelude::*;

use crate::geometry::add_i;
use crate::lattice::Coset;

use super::band::{pack, BandKey};
use super::classify::{Classification, OBJECT};

/// A row of samples wholly outside the object, wholly inside, or both (the bits of the
/// first two).
const OUTSIDE: u8 = 1;
const INSIDE: u8 = 2;

/// What a row's samples are (`OUTSIDE`, `INSIDE` or both bits).
fn row_state(flags: &[u8]) -> u8 {
    let (mut any, mut all) = (0u8, OBJECT);
    for &f in flags {
        any |= f & OBJECT;
        all &= f;
    }
    match (any != 0, all & OBJECT != 0) {
        (false, _) => OUTSIDE,
        (true, true) => INSIDE,
        (true, false) => OUTSIDE | INSIDE,
    }
}

/// Every band cell, in no particular order (the face neighbours outside the box may
/// repeat). Scans each coset row by row, finding neighbours by offsets within the cosets'
/// grids (see `face_neighbour_steps`): whole rows are combined with their neighbour rows
/// (this vectorises), and only the few samples on the surface are looked at one by one.
/// Rows that, with their neighbour rows, lie wholly outside the object are skipped, and
/// rows wholly inside among rows wholly inside only have their ends looked at.
pub fn band_keys(classification: &Classification) -> Vec<BandKey> {
    let layout = classification.layout();
    let flags = classification.flags();
    let faces = layout.kind().faces();
    let stride = layout.kind().coset_stride();
    let cosets = layout.cosets();
    let mut rows = Vec::new();
    for (c, coset) in cosets.iter().enumerate() {
        for k in 0..coset.dims[2] {
            for j in 0..coset.dims[1] {
                rows.push((c, j, k));
            }
        }
    }
    let steps: Vec<Vec<(usize, [i64; 3])>> = (0..cosets.len())
        .map(|c| layout.face_neighbour_steps(c))
        .collect();
    // Per row (in `rows` order) what its samples are; a coset's rows are consecutive.
    let states: Vec<u8> = rows
        .par_iter()
        .with_min_len(64)
        .map(|&(c, j, k)| {
            let coset = &cosets[c];
            let n = coset.dims[0];
            let row = coset.base + (k * coset.dims[1] + j) * n;
            row_state(&flags[row..row + n])
        })
        .collect();
    let mut first_row = Vec::with_capacity(cosets.len());
    let mut count = 0;
    for coset in cosets {
        first_row.push(count);
        count += coset.dims[1] * coset.dims[2];
    }
    // The band cells of one row, set in `touches`: each, and for an object one its face
    // neighbours outside the box, which no row of the box holds.
    let emit = |acc: &mut Vec<BandKey>,
                touches: &[u8],
                row: usize,
                j: usize,
                k: usize,
                coset: &Coset,
                neighbour_rows: &[Option<(usize, i64, usize)>]| {
        for i in set_bytes(touches) {
            let object = flags[row + i] & OBJECT != 0;
            let p = [0, 1, 2].map(|a| coset.first[a] + stride * [i, j, k][a] as i64);
            acc.push(pack(p));
            if !object {
                continue;
            }
            // Its face neighbours outside the box are non-object band cells that no
            // row of the box holds.
            for (f, nr) in neighbour_rows.iter().enumerate() {
                let outside =
                    nr.is_none_or(|(_, dx, len)| !(0..len as i64).contains(&(i as i64 + dx)));
                if outside {
                    acc.push(pack(add_i(p, faces[f])));
                }
            }
        }
    };
    rows.par_iter()
        .with_min_len(16)
        .fold(
            || (Vec::new(), Vec::new(), Vec::new()),
            |(mut acc, mut interior, mut touches), &(c, j, k)| {
                let coset = &cosets[c];
                let n = coset.dims[0];
                let row = coset.base + (k * coset.dims[1] + j) * n;
                // The neighbour rows, or None where a neighbour row lies outside the box
                // (at most fourteen: BCC's face neighbours).
                let mut neighbour_rows = [None; 14];
                // What the row and its neighbour rows hold: OUTSIDE | INSIDE bits of each.
                let (mut seen, mut all_present) = (0u8, true);
                for (slot, &(c2, d)) in neighbour_rows.iter_mut().zip(&steps[c]) {
                    *slot = {
                        let n2 = &cosets[c2];
                        let (j2, k2) = (j as i64 + d[1], k as i64 + d[2]);
                        let inside = (0..n2.dims[1] as i64).contains(&j2)
                            && (0..n2.dims[2] as i64).contains(&k2);
                        inside.then(|| {
                            let r2 = first_row[c2] + k2 as usize * n2.dims[1] + j2 as usize;
                            seen |= states[r2];
                            (
                                n2.base + (k2 as usize * n2.dims[1] + j2 as usize) * n2.dims[0],
                                d[0],
                                n2.dims[0],
                            )
                        })
                    };
                    all_present &= slot.is_some();
                }
                let neighbour_rows = &neighbour_rows[..steps[c].len()];
                let own = states[first_row[c] + k * coset.dims[1] + j];
                // Outside the object with only outside neighbours: no band cell.
                if own | seen == OUTSIDE {
                    return (acc, interior, touches);
                }
                if own | seen == INSIDE && all_present {
                    // Inside with every neighbour row inside: band cells only where a
                    // neighbour falls off its row's ends.
                    touches.clear();
                    touches.resize(n, 0u8);
                    for &(_, dx, len) in neighbour_rows.iter().flatten() {
                        let lo = (-dx).clamp(0, n as i64) as usize;
                        let hi = (len as i64 - dx).clamp(lo as i64, n as i64) as usize;
                        touches[..lo].fill(1);
                        touches[hi..].fill(1);
                    }
                    emit(&mut acc, &touches, row, j, k, coset, neighbour_rows);
                    return (acc, interior, touches);
                }
                // interior[i]: sample i and all its face neighbours are object (0 or 1, so
                // ANDed with a neighbour's flags it keeps just the object bit);
                // touches[i]: some face neighbour inside the box is object.
                interior.clear();
                interior.extend(flags[row..row + n].iter().map(|f| f & OBJECT));
                touches.clear();
                touches.resize(n, 0u8);
                for nr in neighbour_rows {
                    let Some((start, dx, len)) = *nr else {
                        interior.fill(0);
                        continue;
                    };
                    // i + dx must lie in [0, len).
                    let lo = (-dx).clamp(0, n as i64) as usize;
                    let hi = (len as i64 - dx).clamp(lo as i64, n as i64) as usize;
                    interior[..lo].fill(0);
                    interior[hi..].fill(0);
                    if hi == lo {
                        continue;
                    }
                    let from = (start as i64 + lo as i64 + dx) as usize;
                    for ((a, t), &b) in interior[lo..hi]
                        .iter_mut()
                        .zip(&mut touches[lo..hi])
                        .zip(&flags[from..from + hi - lo])
                    {
                        *a &= b;
                        *t |= b & OBJECT;
                    }
                }
                // band[i] (kept in `touches`): an object sample with a non-object or missing
                // face neighbour, or a non-object one with an object neighbour. Computed for
                // the whole row (it vectorises), then read eight samples a word.
                for ((t, &a), &f) in touches.iter_mut().zip(&interior).zip(&flags[row..row + n]) {
                    let o = f & OBJECT;
                    *t = (o & (a ^ 1)) | ((o ^ 1) & *t);
                }
                emit(&mut acc, &touches, row, j, k, coset, neighbour_rows);
                (acc, interior, touches)
            },
        )
        .map(|(acc, _, _)| acc)
        .reduce(Vec::new, |mut a, mut b| {
            a.append(&mut b);
            a
        })
}

/// The indices of the non-zero bytes of `bytes`, skipping eight zeros at a time.
fn set_bytes(bytes: &[u8]) -> impl Iterator<Item = usize> + '_ {
    bytes.chunks(8).enumerate().flat_map(|(c, chunk)| {
        let mut word = [0u8; 8];
        word[..chunk.len()].copy_from_slice(chunk);
        let mut bits = u64::from_le_bytes(word);
        std::iter::from_fn(move || {
            (bits != 0).then(|| {
                let byte = bits.trailing_zeros() as usize / 8;
                bits &= !(0xffu64 << (8 * byte));
                c * 8 + byte
            })
        })
    })
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use super::*;
    use crate::lattice::{LatticeGrid, LatticeKind, LatticeLayout};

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
            let found: BTreeSet<BandKey> = band_keys(&classification).into_iter().collect();
            assert_eq!(found, band_by_definition(&classification), "{kind:?}");
        }
    }
}
