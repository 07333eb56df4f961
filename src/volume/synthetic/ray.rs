//! Ray machinery shared by the fields: clipping to the world box (which closes the
//! object), building hits, and the bracketing march + bisection used where no closed form
//! exists.

use crate::geometry::{at, normalize, scale};

use super::{AnalyticField, Hit};

/// The part [t0, t1] of a ray inside the world box and inside [t_min, t_max], and the
/// outward normal of the box face through which the ray entered at t0 (None when the ray
/// was already inside the box at t_min).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub t0: f64,
    pub t1: f64,
    pub entry_face: Option<[f64; 3]>,
}

/// Clips origin + t·dir to the box [0, world_max] and to [t_min, t_max]. None when the
/// inputs are not finite (t_max may be +∞), t_min > t_max, or the ray misses the box.
pub fn clip_to_box(
    origin: [f64; 3],
    dir: [f64; 3],
    world_max: [f64; 3],
    t_min: f64,
    t_max: f64,
) -> Option<Segment> {
    let finite = origin.iter().chain(dir.iter()).all(|c| c.is_finite());
    if !finite || !t_min.is_finite() || t_max.is_nan() || t_min > t_max {
        return None;
    }
    let (mut t0, mut t1) = (t_min, t_max);
    let mut entry_face = None;
    for a in 0..3 {
        let inv = 1.0 / dir[a];
        if !inv.is_finite() {
            // Parallel to this slab (zero or subnormal component).
            if origin[a] < 0.0 || origin[a] > world_max[a] {
                return None;
            }
            continue;
        }
        let (ta, tb) = (-origin[a] * inv, (world_max[a] - origin[a]) * inv);
        let (enter, leave) = if ta <= tb { (ta, tb) } else { (tb, ta) };
        // The ray enters through this slab's face if that happens at or after t_min and
        // after every other slab's entry: ties go to the last axis, any is a valid face.
        if enter >= t0 {
            t0 = enter;
            let mut n = [0.0; 3];
            n[a] = if dir[a] > 0.0 { -1.0 } else { 1.0 };
            entry_face = Some(n);
        }
        t1 = t1.min(leave);
    }
    (t0 <= t1).then_some(Segment { t0, t1, entry_face })
}

/// The hit at t of a ray whose point there is in the object because it lies on the box
/// boundary or at the ray's start: the face normal when the ray entered through a face at
/// t0, else the field's surface normal, else (no gradient there) facing the ray.
pub fn closing_hit<F: AnalyticField + ?Sized>(
    field: &F,
    origin: [f64; 3],
    dir: [f64; 3],
    seg: &Segment,
) -> Hit {
    let point = at(origin, dir, seg.t0);
    let normal = seg
        .entry_face
        .or_else(|| field.surface_normal(point))
        .or_else(|| normalize(scale(dir, -1.0)))
        .unwrap_or([0.0, 0.0, 1.0]);
    Hit {
        t: seg.t0,
        point,
        normal,
    }
}

/// A hit on the iso-surface at t: the field's surface normal, facing the ray if the
/// gradient vanishes there.
pub fn surface_hit<F: AnalyticField + ?Sized>(
    field: &F,
    origin: [f64; 3],
    dir: [f64; 3],
    t: f64,
) -> Hit {
    let point = at(origin, dir, t);
    let normal = field
        .surface_normal(point)
        .or_else(|| normalize(scale(dir, -1.0)))
        .unwrap_or([0.0, 0.0, 1.0]);
    Hit { t, point, normal }
}

/// Upper bound on the number of march steps per ray, so that no input (however large a
/// box or small a step) can make `intersect` run away.
const MAX_STEPS: usize = 50_000_000;

/// The first t in [lo, hi] where g(t) ≥ 0: lo itself if g(lo) ≥ 0, else march with steps `step(g)`
/// (which must be > 0; the caller makes it small enough that no crossing is skipped),
/// then bisect the bracketing step down to adjacent floating-point numbers. Returns the
/// inside end of the final bracket.
pub fn first_crossing(
    g: impl Fn(f64) -> f64,
    lo: f64,
    hi: f64,
    step: impl Fn(f64) -> f64,
) -> Option<f64> {
    let (mut a, mut ga) = (lo, g(lo));
    if ga >= 0.0 {
        return Some(lo);
    }
    for _ in 0..MAX_STEPS {
        if a >= hi {
            return None;
        }
        let b = (a + step(ga)).min(hi);
        let b = if b > a { b } else { hi };
        let gb = g(b);
        if gb >= 0.0 {
            return Some(bisect(&g, a, b));
        }
        (a, ga) = (b, gb);
    }
    None
}

