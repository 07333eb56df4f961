//! The small dense solve behind the least-squares fits.

use crate::geometry::dot_n;

/// Solves A x = b for a symmetric positive definite A by Cholesky factorisation (the
/// normal equations of a weighted least-squares fit are such a system; half the work of
/// Gaussian elimination, no pivot search). None when A is not positive definite to working
/// precision (too few or degenerate points).
// Matrix code: row and column indices say more than iterator chains.
#[allow(clippy::needless_range_loop)]
pub(crate) fn solve_spd<const N: usize>(a: [[f64; N]; N], b: [f64; N]) -> Option<[f64; N]> {
    let scale = (0..N).fold(0.0f64, |m, i| m.max(a[i][i]));
    let mut l = [[0.0f64; N]; N];
    // 1 / l[j][j]: one division per row instead of one per entry.
    let mut inv = [0.0f64; N];
    // Row slices and zipped dot products rather than indexed inner loops: no bounds checks
    // and no range iterators in the inner loop, where the solve spends its time.
    for i in 0..N {
        let (done, rest) = l.split_at_mut(i);
        let row = &mut rest[0];
        for j in 0..i {
            let s = a[i][j] - dot_n(&row[..j], &done[j][..j]);
            row[j] = s * inv[j];
        }
        let s = a[i][i] - dot_n(&row[..i], &row[..i]);
        if s <= 1e-12 * scale {
            return None;
        }
        row[i] = s.sqrt();
        inv[i] = 1.0 / row[i];
    }
    // L y = b, then Lᵀ x = y.
    let mut y = [0.0f64; N];
    for i in 0..N {
        y[i] = (b[i] - dot_n(&l[i][..i], &y[..i])) * inv[i];
    }
    let mut x = [0.0f64; N];
    for i in (0..N).rev() {
        let s: f64 = (i + 1..N).map(|k| l[k][i] * x[k]).sum();
        x[i] = (y[i] - s) * inv[i];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_known_system_and_rejects_a_singular_one() {
        // A = Mᵀ M + I for a fixed M, x known.
        let m = [[1.0, 2.0, 0.5], [0.0, 1.0, -1.0], [3.0, 0.2, 1.0]];
        let mut a = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] = (0..3).map(|k| m[k][i] * m[k][j]).sum::<f64>() + (i == j) as u8 as f64;
            }
        }
        let x = [0.7, -1.3, 2.1];
        let b = [0, 1, 2].map(|i| (0..3).map(|j| a[i][j] * x[j]).sum::<f64>());
        let got = solve_spd::<3>(a, b).unwrap();
        for i in 0..3 {
            assert!((got[i] - x[i]).abs() < 1e-12, "{got:?}");
        }
        assert!(solve_spd::<2>([[1.0, 1.0], [1.0, 1.0]], [1.0, 2.0]).is_none());
    }
}
