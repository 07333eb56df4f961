/// Solves A x = b for a symmetric positive definite A by Cholesky factorisation (the
/// normal equations of a weighted least-squares fit are such a system; half the work of
/// Gaussian elimination, no pivot search). None when A is not positive definite to working
/// precision (too few or degenerate points).
// Matrix code: row and column indices say more than iterator chains.
#[allow(clippy::needless_range_loop)]
pub(crate) fn solve_spd<const N: usize>(a: [[f64; N]; N], b: [f64; N]) -> Option<[f64; N]> {
    let scale = (0..N).fold(0.0f64, |m, i| m.max(a[i][i]));
    let mut l = [[0.0f64; N]; N];
    for i in 0..N {
        for j in 0..=i {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if s <= 1e-12 * scale {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    // L y = b, then Lᵀ x = y.
    let mut y = [0.0f64; N];
    for i in 0..N {
        let s: f64 = (0..i).map(|k| l[i][k] * y[k]).sum();
        y[i] = (b[i] - s) / l[i][i];
    }
    let mut x = [0.0f64; N];
    for i in (0..N).rev() {
        let s: f64 = (i + 1..N).map(|k| l[k][i] * x[k]).sum();
        x[i] = (y[i] - s) / l[i][i];
    }
    Some(x)
}
