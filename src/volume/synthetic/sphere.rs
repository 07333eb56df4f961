//! The sphere: v = φ(radius − |x − c|). At iso ½ the object is exactly the ball
//! |x − c| ≤ radius; at any iso it is the ball of radius radius − φ⁻¹(iso), so the ray
//! intersection is closed form at every iso.

use crate::geometry::{dot, length, normalize, scale, sub};

use super::profile::{edge, edge_offset, edge_slope};
use super::ray::{clip_to_box, closing_hit, surface_hit};
use super::{AnalyticField, Hit};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    pub radius: f64,
    pub center: [f64; 3],
    pub world_max: [f64; 3],
}

impl AnalyticField for Sphere {
    fn value(&self, x: [f64; 3]) -> f64 {
        edge(self.radius - length(sub(x, self.center)))
    }

    fn gradient(&self, x: [f64; 3]) -> [f64; 3] {
        let d = sub(x, self.center);
        let r = length(d);
        if r == 0.0 {
            return [0.0; 3];
        }
        scale(d, -edge_slope(self.radius - r) / r)
    }

    fn iso(&self) -> f64 {
        0.5
    }

    fn world_max(&self) -> [f64; 3] {
        self.world_max
    }

    fn signed_distance(&self, x: [f64; 3]) -> Option<f64> {
        Some(self.radius - length(sub(x, self.center)))
    }

    fn surface_normal(&self, x: [f64; 3]) -> Option<[f64; 3]> {
        normalize(sub(x, self.center))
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
        let radius = self.radius - edge_offset(iso);
        if radius.is_nan() || radius < 0.0 {
            return None;
        }
        let len = length(dir);
        if len == 0.0 {
            // A ray that does not move: it hits where it stands, or nowhere.
            let inside = length(sub(origin, self.center)) <= radius;
            return inside.then(|| closing_hit(self, origin, dir, &seg));
        }
        // In the unit direction u and arc length τ = t·|dir|: τ² + 2bτ + (|o|² − R²) = 0.
        // The discriminant R² − |o − (o·u)u|² avoids cancellation for far origins.
        let u = scale(dir, 1.0 / len);
        let o = sub(origin, self.center);
        let b = dot(o, u);
        let disc = radius * radius - dot(sub(o, scale(u, b)), sub(o, scale(u, b)));
        if disc < 0.0 {
            return None;
        }
        let half = disc.sqrt();
        let (enter, leave) = ((-b - half) / len, (-b + half) / len);
        if enter.max(seg.t0) > leave.min(seg.t1) {
            return None;
        }
        if enter > seg.t0 {
            Some(surface_hit(self, origin, dir, enter))
        } else {
            // The ball already holds the ray where it enters the box (or starts).
            Some(closing_hit(self, origin, dir, &seg))
        }
    }
}
