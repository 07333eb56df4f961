//! One bit per point of a lattice layout (a classification's object bits), stored as the
//! layout's cosets are, row by row in whole words, with a margin of one zero point at both
//! ends of every row and one zero row and slice on every side of each coset. A point's
//! face neighbours lie at most one sub-grid step away along each axis, so a whole row's
//! neighbours, those just outside the box included, are words of nearby rows, shifted by
//! at most one bit: a band search reads 64 points a word without a bounds check.

use rayon::prelude::*;

use super::LatticeLayout;

/// Where one coset's padded bits lie.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BitRows {
    /// Bits of a padded row that are points: dims[0] + 2.
    pub width: usize,
    /// Words of one padded row: dims[0] + 2 bits (bit b is sub-grid column b − 1).
    pub row_words: usize,
    /// Rows of one padded slice: dims[1] + 2 (row r is sub-grid row r − 1).
    pub slice_rows: usize,
    /// Padded slices: dims[2] + 2.
    pub slices: usize,
    /// Index of the coset's first word.
    pub base: usize,
}

impl BitRows {
    /// Bits of one padded row that are points: dims[0] + 2.
    pub fn row_width(&self) -> usize {
        self.width
    }

    /// Words of one padded slice.
    pub fn slice_words(&self) -> usize {
        self.row_words * self.slice_rows
    }

