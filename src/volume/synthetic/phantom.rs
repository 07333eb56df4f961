//! A CT-like head: the 3-D Shepp–Logan phantom of Kak & Slaney (Principles of
//! Computerized Tomographic Imaging, 1988, p. 102), ten ellipsoids with the higher-contrast
//! intensities of Yu, Ye & Wang (2004), each edge smoothed with the common profile φ.
//!
//! World x maps to u = −1 + 2x/(n − 1) per axis. Ellipsoid i (table [`PHANTOM_ELLIPSOIDS`])
//! has semi-axes a_i, centre c_i and angle θ_i about z; in its body frame
//! b = R(θ_i)ᵀ(u − c_i), q_i² = Σ_k (b_k / a_ik)², and its pseudo-distance (world units,
//! positive inside) is
//!
//! s_i = L_i · (1 − q_i²) / 2,  L_i = min_k a_ik · min_axes (n − 1)/2,
//!
//! which is 0 on the ellipsoid, smooth everywhere, and has slope ≤ 1 across the surface
//! (exactly 1 along the shortest semi-axis). The value is
//!
//! v(x) = Σ_i A_i · φ(s_i(x)),
//!
//! so far outside 0, in the skull shell ≈ 1, in the brain ≈ 0.2, in the ventricles ≈ 0,
//! in the small features 0.1–0.4. Default iso [`PHANTOM_ISO`] = 0.1: the object is the
//! whole head (skull and brain; the ventricles are cavities), whose boundary seen from
//! outside is the outer skull surface. (The skull shell alone is ≈ 0.02–0.05 thick, under
//! two edge widths at 64³, so iso 0.5 would leave holes.)
//!
//! Ray test: each ellipsoid matters only where s_i > −18w (beyond, φ < 2.3e-16), an
//! interval of the ray found in closed form; over the hull of those intervals the crossing
//! is bracketed with steps of ¼ of the smaller of w and the thinnest semi-axis, then
//! bisected to adjacent floats.

use crate::geometry::{at, length};

use super::profile::{edge, edge_slope, EDGE_CUTOFF, EDGE_WIDTH};
use super::ray::{clip_to_box, closing_hit, first_crossing, surface_hit};
use super::{AnalyticField, Hit};

/// One ellipsoid of the phantom, in the normalised cube [−1, 1]³.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhantomEllipsoid {
    pub semi_axes: [f64; 3],
    pub center: [f64; 3],
    /// Rotation about z of the first semi-axis from the x axis, degrees.
    pub angle_deg: f64,
    /// Added to the value inside the ellipsoid.
    pub intensity: f64,
}

const fn ellipsoid(
    semi_axes: [f64; 3],
    center: [f64; 3],
    angle_deg: f64,
    intensity: f64,
) -> PhantomEllipsoid {
    PhantomEllipsoid {
        semi_axes,
        center,
        angle_deg,
        intensity,
    }
}

/// Kak–Slaney geometry, Yu–Ye–Wang intensities.
pub const PHANTOM_ELLIPSOIDS: [PhantomEllipsoid; 10] = [
    ellipsoid([0.69, 0.92, 0.9], [0.0, 0.0, 0.0], 0.0, 1.0),
    ellipsoid([0.6624, 0.874, 0.88], [0.0, 0.0, 0.0], 0.0, -0.8),
    ellipsoid([0.41, 0.16, 0.21], [-0.22, 0.0, -0.25], 108.0, -0.2),
    ellipsoid([0.31, 0.11, 0.22], [0.22, 0.0, -0.25], 72.0, -0.2),
    ellipsoid([0.21, 0.25, 0.5], [0.0, 0.35, -0.25], 0.0, 0.2),
    ellipsoid([0.046, 0.046, 0.046], [0.0, 0.1, -0.25], 0.0, 0.2),
    ellipsoid([0.046, 0.023, 0.02], [-0.08, -0.65, -0.25], 0.0, 0.1),
    ellipsoid([0.046, 0.023, 0.02], [0.06, -0.65, -0.25], 90.0, 0.1),
    ellipsoid([0.056, 0.04, 0.1], [0.06, -0.105, 0.625], 90.0, 0.2),
    ellipsoid([0.056, 0.056, 0.1], [0.0, 0.1, 0.625], 0.0, -0.2),
];

/// The phantom's default iso-value (see the module documentation).
pub const PHANTOM_ISO: f64 = 0.1;

/// An ellipsoid with its world-dependent constants worked out.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Prepared {
    inv_axes2: [f64; 3],
    center: [f64; 3],
    cos: f64,
    sin: f64,
    intensity: f64,
    /// L_i: world length of the shortest semi-axis (for a cubic box).
    length: f64,
}

impl Prepared {
    /// Body-frame coordinates of u-space point (or direction, without the centre) v.
    #[inline]
    fn body(&self, v: [f64; 3]) -> [f64; 3] {
        [
            self.cos * v[0] + self.sin * v[1],
            -self.sin * v[0] + self.cos * v[1],
            v[2],
        ]
    }

    #[inline]
    fn q2(&self, b: [f64; 3]) -> f64 {
        b[0] * b[0] * self.inv_axes2[0]
            + b[1] * b[1] * self.inv_axes2[1]
            + b[2] * b[2] * self.inv_axes2[2]
    }

