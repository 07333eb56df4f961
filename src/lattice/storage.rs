//! Scalar fields on a box of lattice points, stored as the lattice's cubic sub-grids
//! (cosets): CC one array, BCC two interleaved cubic grids, FCC four. Each coset is a
//! dense x-fastest array of exactly the coset's points inside the box, and the cosets are
//! stored one after another in the order of `LatticeKind::cosets`, so a grid of `T`
//! costs exactly `size_of::<T>()` bytes per sample (4 bytes for f32) plus a few words.

use crate::geometry::add_i;

use super::{LatticeError, LatticeKind};

/// One cubic sub-grid: points first + stride·(i, j, k), i < dims[0], …
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Coset {
    pub first: [i64; 3],
    pub dims: [usize; 3],
    pub base: usize,
}

/// Which lattice points a grid holds (all points p with lo ≤ p ≤ hi per axis) and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LatticeLayout {
    kind: LatticeKind,
    lo: [i64; 3],
    hi: [i64; 3],
    cosets: Vec<Coset>,
    len: usize,
    /// hi − lo per axis, for the one-compare-per-axis box test.
    span: [u64; 3],
    /// log2 of the coset stride.
    shift: u32,
    /// Per coset, [offset, x stride, y stride] with index(p) = offset + (p_z >> shift)·sy +
    /// (p_y >> shift)·sx + (p_x >> shift): a point of the coset has the parities of the
    /// coset's first point, so (p − first) >> shift = (p >> shift) − (first >> shift).
    linear: [[i64; 3]; 4],
}

impl LatticeLayout {
    /// The layout of all lattice points in the integer box [lo, hi] (inclusive).
    pub fn new(kind: LatticeKind, lo: [i64; 3], hi: [i64; 3]) -> Result<Self, LatticeError> {
        if (0..3).any(|a| lo[a] > hi[a]) {
            return Err(LatticeError::EmptyBox { lo, hi });
        }
        let stride = kind.coset_stride();
        let mut cosets = Vec::with_capacity(kind.cosets().len());
        let mut base = 0usize;
        for off in kind.cosets() {
            let mut first = [0; 3];
            let mut dims = [0usize; 3];
            for a in 0..3 {
                first[a] = lo[a] + (off[a] - lo[a]).rem_euclid(stride);
                dims[a] = if first[a] > hi[a] {
                    0
                } else {
                    ((hi[a] - first[a]) / stride + 1) as usize
                };
            }
            cosets.push(Coset { first, dims, base });
            base += dims[0] * dims[1] * dims[2];
        }
        let shift = stride.trailing_zeros();
        let mut linear = [[0i64; 3]; 4];
        for (l, c) in linear.iter_mut().zip(&cosets) {
            let (sx, sy) = (c.dims[0] as i64, (c.dims[0] * c.dims[1]) as i64);
            let f = c.first.map(|v| v >> shift);
            *l = [c.base as i64 - f[2] * sy - f[1] * sx - f[0], sx, sy];
        }
        Ok(LatticeLayout {
            kind,
            lo,
            hi,
            cosets,
            len: base,
            span: [0, 1, 2].map(|a| hi[a].wrapping_sub(lo[a]) as u64),
            shift,
            linear,
        })
    }

    pub fn kind(&self) -> LatticeKind {
        self.kind
    }

    /// Lowest corner of the box, in lattice units.
    pub fn lo(&self) -> [i64; 3] {
        self.lo
    }

    /// Highest corner of the box, in lattice units.
    pub fn hi(&self) -> [i64; 3] {
        self.hi
    }

    pub fn cosets(&self) -> &[Coset] {
        &self.cosets
    }

