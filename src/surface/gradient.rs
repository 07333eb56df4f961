//! The `gradient` estimator: the distance from x to the iso-surface along the gradient
//! line. It starts from (v − iso)/|∇v| and refines by Newton steps along that line,
//! safeguarded by bisection: real edges saturate (a CT edge, the synthetic tanh edges), so
//! the first-order estimate can overshoot badly a cell away from the surface, where the
//! gradient is already small.

use crate::geometry::{dot, length, scale, sub};
use crate::volume::ScalarField;

use super::estimator::Estimate;

/// Below this gradient magnitude (per world unit) the field is flat: no estimate.
const FLAT: f64 = 1e-12;
/// Newton/bisection iterations at most; each costs one field evaluation.
const MAX_ITER: usize = 12;

/// The estimate at world position x, searching at most `reach` (world units) either way;
/// None where the field is flat or the surface is not within reach along the gradient.
pub fn estimate(field: &dyn ScalarField, x: [f64; 3], iso: f64, reach: f64) -> Option<Estimate> {
    let (v0, g0) = field.value_gradient(x);
    let m0 = length(g0);
    if m0.is_nan() || m0 <= FLAT || !v0.is_finite() {
        return None;
    }
    // n points up the gradient, into the object; f(s) = v(x − s·n) − iso falls with s.
    let n = g0.map(|c| c / m0);
    let f0 = v0 - iso;
    if f0 == 0.0 {
        return Some(Estimate {
            distance: 0.0,
            normal: n.map(|c| -c),
        });
    }
    // f falls with s, so the root lies on f0's side of 0, within `far`. The bracket
    // [lo, hi] starts as [0, far] without evaluating f(far): Newton usually lands inside
    // and finds the sign change itself, and f(far) is read only when a step would leave
    // the bracket (then it also tells whether the surface is within reach at all).
    let far = reach.copysign(f0);
    let (mut lo, mut f_lo, mut hi): (f64, f64, f64) = (0.0, f0, far);
    let mut far_checked = false;
    let mut s = (f0 / m0).clamp(lo.min(hi), lo.max(hi));
    // The coefficient resolves a/127; a thousandth of the reach is far below that.
    let tolerance = 1e-4 * reach;
    let mut g = g0;
    for _ in 0..MAX_ITER {
        let (f, d, gs) = value_at(field, x, n, s, iso);
        g = gs;
        if f == 0.0 {
            far_checked = true;
            break;
        }
        if f.signum() == f_lo.signum() {
            lo = s;
            f_lo = f;
        } else {
            hi = s;
            far_checked = true;
        }
        let newton = s - f / d;
        let inside = d < 0.0 && (newton - lo) * (newton - hi) < 0.0;
        if !inside && !far_checked {
            let (f_far, _, _) = value_at(field, x, n, far, iso);
            if f_far.signum() == f0.signum() {
                return None;
            }
            far_checked = true;
        }
        let next = if inside { newton } else { 0.5 * (lo + hi) };
        let step = next - s;
        s = next;
        // Newton converges quadratically: a step this small leaves an error far below
        // the tolerance, so the point it predicts needs no further evaluation.
        // |f| ≤ tolerance·|f'| there: that is the root, whether or not a sign change was
        // seen (from one side Newton need not cross it).
        if inside && step.abs() < tolerance {
            far_checked = true;
            break;
        }
    }
    if !far_checked {
        // Iterations ran out without a root or a sign change: only a bracket says there is
        // one.
        let (f_far, _, _) = value_at(field, x, n, far, iso);
        if f_far.signum() == f0.signum() {
            return None;
        }
    }
    // The gradient of the last evaluation, within a step of the root.
    let m = length(g);
    let normal = if m > FLAT {
        g.map(|c| -c / m)
    } else {
        n.map(|c| -c)
    };
    Some(Estimate {
        distance: s,
        normal,
    })
}

/// f(s), f'(s) = −∇v·n and ∇v at x − s·n.
fn value_at(
    field: &dyn ScalarField,
    x: [f64; 3],
    n: [f64; 3],
    s: f64,
    iso: f64,
) -> (f64, f64, [f64; 3]) {
    let (v, g) = field.value_gradient(sub(x, scale(n, s)));
    (v - iso, -dot(g, n), g)
}