/// The first t in [lo, hi] where g(t) ≥ 0 for a g with |g''| ≤ `curvature`, given
/// `slope_of` returning (g, g') at t. Jumps by `safe_step(g)` where that is ≥ `probe`
/// (a length over which g provably stays < 0); otherwise probes steps of `probe` and
/// proves each crossing-free from the two tangent parabolas at its ends, halving a step
/// where the proof fails. No crossing is skipped, however thin (up to rounding).
pub fn first_crossing_curved(
    slope_of: impl Fn(f64) -> (f64, f64),
    lo: f64,
    hi: f64,
    probe: f64,
    curvature: f64,
    safe_step: impl Fn(f64) -> f64,
) -> Option<f64> {
    let g = |t: f64| slope_of(t).0;
    let (mut a, (mut ga, mut sa)) = (lo, slope_of(lo));
    if ga >= 0.0 {
        return Some(lo);
    }
    for _ in 0..MAX_STEPS {
        if a >= hi {
            return None;
        }
        let safe = safe_step(ga);
        let jump = safe >= probe;
        let b = (a + if jump { safe } else { probe }).min(hi);
        let b = if b > a { b } else { hi };
        let (gb, sb) = slope_of(b);
        if gb >= 0.0 {
            return Some(bisect(&g, a, b));
        }
        if !jump {
            let ends = [(a, ga, sa), (b, gb, sb)];
            if let Some(t) = hidden_crossing(&slope_of, ends, curvature, 0) {
                return Some(t);
            }
        }
        (a, ga, sa) = (b, gb, sb);
    }
    None
}

/// A crossing inside [a, b] where g(a), g(b) < 0, if the tangent parabolas
/// g(a) + g'(a)(t − a) + M(t − a)²/2 and the same from b (upper bounds of g) do not
/// prove there is none: then halve and look again (to 60 levels).
fn hidden_crossing(
    slope_of: &impl Fn(f64) -> (f64, f64),
    ends: [(f64, f64, f64); 2],
    m: f64,
    depth: u32,
) -> Option<f64> {
    let [(a, ga, sa), (b, gb, sb)] = ends;
    let h = b - a;
    // The two parabolas differ by a linear function of τ = t − a; the bound's maximum
    // on [a, b] is at an end (< 0) or where they cross.
    let offset = ga - gb + sb * h - 0.5 * m * h * h;
    let rate = sa - sb + m * h;
    let tau = -offset / rate;
    let bound = if rate != 0.0 && tau > 0.0 && tau < h {
        ga + sa * tau + 0.5 * m * tau * tau
    } else {
        ga.max(gb)
    };
    let mid = 0.5 * (a + b);
    if bound < 0.0 || depth >= 60 || mid <= a || mid >= b {
        return None;
    }
    let (gm, sm) = slope_of(mid);
    if gm >= 0.0 {
        return Some(bisect(&|t| slope_of(t).0, a, mid));
    }
    hidden_crossing(slope_of, [(a, ga, sa), (mid, gm, sm)], m, depth + 1)
        .or_else(|| hidden_crossing(slope_of, [(mid, gm, sm), (b, gb, sb)], m, depth + 1))
}

/// Bisection of [a, b] with g(a) < 0 ≤ g(b), to adjacent floats; returns the inside end.
pub fn bisect(g: &impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        if g(m) >= 0.0 {
            b = m;
        } else {
            a = m;
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_reports_entry_face() {
        let s = clip_to_box(
            [-5.0, 2.0, 2.0],
            [2.0, 0.0, 0.0],
            [4.0; 3],
            0.0,
            f64::INFINITY,
        )
        .unwrap();
        assert_eq!((s.t0, s.t1), (2.5, 4.5));
        assert_eq!(s.entry_face, Some([-1.0, 0.0, 0.0]));
        let inside = clip_to_box([1.0; 3], [0.0, 0.0, -1.0], [4.0; 3], 0.0, 10.0).unwrap();
        assert_eq!((inside.t0, inside.t1, inside.entry_face), (0.0, 1.0, None));
        assert!(clip_to_box([5.0, 1.0, 1.0], [0.0, 1.0, 0.0], [4.0; 3], 0.0, 9.0).is_none());
        assert!(clip_to_box([f64::NAN, 1.0, 1.0], [0.0, 1.0, 0.0], [4.0; 3], 0.0, 9.0).is_none());
    }

    #[test]
    fn curved_march_finds_a_crossing_thinner_than_its_step() {
        // g = −(t − 0.5)² + 1e-6: above 0 only on a chord of 0.002, probes every 0.1.
        let f = |t: f64| (1e-6 - (t - 0.5) * (t - 0.5), -2.0 * (t - 0.5));
        let t = first_crossing_curved(f, 0.05, 1.0, 0.1, 2.0, |_| 0.0).unwrap();
        assert!((t - 0.499).abs() < 1e-12, "{t}");
        let miss = |t: f64| (-1e-6 - (t - 0.5) * (t - 0.5), -2.0 * (t - 0.5));
        assert!(first_crossing_curved(miss, 0.05, 1.0, 0.1, 2.0, |_| 0.0).is_none());
    }

    #[test]
    fn crossing_found_to_float_precision() {
        let t = first_crossing(|t| t - 0.3, 0.0, 1.0, |_| 0.01).unwrap();
        assert!((t - 0.3).abs() < 1e-15 && t >= 0.3);
        assert!(first_crossing(|t| t - 2.0, 0.0, 1.0, |_| 0.1).is_none());
    }
}