    /// Number of lattice points held.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn contains(&self, p: [i64; 3]) -> bool {
        (0..3).all(|a| self.lo[a] <= p[a] && p[a] <= self.hi[a]) && self.kind.contains(p)
    }

    /// Storage index of lattice point `p`, or None when p is outside the box (or not a
    /// point of this lattice). O(1): a parity test, shifts and one multiply-add per axis,
    /// from precomputed strides and offsets with no bounds-checked coset access, because
    /// fits and builds call it per cell.
    #[inline(always)]
    pub fn index(&self, p: [i64; 3]) -> Option<usize> {
        // Offsets from lo as unsigned: a point below lo wraps to a huge offset, so the box
        // test is one compare per axis.
        let r = [0, 1, 2].map(|a| p[a].wrapping_sub(self.lo[a]) as u64);
        if (r[0] > self.span[0]) | (r[1] > self.span[1]) | (r[2] > self.span[2])
            || !self.kind.contains(p)
        {
            return None;
        }
        let [off, sx, sy] = self.linear[self.kind.coset_of(p) & 3];
        let s = self.shift;
        Some((off + (p[2] >> s) * sy + (p[1] >> s) * sx + (p[0] >> s)) as usize)
    }

    /// The lattice point stored at `index` (< len).
    pub fn point(&self, index: usize) -> [i64; 3] {
        let c = self
            .cosets
            .iter()
            .rev()
            .find(|c| c.base <= index)
            .expect("index below the first coset base");
        let local = index - c.base;
        let (i, rest) = (local % c.dims[0], local / c.dims[0]);
        let (j, k) = (rest % c.dims[1], rest / c.dims[1]);
        let s = self.kind.coset_stride();
        [
            c.first[0] + s * i as i64,
            c.first[1] + s * j as i64,
            c.first[2] + s * k as i64,
        ]
    }

    /// For the points of coset `c`, where each face neighbour p + n lies: its coset and
    /// the offset of its sub-grid coordinates (see `offset_steps`). A scan over a coset's
    /// rows then finds neighbours with additions only.
    pub fn face_neighbour_steps(&self, c: usize) -> Vec<(usize, [i64; 3])> {
        self.offset_steps(c, self.kind.faces())
    }

    /// For the points of coset `c`, where each p + d (d a lattice vector) lies: its coset
    /// and the offset of its sub-grid coordinates (exact: p + d − first' is a multiple of
    /// the stride).
    pub fn offset_steps(&self, c: usize, offsets: &[[i64; 3]]) -> Vec<(usize, [i64; 3])> {
        let kind = self.kind;
        let stride = kind.coset_stride();
        let first = self.cosets[c].first;
        offsets
            .iter()
            .map(|n| {
                let q = add_i(first, *n);
                let c2 = kind.coset_of(q);
                let f2 = self.cosets[c2].first;
                (c2, [0, 1, 2].map(|a| (q[a] - f2[a]).div_euclid(stride)))
            })
            .collect()
    }
}

/// Fixed lattice offsets (taps) around a centre, as storage offsets: where the centre's
/// taps all lie inside the box, each tap's coset holds the point at the centre's sub-grid
/// coordinates, so its storage index is that point's plus a constant. A gather is then one
/// addition a tap instead of a full index computation.
#[derive(Debug, Clone)]
pub struct StorageWindow {
    /// Per coset of the centre: per tap, the coset it falls in and its storage offset.
    steps: Vec<Vec<(usize, isize)>>,
    /// The largest |offset| component: the box margin a centre needs.
    reach: i64,
}

impl StorageWindow {
    pub fn new(layout: &LatticeLayout, offsets: &[[i64; 3]]) -> Self {
        let steps = (0..layout.cosets().len())
            .map(|c| {
                layout
                    .offset_steps(c, offsets)
                    .into_iter()
                    .map(|(c2, d)| {
                        let n = layout.cosets()[c2].dims;
                        let delta = (d[2] * n[1] as i64 + d[1]) * n[0] as i64 + d[0];
                        (c2, delta as isize)
                    })
                    .collect()
            })
            .collect();
        let reach = offsets.iter().flatten().fold(0, |m, c| m.max(c.abs()));
        StorageWindow { steps, reach }
    }

