//! Splitting an interval into pieces on which a quartic is monotone, for the torus ray
//! test: the breaks are the real roots of its derivative (a cubic), found by bisection on
//! the cubic's own monotone pieces, whose breaks are the closed-form roots of the
//! quadratic second derivative. Robust where closed-form quartic solvers are not.

/// p(t) for coefficients c[0] + c[1]·t + …, lowest degree first (Horner).
pub fn eval(c: &[f64], t: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &k| acc * t + k)
}

fn derivative<const N: usize, const M: usize>(c: &[f64; N]) -> [f64; M] {
    let mut d = [0.0; M];
    for (i, v) in d.iter_mut().enumerate() {
        *v = c[i + 1] * (i + 1) as f64;
    }
    d
}

/// Real roots of c0 + c1·t + c2·t² strictly inside (lo, hi), ascending.
fn quadratic_roots_in(c: [f64; 3], lo: f64, hi: f64) -> Vec<f64> {
    let [c0, c1, c2] = c;
    let mut roots = Vec::with_capacity(2);
    if c2 == 0.0 {
        if c1 != 0.0 {
            roots.push(-c0 / c1);
        }
    } else {
        let disc = c1 * c1 - 4.0 * c2 * c0;
        if disc >= 0.0 {
            // The stable pair: q = −(c1 + sign(c1)·√disc)/2, roots q/c2 and c0/q.
            let q = -0.5 * (c1 + c1.signum() * disc.sqrt());
            roots.push(q / c2);
            if q != 0.0 {
                roots.push(c0 / q);
            }
        }
    }
    roots.retain(|&r| lo < r && r < hi);
    roots.sort_by(f64::total_cmp);
    roots
}

/// The root of a function monotone on [a, b] with a sign change there, by bisection to
/// adjacent floats.
fn monotone_root(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let fa_neg = f(a) < 0.0;
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        if (f(m) < 0.0) == fa_neg {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// lo, the critical points of the quartic `c` inside (lo, hi) in ascending order, and hi:
/// consecutive entries bound pieces on which the quartic is monotone.
pub fn quartic_monotone_breaks(c: &[f64; 5], lo: f64, hi: f64) -> Vec<f64> {
    let d1: [f64; 4] = derivative(c);
    let d2: [f64; 3] = derivative(&d1);
    let mut cubic_breaks = vec![lo];
    cubic_breaks.extend(quadratic_roots_in(d2, lo, hi));
    cubic_breaks.push(hi);
    let mut breaks = vec![lo];
    for w in cubic_breaks.windows(2) {
        let (fa, fb) = (eval(&d1, w[0]), eval(&d1, w[1]));
        if (fa < 0.0) != (fb < 0.0) && fa != 0.0 && fb != 0.0 {
            breaks.push(monotone_root(|t| eval(&d1, t), w[0], w[1]));
        } else if fb == 0.0 && w[1] < hi {
            breaks.push(w[1]);
        }
    }
    breaks.push(hi);
    breaks
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn breaks_of_a_quartic_with_three_critical_points() {
        // p = (t² − 1)² = 1 − 2t² + t⁴: critical points −1, 0, 1.
        let b = quartic_monotone_breaks(&[1.0, 0.0, -2.0, 0.0, 1.0], -3.0, 2.5);
        assert_eq!(b.len(), 5);
        for (got, want) in b.iter().zip([-3.0, -1.0, 0.0, 1.0, 2.5]) {
            assert!((got - want).abs() < 1e-12, "{b:?}");
        }
    }

    #[test]
    fn quadratic_roots_are_stable() {
        let r = quadratic_roots_in([1e-8, -1.0, 1e-8], -1.0, 1e10);
        assert_eq!(r.len(), 2);
        assert!((r[0] - 1e-8).abs() < 1e-20);
    }
}
