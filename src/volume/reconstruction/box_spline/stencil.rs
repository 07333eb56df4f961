//! What one evaluation of Σ_q c[q]·M_c(x − q) reads, prepared per filter: with
//! w = x + shift (M_c(x) = M(x + shift), M the uncentred box spline, shift = Σξ/2),
//! base b = 2·⌊w/2⌋ (a lattice point) and r = w − b in [0, 2)³, the cell of r decides
//! every lattice offset j with M(r − j) ≠ 0 and the polynomial piece it lies in.

use crate::lattice::LatticeKind;

use super::arrangement::KeyBox;
use super::table::{support_box, BoxSplineTable};

/// Period of the base points per axis, in lattice units (a lattice vector on BCC and FCC).
pub(super) const PERIOD: f64 = 2.0;

/// The frame of the entries' translated pieces: v = r − FRAME, in [−1, 1)³.
pub(super) const FRAME: [f64; 3] = [1.0; 3];

/// One term of an evaluation: the coefficient at b + offset times piece(r − offset).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Entry {
    pub offset: [i64; 3],
    pub offset_f: [f64; 3],
    pub piece: u32,
}

#[derive(Debug, Clone, PartialEq)]
pub(super) struct Stencil {
    pub shift: [f64; 3],
    cells: KeyBox,
    /// Per dense key of r's cell, its entries in `entries`.
    ranges: Vec<(u32, u32)>,
    entries: Vec<Entry>,
    /// Per entry, its piece M(r − offset) as a polynomial in v = r − FRAME (one row of
    /// the filter's monomials each), so an evaluation sums coefficient-weighted rows and
    /// evaluates one polynomial.
    pub rows: Vec<f64>,
    /// The centred box spline's non-zero values at lattice points: the prefilter's taps.
    pub taps: Vec<([i64; 3], f64)>,
    /// Entries of the largest cell: the most coefficients one evaluation reads.
    pub max_entries: usize,
}

impl Stencil {
    pub fn new(table: &BoxSplineTable, kind: LatticeKind) -> Stencil {
        let mut sum = [0i64; 3];
        for d in &table.directions {
            (0..3).for_each(|a| sum[a] += d[a]);
        }
        let shift = sum.map(|s| s as f64 / 2.0);
        let (lo, hi) = support_box(&table.directions);
        let cells = KeyBox::covering(&table.keys.families, [0.0; 3], [PERIOD; 3]);
        let candidates: Vec<[i64; 3]> = {
            let r = |a: usize| (-hi[a]).floor() as i64..=(PERIOD - lo[a]).ceil() as i64;
            let mut v = Vec::new();
            for z in r(2) {
                for y in r(1) {
                    for x in r(0) {
                        if kind.contains([x, y, z]) {
                            v.push([x, y, z]);
                        }
                    }
                }
            }
            v
        };
        let mut ranges = Vec::with_capacity(cells.len());
        let mut entries = Vec::new();
        let mut rows = Vec::new();
        let mut max_entries = 0;
        for c in 0..cells.len() {
            let key = cells.key_at(c);
            let start = entries.len();
            for &j in &candidates {
                let shifted = cells.shifted(&key, j);
                if let Some(piece) = table
                    .keys
                    .index(&shifted)
                    .and_then(|i| table.piece_of_cell(i))
                {
                    let origin = [0, 1, 2].map(|a| FRAME[a] - j[a] as f64);
                    rows.extend(table.pieces[piece as usize].translated(origin, &table.exps));
                    entries.push(Entry {
                        offset: j,
                        offset_f: j.map(|v| v as f64),
                        piece,
                    });
                }
            }
            max_entries = max_entries.max(entries.len() - start);
            ranges.push((start as u32, entries.len() as u32));
        }
        let mut taps = Vec::new();
        let reach = (0..3).fold(0.0f64, |m, a| m.max(hi[a] - lo[a])).ceil() as i64;
        for z in -reach..=reach {
            for y in -reach..=reach {
                for x in -reach..=reach {
                    if !kind.contains([x, y, z]) {
                        continue;
                    }
                    let p = [
                        x as f64 + shift[0],
                        y as f64 + shift[1],
                        z as f64 + shift[2],
                    ];
                    let v = table.value_gradient(p).0;
                    if v.abs() > 1e-12 {
                        taps.push(([x, y, z], v));
                    }
                }
            }
        }
        Stencil {
            shift,
            cells,
            ranges,
            entries,
            rows,
            taps,
            max_entries,
        }
    }

    /// The base point and r for lattice position u (finite), the entries of r's cell and
    /// the index of its first entry.
    #[inline]
    pub fn locate(&self, u: [f64; 3]) -> ([i64; 3], [f64; 3], &[Entry], usize) {
        let w = [0, 1, 2].map(|a| u[a] + self.shift[a]);
        let b = w.map(|v| PERIOD * (v / PERIOD).floor());
        let r = [0, 1, 2].map(|a| (w[a] - b[a]).clamp(0.0, PERIOD * (1.0 - f64::EPSILON)));
        let (s, e) = match self.cells.index(&self.cells.key(r)) {
            Some(c) => self.ranges[c],
            None => (0, 0),
        };
        let entries = &self.entries[s as usize..e as usize];
        (b.map(|v| v as i64), r, entries, s as usize)
    }
}
