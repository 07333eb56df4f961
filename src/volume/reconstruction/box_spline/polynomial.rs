//! Trivariate polynomials of low degree in monomial form about a centre: value and
//! gradient, and the least-squares fit through samples (Householder QR, in f64).

/// Highest degree a `Polynomial` holds.
pub(super) const MAX_DEGREE: usize = 7;

/// The exponents (i, j, k) with i + j + k ≤ degree, in a fixed order.
pub(super) fn exponents(degree: usize) -> Vec<[usize; 3]> {
    let mut e = Vec::new();
    for total in 0..=degree {
        for i in (0..=total).rev() {
            for j in (0..=total - i).rev() {
                e.push([i, j, total - i - j]);
            }
        }
    }
    e
}

/// Σ_m c_m·u^e_m and its gradient in u, for the exponents `exps` (degree ≤ MAX_DEGREE).
#[inline]
pub(super) fn monomial_sum(
    coefficients: &[f64],
    u: [f64; 3],
    exps: &[[usize; 3]],
) -> (f64, [f64; 3]) {
    // q[a][e + 1] = u_a^e and q[a][0] = 0, so the derivative's u^(e − 1) needs no branch
    // at e = 0.
    let mut q = [[0.0f64; MAX_DEGREE + 2]; 3];
    for a in 0..3 {
        q[a][1] = 1.0;
        for e in 2..MAX_DEGREE + 2 {
            q[a][e] = q[a][e - 1] * u[a];
        }
    }
    let (mut v, mut g) = (0.0, [0.0; 3]);
    for (c, &[i, j, k]) in coefficients.iter().zip(exps) {
        let (x0, y0, z0) = (q[0][i + 1], q[1][j + 1], q[2][k + 1]);
        v += c * x0 * y0 * z0;
        g[0] += c * i as f64 * q[0][i] * y0 * z0;
        g[1] += c * j as f64 * x0 * q[1][j] * z0;
        g[2] += c * k as f64 * x0 * y0 * q[2][k];
    }
    (v, g)
}

/// Σ c_m · u^e_m with u = (x − centre)·inv_scale: one piece of a piecewise polynomial.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Polynomial {
    pub center: [f64; 3],
    pub inv_scale: f64,
    /// Per exponent of `exponents(degree)`, in that order.
    pub coefficients: Vec<f64>,
}

impl Polynomial {
    /// Value and gradient at `x`; `exps` are `exponents(degree)` of this polynomial.
    #[inline]
    pub fn value_gradient(&self, x: [f64; 3], exps: &[[usize; 3]]) -> (f64, [f64; 3]) {
        let u = [0, 1, 2].map(|a| (x[a] - self.center[a]) * self.inv_scale);
        let (v, g) = monomial_sum(&self.coefficients, u, exps);
        (v, g.map(|d| d * self.inv_scale))
    }

    /// The same polynomial in the frame v = x − `origin`: its coefficients per exponent of
    /// `exps`, by binomial expansion of u = (v + origin − centre)·inv_scale.
    pub fn translated(&self, origin: [f64; 3], exps: &[[usize; 3]]) -> Vec<f64> {
        let degree = exps.iter().map(|e| e[0] + e[1] + e[2]).max().unwrap_or(0);
        let mut at = vec![usize::MAX; (degree + 1).pow(3)];
        let slot = |e: [usize; 3]| (e[0] * (degree + 1) + e[1]) * (degree + 1) + e[2];
        for (m, e) in exps.iter().enumerate() {
            at[slot(*e)] = m;
        }
        let s = self.inv_scale;
        let beta = [0, 1, 2].map(|a| (origin[a] - self.center[a]) * s);
        // Per axis and exponent e: the coefficients of v^k in (s·v + β)^e.
        let expand = |a: usize, e: usize| -> Vec<f64> {
            let mut row = vec![1.0];
            for _ in 0..e {
                let mut next = vec![0.0; row.len() + 1];
                for (k, c) in row.iter().enumerate() {
                    next[k] += c * beta[a];
                    next[k + 1] += c * s;
                }
                row = next;
            }
            row
        };
        let mut out = vec![0.0; exps.len()];
        for (c, e) in self.coefficients.iter().zip(exps) {
            let (x, y, z) = (expand(0, e[0]), expand(1, e[1]), expand(2, e[2]));
            for (i, cx) in x.iter().enumerate() {
                for (j, cy) in y.iter().enumerate() {
                    for (k, cz) in z.iter().enumerate() {
                        out[at[slot([i, j, k])]] += c * cx * cy * cz;
                    }
                }
            }
        }
        out
    }

