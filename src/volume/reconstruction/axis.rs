//! One axis of one coset's cubic B-spline: the four coefficients around a position on a
//! line of n coefficients, with every coefficient beyond the line 0.

use crate::volume::bspline::{derivative_weights, weights};

/// The four taps of one axis. A tap beyond the line keeps a valid (clamped) index and
/// weight 0, so the gather over 4×4×4 taps needs no branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct AxisTaps {
    pub index: [usize; 4],
    pub w: [f64; 4],
    pub dw: [f64; 4],
}

impl AxisTaps {
    /// The taps at t (coefficient k sits at t = k) on a line of n coefficients;
    /// `derivative_scale` turns d/dt into world units. A NaN t gives NaN weights (on a
    /// line of n ≥ 1), an empty line weights 0.
    #[inline]
    pub fn new(t: f64, n: usize, derivative_scale: f64) -> AxisTaps {
        let last = n as i64 - 1;
        // β³ vanishes 2 coefficients from its centre: beyond that every weight is 0.
        if n == 0 || t < -2.0 || t > (last + 2) as f64 {
            return AxisTaps {
                index: [0; 4],
                w: [0.0; 4],
                dw: [0.0; 4],
            };
        }
        let cell = if t.is_nan() { 0 } else { t.floor() as i64 };
        let (w, dw) = (
            weights(t - cell as f64),
            derivative_weights(t - cell as f64),
        );
        let mut taps = AxisTaps {
            index: [0; 4],
            w: [0.0; 4],
            dw: [0.0; 4],
        };
        for q in 0..4 {
            let k = cell - 1 + q as i64;
            let inside = (0..=last).contains(&k);
            taps.index[q] = k.clamp(0, last) as usize;
            taps.w[q] = if inside { w[q] } else { 0.0 };
            taps.dw[q] = if inside {
                dw[q] * derivative_scale
            } else {
                0.0
            };
        }
        taps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The line's spline Σ c[k]·β³(t − k) through the taps.
    fn line_value(c: &[f64], t: f64) -> (f64, f64) {
        let taps = AxisTaps::new(t, c.len(), 1.0);
        (0..4).fold((0.0, 0.0), |(v, d), q| {
            let ck = c[taps.index[q]];
            (v + taps.w[q] * ck, d + taps.dw[q] * ck)
        })
    }

    #[test]
    fn taps_beyond_the_line_weigh_nothing_and_the_spline_fades_out() {
        let c = [1.0, 1.0, 1.0, 1.0, 1.0];
        // Inside, at least 1 from either end, the B-splines sum to 1.
        for k in 4..=12 {
            let t = k as f64 / 4.0;
            assert!((line_value(&c, t).0 - 1.0).abs() < 1e-15, "t {t}");
        }
        // At the end coefficients only the inside taps count: β(0) + β(1) = 5/6.
        assert!((line_value(&c, 0.0).0 - 5.0 / 6.0).abs() < 1e-15);
        assert!((line_value(&c, 4.0).0 - 5.0 / 6.0).abs() < 1e-15);
        // β³ at 1.5 from the end coefficient: 1/48; 2 or more away: 0.
        assert!((line_value(&c, -1.5).0 - 1.0 / 48.0).abs() < 1e-15);
        assert_eq!(line_value(&c, -2.0), (0.0, 0.0));
        assert_eq!(line_value(&c, 6.0), (0.0, 0.0));
        assert_eq!(line_value(&c, -1e300), (0.0, 0.0));
        assert_eq!(line_value(&c, f64::INFINITY), (0.0, 0.0));
        assert!(line_value(&c, f64::NAN).0.is_nan());
    }

    #[test]
    fn one_coefficient_is_beta3_itself() {
        for k in -10..=10 {
            let t = k as f64 / 4.0;
            let a = t.abs();
            let beta = if a < 1.0 {
                2.0 / 3.0 - a * a + a * a * a / 2.0
            } else if a < 2.0 {
                (2.0 - a).powi(3) / 6.0
            } else {
                0.0
            };
            assert!((line_value(&[1.0], t).0 - beta).abs() < 1e-15, "t {t}");
        }
    }
}
