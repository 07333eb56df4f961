//! The torus about the z axis through `center`: v = φ(r − d), d = √((ρ − R)² + z²),
//! ρ = √(x² + y²) (relative to the centre). At iso ½ the object is exactly
//! (ρ − R)² + z² ≤ r²; at any iso it is the torus of tube radius r − φ⁻¹(iso).
//!
//! Ray test: along a ray, ((|p|² + R² − r²)² − 4R²ρ²) is a quartic in t whose roots
//! include every crossing of the tube surface. The ray is split where that quartic is
//! monotone (at most one root, hence at most one surface crossing, per piece) and the
//! first piece whose end is inside is bisected on the exact distance d − r to adjacent
//! floats. No closed-form quartic formula, so no catastrophic cancellation.

use crate::geometry::{at, dot, length, normalize, scale, sub};

use super::poly::quartic_monotone_breaks;
use super::profile::{edge, edge_offset, edge_slope};
use super::ray::{bisect, clip_to_box, closing_hit, surface_hit};
use super::{AnalyticField, Hit};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Torus {
    pub major_radius: f64,
    pub minor_radius: f64,
    pub center: [f64; 3],
    pub world_max: [f64; 3],
}

impl Torus {
    /// Distance d to the core circle and its gradient ∇d (a unit vector except on the
    /// axis ρ = 0, where every core point is equally near, d = √(R² + z²), and the
    /// symmetric limit of ∇d is (0, 0, z/d)). ∇d is 0 at a core point itself.
    fn core_distance(&self, x: [f64; 3]) -> (f64, [f64; 3]) {
        let p = sub(x, self.center);
        let rho = (p[0] * p[0] + p[1] * p[1]).sqrt();
        if rho == 0.0 {
            let d = self.major_radius.hypot(p[2]);
            return (d, [0.0, 0.0, p[2] / d]);
        }
        let k = 1.0 - self.major_radius / rho;
        let v = [p[0] * k, p[1] * k, p[2]];
        let d = length(v);
        let grad = if d > 0.0 { scale(v, 1.0 / d) } else { [0.0; 3] };
        (d, grad)
    }

    /// The quartic (|p|² + R² − r²)² − 4R²(p_x² + p_y²) along p = o + τ·u, |u| = 1, o
    /// relative to the centre; coefficients lowest degree first.
    fn ray_quartic(&self, o: [f64; 3], u: [f64; 3], tube: f64) -> [f64; 5] {
        let r2 = self.major_radius * self.major_radius;
        let b = 2.0 * dot(o, u);
        let c = dot(o, o) + r2 - tube * tube;
        let qa = u[0] * u[0] + u[1] * u[1];
        let qb = 2.0 * (o[0] * u[0] + o[1] * u[1]);
        let qc = o[0] * o[0] + o[1] * o[1];
        let k = 4.0 * r2;
        [
            c * c - k * qc,
            2.0 * b * c - k * qb,
            b * b + 2.0 * c - k * qa,
            2.0 * b,
            1.0,
        ]
    }
}

impl AnalyticField for Torus {
    fn value(&self, x: [f64; 3]) -> f64 {
        edge(self.minor_radius - self.core_distance(x).0)
    }

    fn gradient(&self, x: [f64; 3]) -> [f64; 3] {
        let (d, grad) = self.core_distance(x);
        scale(grad, -edge_slope(self.minor_radius - d))
    }

    fn iso(&self) -> f64 {
        0.5
    }

    fn world_max(&self) -> [f64; 3] {
        self.world_max
    }

    fn signed_distance(&self, x: [f64; 3]) -> Option<f64> {
        Some(self.minor_radius - self.core_distance(x).0)
    }

    fn surface_normal(&self, x: [f64; 3]) -> Option<[f64; 3]> {
        normalize(self.core_distance(x).1)
    }

    fn intersect_at(
        &self,
        iso: f64,
        origin: [f64; 3],
        dir: [f64; 3],
        t_min: f64,
        t_max: f64,
    ) -> Option<Hit> {
        let seg = clip_to_box(origin, dir, self.world_max, t_min, t_max)?;
        let tube = self.minor_radius - edge_offset(iso);
        if tube.is_nan() || tube <= 0.0 {
            return None;
        }
        // ≥ 0 exactly where value ≥ iso.
        let depth = |t: f64| tube - self.core_distance(at(origin, dir, t)).0;
        if depth(seg.t0) >= 0.0 {
            return Some(closing_hit(self, origin, dir, &seg));
        }
        let len = length(dir);
        if len == 0.0 || seg.t1 <= seg.t0 {
            return None;
        }
        // The quartic in arc length τ from the box entry, where |p| is at most the box
        // diagonal away from the centre: well scaled whatever the ray's origin.
        let u = scale(dir, 1.0 / len);
        let o = sub(at(origin, dir, seg.t0), self.center);
        let quartic = self.ray_quartic(o, u, tube);
        let breaks = quartic_monotone_breaks(&quartic, 0.0, (seg.t1 - seg.t0) * len);
        let mut a = seg.t0;
        for tau in &breaks[1..] {
            let b = (seg.t0 + tau / len).min(seg.t1);
            if b > a && depth(b) >= 0.0 {
                return Some(surface_hit(self, origin, dir, bisect(&depth, a, b)));
            }
            a = a.max(b);
        }
        None
    }
}