    /// The storage indices of p's taps, in the order given to `new`, when p and all its
    /// taps lie inside the box of `layout` (the layout given to `new`); else None.
    #[inline]
    pub fn indices<'a>(
        &'a self,
        layout: &LatticeLayout,
        p: [i64; 3],
    ) -> Option<impl Iterator<Item = usize> + 'a> {
        let (lo, hi, r) = (layout.lo(), layout.hi(), self.reach);
        if !(0..3).all(|a| lo[a] <= p[a] - r && p[a] + r <= hi[a]) {
            return None;
        }
        let i = layout.index(p)?;
        let c = layout.kind().coset_of(p);
        let cosets = layout.cosets();
        let local = i - cosets[c].base;
        let (x, rest) = (local % cosets[c].dims[0], local / cosets[c].dims[0]);
        let (y, z) = (rest % cosets[c].dims[1], rest / cosets[c].dims[1]);
        // At most four cosets (FCC); no allocation per centre.
        let mut origin = [0usize; 4];
        for (o, q) in origin.iter_mut().zip(cosets) {
            *o = q.base + (z * q.dims[1] + y) * q.dims[0] + x;
        }
        Some(
            self.steps[c]
                .iter()
                .map(move |&(c2, d)| (origin[c2] as isize + d) as usize),
        )
    }
}

/// A value of type `T` at every lattice point of a layout.
#[derive(Debug, Clone, PartialEq)]
pub struct LatticeGrid<T> {
    layout: LatticeLayout,
    data: Vec<T>,
}

impl<T> LatticeGrid<T> {
    /// Wraps values given in storage order; `data.len()` must equal `layout.len()`.
    pub fn from_vec(layout: LatticeLayout, data: Vec<T>) -> Option<Self> {
        (data.len() == layout.len()).then_some(LatticeGrid { layout, data })
    }

    /// Fills the grid from a function of the lattice point, in parallel.
    pub fn from_fn<F>(layout: LatticeLayout, f: F) -> Self
    where
        T: Send,
        F: Fn([i64; 3]) -> T + Sync,
    {
        use rayon::prelude::*;
        let data = (0..layout.len())
            .into_par_iter()
            .with_min_len(4096)
            .map(|i| f(layout.point(i)))
            .collect();
        LatticeGrid { layout, data }
    }

    pub fn layout(&self) -> &LatticeLayout {
        &self.layout
    }

    pub fn data(&self) -> &[T] {
        &self.data
    }

    pub fn into_data(self) -> Vec<T> {
        self.data
    }

    /// The value at lattice point `p`, None outside the box.
    #[inline]
    pub fn get(&self, p: [i64; 3]) -> Option<&T> {
        self.layout.index(p).map(|i| &self.data[i])
    }

    /// Bytes of sample storage (excluding the constant-size layout).
    pub fn bytes(&self) -> usize {
        self.data.len() * std::mem::size_of::<T>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_and_point_are_inverse_over_the_box_and_none_outside() {
        for kind in [LatticeKind::Cc, LatticeKind::Bcc, LatticeKind::Fcc] {
            let (lo, hi) = ([-5, -2, -7], [4, 6, 1]);
            let layout = LatticeLayout::new(kind, lo, hi).unwrap();
            let mut seen = vec![false; layout.len()];
            for z in lo[2] - 2..=hi[2] + 2 {
                for y in lo[1] - 2..=hi[1] + 2 {
                    for x in lo[0] - 2..=hi[0] + 2 {
                        let p = [x, y, z];
                        match layout.index(p) {
                            Some(i) => {
                                assert!(layout.contains(p), "{kind:?} {p:?}");
                                assert_eq!(layout.point(i), p, "{kind:?}");
                                assert!(!seen[i], "{kind:?} index {i} twice");
                                seen[i] = true;
                            }
                            None => assert!(!layout.contains(p), "{kind:?} {p:?}"),
                        }
                    }
                }
            }
            assert!(
                seen.iter().all(|&s| s),
                "{kind:?}: every index is some point's"
            );
        }
    }
}
