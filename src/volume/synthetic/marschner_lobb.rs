//! The Marschner–Lobb test signal (LATTICE_NOTES.md): on u ∈ [−1, 1]³,
//!
//! ρ(u) = [1 − sin(π u_z / 2) + α(1 + cos(2π f_M cos(π r / 2)))] / (2(1 + α)),
//! r = √(u_x² + u_y²),
//!
//! with world x mapped to u = −1 + 2x/(n − 1) per axis; usual iso ½.
//!
//! Ray test: a march probing every 1/16 of the shortest ripple wavelength (jumping
//! further where the Lipschitz bound of ρ proves no crossing), each probe step proved
//! crossing-free by the bound on ρ's second derivative or halved until the crossing shows;
//! then bisection to adjacent floats. Grazing hits of a ripple crest are not skipped.

use std::f64::consts::{FRAC_PI_2, PI};

use crate::geometry::{at, dot, length};

use super::ray::{clip_to_box, closing_hit, first_crossing_curved, surface_hit};
use super::{AnalyticField, Hit};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarschnerLobb {
    pub alpha: f64,
    pub fm: f64,
    pub world_max: [f64; 3],
}

impl MarschnerLobb {
    /// du/dx per axis: 2/(n − 1).
    fn scale(&self) -> [f64; 3] {
        self.world_max.map(|m| 2.0 / m)
    }

    fn unit_coords(&self, x: [f64; 3]) -> [f64; 3] {
        let k = self.scale();
        [0, 1, 2].map(|a| -1.0 + k[a] * x[a])
    }

    /// Bound on |∇_u ρ|: |∂ρ/∂u_z| ≤ (π/2)/(2(1+α)), |∂ρ/∂r| ≤ απ² f_M/(2(1+α)).
    fn lipschitz_unit(&self) -> f64 {
        FRAC_PI_2.hypot(self.alpha * PI * PI * self.fm) / (2.0 * (1.0 + self.alpha))
    }

    /// Bound on the second directional derivative of ρ in u-space (unit direction e):
    /// with Φ = 2π f_M cos(πr/2), |Φ'| ≤ π² f_M and |Φ''| ≤ π³ f_M/2, so
    /// |d²cos Φ/dr²| ≤ π⁴f_M² + π³f_M/2 and the radial term |(cos Φ)'/r| ≤ π³f_M/2; the z
    /// term adds π²/4.
    fn curvature_unit(&self) -> f64 {
        let (a, f) = (self.alpha, self.fm);
        (a * (PI.powi(4) * f * f + PI.powi(3) * f) + PI * PI / 4.0) / (2.0 * (1.0 + a))
    }

    /// The march step in u-space: 1/16 of the shortest ripple wavelength 2/(π f_M) (the
    /// phase 2π f_M cos(πr/2) changes by at most π² f_M per unit r) or of the z term's
    /// period, whichever is shorter.
    fn unit_step(&self) -> f64 {
        let ripple = if self.fm > 0.0 {
            2.0 / (PI * self.fm)
        } else {
            4.0
        };
        ripple.min(4.0) / 16.0
    }
}

impl AnalyticField for MarschnerLobb {
    fn value(&self, x: [f64; 3]) -> f64 {
        let u = self.unit_coords(x);
        let r = u[0].hypot(u[1]);
        let ripple = (2.0 * PI * self.fm * (FRAC_PI_2 * r).cos()).cos();
        (1.0 - (FRAC_PI_2 * u[2]).sin() + self.alpha * (1.0 + ripple)) / (2.0 * (1.0 + self.alpha))
    }

    fn gradient(&self, x: [f64; 3]) -> [f64; 3] {
        let u = self.unit_coords(x);
        let k = self.scale();
        let r = u[0].hypot(u[1]);
        let norm_c = 1.0 / (2.0 * (1.0 + self.alpha));
        let phase = 2.0 * PI * self.fm * (FRAC_PI_2 * r).cos();
        // ∂ρ/∂r / r, with sin(πr/2)/r → π/2 at the axis.
        let sin_over_r = if r > 1e-12 {
            (FRAC_PI_2 * r).sin() / r
        } else {
            FRAC_PI_2
        };
        let radial =
            norm_c * self.alpha * phase.sin() * 2.0 * PI * self.fm * FRAC_PI_2 * sin_over_r;
        let dz = -norm_c * FRAC_PI_2 * (FRAC_PI_2 * u[2]).cos();
        [radial * u[0] * k[0], radial * u[1] * k[1], dz * k[2]]
    }

    fn iso(&self) -> f64 {
        0.5
    }

    fn world_max(&self) -> [f64; 3] {
        self.world_max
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
        let g = |t: f64| self.value(at(origin, dir, t)) - iso;
        if g(seg.t0) >= 0.0 {
            return Some(closing_hit(self, origin, dir, &seg));
        }
        // Speed of the ray in u-space per unit t.
        let k = self.scale();
        let speed = length([dir[0] * k[0], dir[1] * k[1], dir[2] * k[2]]);
        if speed == 0.0 {
            return None;
        }
        let probe = self.unit_step() / speed;
        let lipschitz = self.lipschitz_unit() * speed;
        let curvature = self.curvature_unit() * speed * speed;
        let slope_of = |t: f64| {
            let x = at(origin, dir, t);
            (self.value(x) - iso, dot(self.gradient(x), dir))
        };
        let safe = |gv: f64| -gv / lipschitz;
        let t = first_crossing_curved(slope_of, seg.t0, seg.t1, probe, curvature, safe)?;
        Some(surface_hit(self, origin, dir, t))
    }
}