    /// q² beyond which φ(s) < 2.3e-16.
    fn q2_cutoff(&self) -> f64 {
        1.0 + 2.0 * EDGE_CUTOFF * EDGE_WIDTH / self.length
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Phantom {
    world_max: [f64; 3],
    scale: [f64; 3],
    parts: [Prepared; 10],
    /// The march step in world units.
    step: f64,
}

impl Phantom {
    pub fn new(world_max: [f64; 3]) -> Self {
        let half = world_max.iter().fold(f64::INFINITY, |m, &w| m.min(w)) / 2.0;
        let parts = PHANTOM_ELLIPSOIDS.map(|e| {
            let (sin, cos) = e.angle_deg.to_radians().sin_cos();
            let a_min = e.semi_axes.iter().fold(f64::INFINITY, |m, &a| m.min(a));
            Prepared {
                inv_axes2: e.semi_axes.map(|a| 1.0 / (a * a)),
                center: e.center,
                cos,
                sin,
                intensity: e.intensity,
                length: a_min * half,
            }
        });
        let thinnest = parts.iter().fold(f64::INFINITY, |m, p| m.min(p.length));
        Phantom {
            world_max,
            scale: world_max.map(|m| 2.0 / m),
            parts,
            step: EDGE_WIDTH.min(thinnest) / 4.0,
        }
    }

    fn unit_coords(&self, x: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|a| -1.0 + self.scale[a] * x[a])
    }

    /// The hull of the ray intervals where some ellipsoid is above its cut-off, or None.
    fn active_hull(&self, origin: [f64; 3], dir: [f64; 3]) -> Option<(f64, f64)> {
        let uo = self.unit_coords(origin);
        let ud = [0, 1, 2].map(|a| self.scale[a] * dir[a]);
        let mut hull: Option<(f64, f64)> = None;
        for p in &self.parts {
            let b0 = p.body([
                uo[0] - p.center[0],
                uo[1] - p.center[1],
                uo[2] - p.center[2],
            ]);
            let bd = p.body(ud);
            // q²(t) = A t² + B t + C.
            let w = p.inv_axes2;
            let qa = (0..3).map(|k| bd[k] * bd[k] * w[k]).sum::<f64>();
            let qb = (0..3).map(|k| 2.0 * b0[k] * bd[k] * w[k]).sum::<f64>();
            let qc = p.q2(b0) - p.q2_cutoff();
            let span = if qa == 0.0 {
                (qc <= 0.0).then_some((f64::NEG_INFINITY, f64::INFINITY))
            } else {
                let disc = qb * qb - 4.0 * qa * qc;
                (disc >= 0.0).then(|| {
                    let r = disc.sqrt();
                    ((-qb - r) / (2.0 * qa), (-qb + r) / (2.0 * qa))
                })
            };
            if let Some((lo, hi)) = span {
                hull = Some(hull.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
            }
        }
        hull
    }
}

impl AnalyticField for Phantom {
    fn value(&self, x: [f64; 3]) -> f64 {
        let u = self.unit_coords(x);
        let mut v = 0.0;
        for p in &self.parts {
            let b = p.body([u[0] - p.center[0], u[1] - p.center[1], u[2] - p.center[2]]);
            let s = p.length * (1.0 - p.q2(b)) * 0.5;
            if s > -EDGE_CUTOFF * EDGE_WIDTH {
                v += p.intensity * edge(s);
            }
        }
        v
    }

    fn gradient(&self, x: [f64; 3]) -> [f64; 3] {
        let u = self.unit_coords(x);
        let mut g = [0.0; 3];
        for p in &self.parts {
            let b = p.body([u[0] - p.center[0], u[1] - p.center[1], u[2] - p.center[2]]);
            let s = p.length * (1.0 - p.q2(b)) * 0.5;
            if s <= -EDGE_CUTOFF * EDGE_WIDTH {
                continue;
            }
            // ∇_b s = −L · b/a²; back to u by Rᵀ's transpose R, then to world by du/dx.
            let k = -p.intensity * edge_slope(s) * p.length;
            let gb = [
                b[0] * p.inv_axes2[0],
                b[1] * p.inv_axes2[1],
                b[2] * p.inv_axes2[2],
            ];
            let gu = [
                p.cos * gb[0] - p.sin * gb[1],
                p.sin * gb[0] + p.cos * gb[1],
                gb[2],
            ];
            for a in 0..3 {
                g[a] += k * gu[a] * self.scale[a];
            }
        }
        g
    }

    fn iso(&self) -> f64 {
        PHANTOM_ISO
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
        let len = length(dir);
        if len == 0.0 {
            return None;
        }
        // Outside the hull the value is 0 to f64 resolution: no crossing for iso > 0.
        let (lo, hi) = if iso > 0.0 {
            let (a, b) = self.active_hull(origin, dir)?;
            (seg.t0.max(a), seg.t1.min(b))
        } else {
            (seg.t0, seg.t1)
        };
        if lo > hi {
            return None;
        }
        let dt = self.step / len;
        let t = first_crossing(g, lo, hi, |_| dt)?;
        Some(surface_hit(self, origin, dir, t))
    }
}
