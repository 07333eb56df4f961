//! The exact inverse of each coset's own block of the interpolation matrix: with zero
//! coefficients beyond the box that block is the Kronecker product of three tridiagonal
//! matrices tridiag(1/6, 2/3, 1/6), so its inverse is three tridiagonal solves, one per
//! axis (the conjugate-gradient preconditioner).

use rayon::prelude::*;

use crate::lattice::Coset;

/// Forward-elimination factors of tridiag(1/6, 2/3, 1/6) of order n: the reciprocal
/// pivots and the super-diagonal over the pivot.
#[derive(Debug, Clone, PartialEq)]
struct Factors {
    inverse_pivot: Vec<f64>,
    upper: Vec<f64>,
}

impl Factors {
    fn new(n: usize) -> Factors {
        let (off, diag) = (1.0 / 6.0, 2.0 / 3.0);
        let mut inverse_pivot = Vec::with_capacity(n);
        let mut upper = Vec::with_capacity(n);
        let mut previous = 0.0;
        for _ in 0..n {
            let pivot = diag - off * previous;
            inverse_pivot.push(1.0 / pivot);
            previous = off / pivot;
            upper.push(previous);
        }
        Factors {
            inverse_pivot,
            upper,
        }
    }

    /// Solves along a line of `n` lanes-wide entries (entry k at k·lanes .. (k+1)·lanes).
    fn solve_lanes(&self, v: &mut [f64], lanes: usize) {
        let n = self.upper.len();
        let off = 1.0 / 6.0;
        for k in 0..n {
            let (done, rest) = v.split_at_mut(k * lanes);
            let row = &mut rest[..lanes];
            let m = self.inverse_pivot[k];
            if k == 0 {
                row.iter_mut().for_each(|x| *x *= m);
            } else {
                let prev = &done[(k - 1) * lanes..];
                row.iter_mut()
                    .zip(prev)
                    .for_each(|(x, p)| *x = (*x - off * p) * m);
            }
        }
        for k in (0..n.saturating_sub(1)).rev() {
            let (head, tail) = v.split_at_mut((k + 1) * lanes);
            let u = self.upper[k];
            head[k * lanes..]
                .iter_mut()
                .zip(&tail[..lanes])
                .for_each(|(x, next)| *x -= u * next);
        }
    }
}

/// M⁻¹ for M the coset-diagonal blocks of the interpolation matrix.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct BlockJacobi {
    cosets: Vec<(Coset, [Factors; 3])>,
}

impl BlockJacobi {
    pub fn new(cosets: &[Coset]) -> BlockJacobi {
        BlockJacobi {
            cosets: cosets
                .iter()
                .filter(|c| c.dims.iter().all(|&n| n > 0))
                .map(|c| (*c, c.dims.map(Factors::new)))
                .collect(),
        }
    }

    /// z = M⁻¹·r.
    pub fn apply(&self, r: &[f64], z: &mut [f64]) {
        z.copy_from_slice(r);
        for (c, f) in &self.cosets {
            let [nx, ny, nz] = c.dims;
            let v = &mut z[c.base..c.base + nx * ny * nz];
            v.par_chunks_mut(nx * ny)
                .for_each_init(Vec::new, |t, slab| {
                    // Along x with the rows transposed into lanes, then along y.
                    t.resize(nx * ny, 0.0);
                    for (j, row) in slab.chunks_exact(nx).enumerate() {
                        for (i, x) in row.iter().enumerate() {
                            t[i * ny + j] = *x;
                        }
                    }
                    f[0].solve_lanes(t, ny);
                    for (j, row) in slab.chunks_exact_mut(nx).enumerate() {
                        for (i, x) in row.iter_mut().enumerate() {
                            *x = t[i * ny + j];
                        }
                    }
                    f[1].solve_lanes(slab, nx);
                });
            // Along z the lanes are whole slabs, solved in one sweep.
            f[2].solve_lanes(v, nx * ny);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::operator::CosetOperator;
    use super::*;
    use crate::lattice::{LatticeKind, LatticeLayout};

    #[test]
    fn inverts_each_cosets_own_block() {
        // On CC the operator is one coset's block: M⁻¹·A is the identity.
        for hi in [[0, 0, 0], [1, 4, 2], [7, 5, 6]] {
            let layout = LatticeLayout::new(LatticeKind::Cc, [0; 3], hi).unwrap();
            let n = layout.len();
            let v: Vec<f64> = (0..n).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
            let mut av = vec![0.0; n];
            CosetOperator::new(layout.cosets(), layout.cosets(), 1).apply(&v, &mut av);
            let mut back = vec![0.0; n];
            BlockJacobi::new(layout.cosets()).apply(&av, &mut back);
            for (a, b) in back.iter().zip(&v) {
                assert!((a - b).abs() < 1e-12, "{hi:?}: {a} vs {b}");
            }
        }
    }
}