    /// The least-squares polynomial of `degree` through `values` at `points` (at least as
    /// many points as monomials, in general position), with the largest residual.
    pub fn fit(degree: usize, points: &[[f64; 3]], values: &[f64]) -> (Polynomial, f64) {
        let exps = exponents(degree);
        let (m, n) = (points.len(), exps.len());
        let mut center = [0.0; 3];
        for p in points {
            (0..3).for_each(|a| center[a] += p[a] / m as f64);
        }
        let radius = points.iter().fold(0.0f64, |r, p| {
            (0..3).fold(r, |r, a| r.max((p[a] - center[a]).abs()))
        });
        let inv_scale = if radius > 0.0 { 1.0 / radius } else { 1.0 };
        let basis = Polynomial {
            center,
            inv_scale,
            coefficients: vec![0.0; n],
        };
        // Column-major m × n matrix of the monomials at the points.
        let mut a = vec![0.0; m * n];
        for (r, p) in points.iter().enumerate() {
            let u = [0, 1, 2].map(|k| (p[k] - center[k]) * inv_scale);
            for (c, e) in exps.iter().enumerate() {
                a[c * m + r] =
                    u[0].powi(e[0] as i32) * u[1].powi(e[1] as i32) * u[2].powi(e[2] as i32);
            }
        }
        let coefficients = least_squares(&mut a, m, n, values.to_vec());
        let fitted = Polynomial {
            coefficients,
            ..basis
        };
        let residual = points.iter().zip(values).fold(0.0f64, |w, (p, v)| {
            w.max((fitted.value_gradient(*p, &exps).0 - v).abs())
        });
        (fitted, residual)
    }
}

/// min ‖A·x − b‖ for a column-major m × n matrix A (m ≥ n, full rank), by Householder QR.
fn least_squares(a: &mut [f64], m: usize, n: usize, mut b: Vec<f64>) -> Vec<f64> {
    for k in 0..n {
        let col = k * m;
        let norm = a[col + k..col + m]
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt();
        if norm == 0.0 {
            continue;
        }
        let alpha = if a[col + k] > 0.0 { -norm } else { norm };
        // v = column − α·e_k, stored in place; H = I − 2·v·vᵀ/(vᵀ·v).
        a[col + k] -= alpha;
        let vv: f64 = a[col + k..col + m].iter().map(|v| v * v).sum();
        for j in k + 1..n {
            let cj = j * m;
            let d: f64 = (k..m).map(|i| a[col + i] * a[cj + i]).sum();
            let f = 2.0 * d / vv;
            for i in k..m {
                a[cj + i] -= f * a[col + i];
            }
        }
        let d: f64 = (k..m).map(|i| a[col + i] * b[i]).sum();
        let f = 2.0 * d / vv;
        for i in k..m {
            b[i] -= f * a[col + i];
        }
        a[col + k] = alpha;
    }
    // Back substitution with R (the diagonal in a[k·m + k], above it the columns' tops).
    let mut x = vec![0.0; n];
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|j| a[j * m + k] * x[j]).sum();
        x[k] = if a[k * m + k] != 0.0 {
            (b[k] - s) / a[k * m + k]
        } else {
            0.0
        };
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fit_recovers_a_quintic_and_its_gradient() {
        let f =
            |p: [f64; 3]| 1.0 + p[0] * p[1] * p[1] - 2.0 * p[2].powi(5) + 0.5 * p[0].powi(3) * p[2];
        let df = |p: [f64; 3]| {
            [
                p[1] * p[1] + 1.5 * p[0] * p[0] * p[2],
                2.0 * p[0] * p[1],
                -10.0 * p[2].powi(4) + 0.5 * p[0].powi(3),
            ]
        };
        let points: Vec<[f64; 3]> = (0..120)
            .map(|i| {
                let t = i as f64;
                [
                    0.1 + (t * 0.754).fract(),
                    2.0 + (t * 0.569).fract(),
                    -1.0 + (t * 0.4656).fract(),
                ]
            })
            .collect();
        let values: Vec<f64> = points.iter().map(|&p| f(p)).collect();
        let (poly, residual) = Polynomial::fit(5, &points, &values);
        assert!(residual < 1e-11, "{residual}");
        let exps = exponents(5);
        assert_eq!(exps.len(), 56);
        let x = [0.4, 2.3, -0.6];
        let (v, g) = poly.value_gradient(x, &exps);
        assert!((v - f(x)).abs() < 1e-11, "{v}");
        let want = df(x);
        for a in 0..3 {
            assert!((g[a] - want[a]).abs() < 1e-9, "{g:?} vs {want:?}");
        }
        let origin = [1.0, 1.5, -0.5];
        let moved = poly.translated(origin, &exps);
        let (mv, mg) = monomial_sum(&moved, [0, 1, 2].map(|a| x[a] - origin[a]), &exps);
        assert!((mv - v).abs() < 1e-11, "{mv} vs {v}");
        for a in 0..3 {
            assert!((mg[a] - g[a]).abs() < 1e-9, "{mg:?} vs {g:?}");
        }
    }
}
