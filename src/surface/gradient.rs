//! The `gradient` estimator: the distance from x to the iso-surface along the gradient,
//! (v − iso)/|∇v|, refined by one Newton step along that line.

use crate::volume::ScalarField;

use super::estimator::Estimate;

/// Below this gradient magnitude (per world unit) the field is flat: no estimate.
const FLAT: f64 = 1e-12;

fn norm(g: [f64; 3]) -> f64 {
    (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt()
}

/// The estimate at world position x, or None where the field is flat.
pub fn estimate(field: &dyn ScalarField, x: [f64; 3], iso: f64) -> Option<Estimate> {
    let (v0, g0) = field.value_gradient(x);
    let m0 = norm(g0);
    if !(m0 > FLAT) || !v0.is_finite() {
        return None;
    }
    // n points up the gradient, into the object.
    let n = g0.map(|c| c / m0);
    let s0 = (v0 - iso) / m0;
    // Newton on f(s) = v(x − s·n) − iso, f'(s) = −∇v·n.
    let x1 = [x[0] - s0 * n[0], x[1] - s0 * n[1], x[2] - s0 * n[2]];
    let (v1, g1) = field.value_gradient(x1);
    let slope = g1[0] * n[0] + g1[1] * n[1] + g1[2] * n[2];
    let s1 = if slope > FLAT && v1.is_finite() {
        s0 + (v1 - iso) / slope
    } else {
        s0
    };
    let m1 = norm(g1);
    let normal = if m1 > FLAT {
        g1.map(|c| -c / m1)
    } else {
        n.map(|c| -c)
    };
    Some(Estimate {
        distance: s1,
        normal,
    })
}
