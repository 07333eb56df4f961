//! The edge profile shared by every synthetic field: a value v = φ(s) of a signed
//! (pseudo-)distance s, positive inside, with
//!
//! φ(s) = ½ + ½·tanh(s / w),  w = `EDGE_WIDTH` = 1 world unit.
//!
//! φ(0) = ½ exactly, so at iso ½ the object is exactly {s ≥ 0}. The edge rises from 0.12
//! to 0.88 over 2w: steep like a CT edge, yet smooth enough (analytic, no kinks) that a
//! cubic B-spline of its samples at spacing ≈ 1 reproduces it closely.

/// Width w of the tanh edge, in world units.
pub const EDGE_WIDTH: f64 = 1.0;

/// Beyond this many edge widths inside or outside, φ is 0 or 1 to within 2.3e-16
/// (φ(−18w) = 1/(1 + e^36)): contributions there are below f64 resolution of values ~1.
pub const EDGE_CUTOFF: f64 = 18.0;

/// φ(s).
#[inline]
pub fn edge(s: f64) -> f64 {
    0.5 + 0.5 * (s / EDGE_WIDTH).tanh()
}

/// φ'(s) = (1 − tanh²(s/w)) / (2w).
#[inline]
pub fn edge_slope(s: f64) -> f64 {
    let t = (s / EDGE_WIDTH).tanh();
    0.5 * (1.0 - t * t) / EDGE_WIDTH
}

/// The distance s at which φ(s) = iso: w·atanh(2·iso − 1). −∞ for iso ≤ 0 (everything is
/// inside), +∞ for iso ≥ 1 (nothing is), NaN for a NaN iso.
pub fn edge_offset(iso: f64) -> f64 {
    if iso <= 0.0 {
        f64::NEG_INFINITY
    } else if iso >= 1.0 {
        f64::INFINITY
    } else {
        EDGE_WIDTH * (2.0 * iso - 1.0).atanh()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_at_zero_and_monotone() {
        assert_eq!(edge(0.0), 0.5);
        let mut prev = edge(-30.0);
        for i in -299..=300 {
            let v = edge(i as f64 * 0.1);
            assert!(v >= prev);
            prev = v;
        }
        assert!(edge(-EDGE_CUTOFF * EDGE_WIDTH) < 2.4e-16);
    }

    #[test]
    fn slope_matches_difference_quotient() {
        for &s in &[-2.5, -0.3, 0.0, 0.7, 3.0] {
            let h = 1e-6;
            let fd = (edge(s + h) - edge(s - h)) / (2.0 * h);
            assert!((fd - edge_slope(s)).abs() < 1e-9, "s = {s}");
        }
    }

    #[test]
    fn offset_inverts_edge() {
        for &iso in &[0.05, 0.3, 0.5, 0.9] {
            assert!((edge(edge_offset(iso)) - iso).abs() < 1e-14);
        }
        assert_eq!(edge_offset(0.0), f64::NEG_INFINITY);
        assert_eq!(edge_offset(1.5), f64::INFINITY);
    }
}
