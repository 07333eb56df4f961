//! The cubic B-spline β³ on a line of n coefficients: the four weights of a position,
//! their derivatives, and the mirror-symmetric extension of the coefficient indices.

/// The four weights of coefficients i−1, i, i+1, i+2 at position i + t, t ∈ [0, 1].
#[inline]
pub fn weights(t: f64) -> [f64; 4] {
    // Multiplying by 1/6 rather than dividing: a division costs far more than a product
    // here, and the results differ only in the last bit.
    const SIXTH: f64 = 1.0 / 6.0;
    let s = 1.0 - t;
    let t2 = t * t;
    let t3 = t2 * t;
    [
        s * s * s * SIXTH,
        (4.0 - 6.0 * t2 + 3.0 * t3) * SIXTH,
        (1.0 + 3.0 * t + 3.0 * t2 - 3.0 * t3) * SIXTH,
        t3 * SIXTH,
    ]
}

/// d/dt of `weights(t)`.
#[inline]
pub fn derivative_weights(t: f64) -> [f64; 4] {
    let s = 1.0 - t;
    [
        -0.5 * s * s,
        1.5 * t * t - 2.0 * t,
        0.5 + t - 1.5 * t * t,
        0.5 * t * t,
    ]
}

/// The greatest Bézier coefficient of cubic segments (one a lane) whose B-spline
/// coefficients are at most c: the Bézier coefficients are non-negative combinations of
/// them, and bound the segment (the convex hull property).
#[inline(always)]
pub fn bezier_max<const N: usize>(c: [&[f32; N]; 4]) -> [f32; N] {
    const SIXTH: f32 = 1.0 / 6.0;
    const THIRD: f32 = 1.0 / 3.0;
    let greater = |a: f32, b: f32| if a > b { a } else { b };
    std::array::from_fn(|i| {
        let b0 = (c[0][i] + 4.0 * c[1][i] + c[2][i]) * SIXTH;
        let b1 = (2.0 * c[1][i] + c[2][i]) * THIRD;
        let b2 = (c[1][i] + 2.0 * c[2][i]) * THIRD;
        let b3 = (c[1][i] + 4.0 * c[2][i] + c[3][i]) * SIXTH;
        greater(greater(b0, b1), greater(b2, b3))
    })
}

/// Index j of the mirror-symmetric extension (c[−j] = c[j], c[n−1+j] = c[n−1−j], period
/// 2n−2) of a line of n ≥ 1 coefficients, folded back into [0, n).
#[inline]
pub fn mirror(j: i64, n: usize) -> usize {
    if n == 1 {
        return 0;
    }
    let last = n as i64 - 1;
    // A tap of a cell folds at most once: no division for it.
    if (-last..=2 * last).contains(&j) {
        return (if j < 0 {
            -j
        } else if j <= last {
            j
        } else {
            2 * last - j
        }) as usize;
    }
    let r = j.rem_euclid(2 * last);
    (if r <= last { r } else { 2 * last - r }) as usize
}

/// The cell i and fraction t of coordinate u (in samples) on a line of n samples, with u
/// clamped to [0, n−1]: i ∈ [0, max(n−2, 0)], so the far end is i = n−2, t = 1.
/// A NaN coordinate gives a NaN fraction (and so NaN weights), never a panic.
#[inline]
pub fn locate(u: f64, n: usize) -> (i64, f64) {
    let u = u.clamp(0.0, (n - 1) as f64);
    let i = (u.floor() as i64).min(n as i64 - 2).max(0);
    (i, u - i as f64)
}

/// Everything one output coordinate needs on one axis: the cell, the four (mirrored)
/// coefficient indices, the value weights, and the derivative weights already scaled to
/// world units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tap {
    /// The cell i: the taps read coefficients i−1 ..= i+2 of the mirrored line, which are
    /// entries i ..= i+3 of the line padded by one mirrored coefficient in front.
    pub cell: usize,
    pub index: [usize; 4],
    pub w: [f32; 4],
    pub dw: [f32; 4],
}

impl Tap {
    /// The tap of coordinate `u` (in samples) on a line of `n` samples; `derivative_scale`
    /// turns d/du into the wanted unit (1/spacing for world units).
    pub fn new(u: f64, n: usize, derivative_scale: f64) -> Tap {
        let (i, t) = locate(u, n);
        let w = weights(t);
        let dw = derivative_weights(t);
        Tap {
            cell: i as usize,
            index: if i >= 1 && i + 2 < n as i64 {
                // Interior: no folding, so no divisions (this runs 3× per spline evaluation).
                let i = i as usize;
                [i - 1, i, i + 1, i + 2]
            } else {
                [0, 1, 2, 3].map(|q| mirror(i - 1 + q as i64, n))
            },
            w: w.map(|x| x as f32),
            dw: dw.map(|x| (x * derivative_scale) as f32),
        }
    }
}

/// The line `c` padded for `Tap::cell`: padded[p] = c[mirror(p − 1)], p < n + 3 (enough
/// for every cell, including the n = 1 and n = 2 lines whose taps fold more than once).
pub fn pad_mirrored(c: &[f32], padded: &mut Vec<f32>) {
    let n = c.len();
    let at = |j: i64| c[mirror(j, n)];
    padded.clear();
    padded.push(at(-1));
    padded.extend_from_slice(c);
    padded.extend([at(n as i64), at(n as i64 + 1)]);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_partition_unity_and_derivatives_sum_to_zero() {
        for k in 0..=10 {
            let t = k as f64 / 10.0;
            let w = weights(t);
            let d = derivative_weights(t);
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
            assert!(d.iter().sum::<f64>().abs() < 1e-15);
            // Finite differences of the weights agree with the derivative weights.
            let h = 1e-6;
            let (wp, wm) = (weights(t + h), weights(t - h));
            for q in 0..4 {
                assert!(((wp[q] - wm[q]) / (2.0 * h) - d[q]).abs() < 1e-8);
            }
        }
        assert_eq!(weights(0.0), [1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0, 0.0]);
    }

    #[test]
    fn mirror_folds_both_ends() {
        let folded: Vec<usize> = (-5..=9).map(|j| mirror(j, 4)).collect();
        assert_eq!(folded, vec![1, 2, 3, 2, 1, 0, 1, 2, 3, 2, 1, 0, 1, 2, 3]);
        assert_eq!(mirror(-1, 2), 1);
        assert_eq!(mirror(3, 2), 1);
        assert_eq!(mirror(-7, 1), 0);
    }

    #[test]
    fn padded_lines_hold_every_tap_in_order() {
        for n in 1..6 {
            let c: Vec<f32> = (0..n).map(|i| i as f32).collect();
            let mut padded = Vec::new();
            pad_mirrored(&c, &mut padded);
            for k in 0..=4 * n {
                let tap = Tap::new(k as f64 / 4.0, n, 1.0);
                let direct = tap.index.map(|i| c[i]);
                assert_eq!(
                    padded[tap.cell..tap.cell + 4],
                    direct,
                    "n {n}, u {}",
                    k as f64 / 4.0
                );
            }
        }
    }

    #[test]
    fn locate_clamps_to_the_line() {
        assert_eq!(locate(-3.0, 10), (0, 0.0));
        assert_eq!(locate(9.0, 10), (8, 1.0));
        assert_eq!(locate(42.0, 10), (8, 1.0));
        assert_eq!(locate(4.25, 10), (4, 0.25));
        assert_eq!(locate(0.7, 1), (0, 0.0));
        assert!(locate(f64::NAN, 10).1.is_nan());
    }
}