    /// The first word of sub-grid row (j, k), each in −1..=dims (the margin included).
    #[inline]
    pub fn row_start(&self, j: i64, k: i64) -> usize {
        self.base + ((k + 1) as usize * self.slice_rows + (j + 1) as usize) * self.row_words
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LatticeBits {
    layout: LatticeLayout,
    rows: Vec<BitRows>,
    words: Vec<u64>,
}

impl LatticeBits {
    /// Every bit of `layout` clear.
    pub fn zeros(layout: LatticeLayout) -> Self {
        let mut base = 0;
        let rows = layout
            .cosets()
            .iter()
            .map(|c| {
                let r = BitRows {
                    width: c.dims[0] + 2,
                    row_words: (c.dims[0] + 2).div_ceil(64),
                    slice_rows: c.dims[1] + 2,
                    slices: c.dims[2] + 2,
                    base,
                };
                base += r.slice_words() * r.slices;
                r
            })
            .collect();
        LatticeBits {
            layout,
            rows,
            words: vec![0; base],
        }
    }

    /// The bits of every point where `f` of its storage index holds, in parallel slices.
    pub fn from_index_fn(layout: LatticeLayout, f: impl Fn(usize) -> bool + Sync) -> Self {
        let mut bits = LatticeBits::zeros(layout);
        let cosets = bits.layout.cosets().to_vec();
        for (c, coset) in cosets.iter().enumerate() {
            let r = bits.rows[c];
            let [nx, ny, _] = coset.dims;
            let words = bits.coset_words_mut(c);
            words
                .par_chunks_mut(r.slice_words())
                .skip(1)
                .take(coset.dims[2])
                .enumerate()
                .for_each(|(k, slice)| {
                    for j in 0..ny {
                        let row = &mut slice[(j + 1) * r.row_words..][..r.row_words];
                        let first = coset.base + (k * ny + j) * nx;
                        for i in 0..nx {
                            if f(first + i) {
                                set_bit(row, i);
                            }
                        }
                    }
                });
        }
        bits
    }

    pub fn layout(&self) -> &LatticeLayout {
        &self.layout
    }

    /// Where coset c's bits lie.
    pub fn rows(&self, c: usize) -> BitRows {
        self.rows[c]
    }

    /// Every coset's padded words, coset after coset (see `coset_words_mut`).
    pub fn words_mut(&mut self) -> &mut [u64] {
        &mut self.words
    }

    /// Coset c's padded words, slice after slice (the margin slices first and last).
    pub fn coset_words_mut(&mut self, c: usize) -> &mut [u64] {
        let r = self.rows[c];
        &mut self.words[r.base..r.base + r.slice_words() * r.slices]
    }

    /// The padded row of words of coset c's sub-grid row (j, k), each in −1..=dims, or
    /// None beyond the margin (where every bit is clear).
    #[inline]
    pub fn row(&self, c: usize, j: i64, k: i64) -> Option<&[u64]> {
        let r = &self.rows[c];
        let inside =
            (-1..r.slice_rows as i64 - 1).contains(&j) && (-1..r.slices as i64 - 1).contains(&k);
        inside.then(|| &self.words[r.row_start(j, k)..][..r.row_words])
    }

    /// Lattice point p's bit (clear outside the box).
    #[inline]
    pub fn get(&self, p: [i64; 3]) -> bool {
        let Some((c, [i, j, k])) = self.sub_grid(p) else {
            return false;
        };
        let r = &self.rows[c];
        let w = r.row_start(j, k) + ((i + 1) as usize >> 6);
        (self.words[w] >> ((i + 1) & 63)) & 1 != 0
    }

    /// Sets lattice point p's bit; p must lie in the box.
    pub fn set(&mut self, p: [i64; 3], bit: bool) {
        let (c, [i, j, k]) = self
            .sub_grid(p)
            .filter(|_| self.layout.contains(p))
            .expect("a point of the box");
        let w = self.rows[c].row_start(j, k) + ((i + 1) as usize >> 6);
        let mask = 1u64 << ((i + 1) & 63);
        if bit {
            self.words[w] |= mask;
        } else {
            self.words[w] &= !mask;
        }
    }

    /// p's coset and sub-grid coordinates when they lie within the margin.
    #[inline]
    fn sub_grid(&self, p: [i64; 3]) -> Option<(usize, [i64; 3])> {
        let kind = self.layout.kind();
        if !kind.contains(p) {
            return None;
        }
        let c = kind.coset_of(p);
        let coset = &self.layout.cosets()[c];
        let shift = kind.coset_stride().trailing_zeros();
        let s = [0, 1, 2].map(|a| (p[a] - coset.first[a]) >> shift);
        let inside = (0..3).all(|a| (-1..=coset.dims[a] as i64).contains(&s[a]));
        inside.then_some((c, s))
    }
}

/// Sets the bit of sub-grid column i (≥ 0) in a padded row.
#[inline]
pub fn set_bit(row: &mut [u64], i: usize) {
    row[(i + 1) >> 6] |= 1 << ((i + 1) & 63);
}

/// Sets the bits of sub-grid columns `columns` in a padded row.
pub fn set_bits(row: &mut [u64], columns: std::ops::Range<usize>) {
    let (mut b, end) = (columns.start + 1, columns.end + 1);
    while b < end {
        let (w, bit) = (b >> 6, b & 63);
        let n = (64 - bit).min(end - b);
        let mask = if n == 64 {
            u64::MAX
        } else {
            ((1u64 << n) - 1) << bit
        };
        row[w] |= mask;
        b += n;
    }
}

/// The `n` (≤ 64) bits of a padded row from bit position `start` on (negative or past
/// the end: clear).
#[inline]
pub fn bits_at(row: &[u64], start: i64, n: u32) -> u64 {
    let word = |w: i64| -> u64 {
        if (0..row.len() as i64).contains(&w) {
            row[w as usize]
        } else {
            0
        }
    };
    let (w, bit) = (start.div_euclid(64), start.rem_euclid(64) as u32);
    let low = word(w) >> bit;
    let high = if bit == 0 {
        0
    } else {
        word(w + 1) << (64 - bit)
    };
    let mask = if n == 64 { u64::MAX } else { (1u64 << n) - 1 };
    (low | high) & mask
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::LatticeKind;

    #[test]
    fn bits_set_by_point_or_by_index_read_back_and_the_margin_stays_clear() {
        for kind in LatticeKind::ALL {
            let layout = LatticeLayout::new(kind, [-5, -3, -7], [70, 4, 6]).unwrap();
            let wanted = |i: usize| i.is_multiple_of(3) || i % 7 == 1;
            let by_index = LatticeBits::from_index_fn(layout.clone(), wanted);
            let mut by_point = LatticeBits::zeros(layout.clone());
            for i in 0..layout.len() {
                by_point.set(layout.point(i), wanted(i));
                assert_eq!(by_index.get(layout.point(i)), wanted(i), "{kind:?} {i}");
            }
            assert_eq!(by_point, by_index, "{kind:?}");
            // Face neighbours just outside the box read clear.
            for i in 0..layout.len() {
                for f in kind.faces() {
                    let q = crate::geometry::add_i(layout.point(i), *f);
                    assert!(layout.contains(q) || !by_index.get(q), "{kind:?} {q:?}");
                }
            }
        }
    }

    #[test]
    fn row_helpers_set_and_read_bits() {
        let mut row = vec![0u64; 3];
        set_bits(&mut row, 60..130);
        assert_eq!(bits_at(&row, 60, 2), 0b10);
        assert_eq!(bits_at(&row, 61, 64), u64::MAX);
        assert_eq!(bits_at(&row, 129, 4), 0b11);
        assert_eq!(bits_at(&row, -3, 4), 0);
        set_bit(&mut row, 0);
        assert_eq!(row[0] & 0b11, 0b10);
    }
}
