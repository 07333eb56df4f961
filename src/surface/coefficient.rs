//! The int8 coefficient (paper, definition 3: −128..127). Scale: 127 ↔ one cube side a, so
//! a coefficient resolves a/127 and a distance within ±a is kept with a quantisation error
//! of at most a/254 ≈ 0.0039 a; beyond that it saturates. Band cells lie within one
//! neighbour distance of the boundary (at most a for BCC, 0.71 a for FCC, a for CC), so
//! saturation only happens where the estimate itself is poor.

/// Coefficient units per cube side.
pub const COEFF_PER_CUBE_SIDE: f64 = 127.0;

/// A distance in cube sides (positive inside) → its coefficient.
pub fn quantize(distance: f64) -> i8 {
    if distance.is_nan() {
        return 0;
    }
    (distance * COEFF_PER_CUBE_SIDE)
        .round()
        .clamp(i8::MIN as f64, i8::MAX as f64) as i8
}

/// A coefficient → distance in cube sides.
pub fn dequantize(q: i8) -> f64 {
    q as f64 / COEFF_PER_CUBE_SIDE
}

/// Whether a coefficient is at either end of the range (its distance is only a bound).
pub const fn is_saturated(q: i8) -> bool {
    q == i8::MIN || q == i8::MAX
}
