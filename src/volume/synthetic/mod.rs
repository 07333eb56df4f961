//! Synthetic volumes (CONTRACT.md, "Synthetic volumes"): analytic fields that are the
//! ground truth for tests and benchmarks, sampled directly onto any lattice.
//!
//! World coordinates are the index space of a cubic grid of `size` (spacing 1), the box
//! [0, n−1] per axis. The object is {x in the box : value(x) ≥ iso}: `value` itself is the
//! unbounded analytic field, and the box boundary closes the object (outside the box the
//! volume is empty), which `intersect` accounts for.
//!
//! Every field with an edge uses the same profile v = φ(s) of a signed (pseudo-)distance s
//! (see [`profile`]): φ(s) = ½ + ½·tanh(s / w), w = 1 world unit, so at iso ½ the sphere
//! and the torus are exactly their analytic solids.
//!
//! - `sphere` ([`Sphere`]): s = radius − |x − c|.
//! - `torus` ([`Torus`]): s = r − √((ρ − R)² + z²), ρ = √(x² + y²), relative to the centre,
//!   axis z.
//! - `marschner_lobb` ([`MarschnerLobb`]): the Marschner–Lobb signal on [−1, 1]³.
//! - `phantom` ([`Phantom`]): the 3-D Shepp–Logan head of Kak & Slaney, smoothed.

mod marschner_lobb;
mod phantom;
mod poly;
pub mod profile;
mod ray;
mod sampling;
mod spec;
mod sphere;
mod torus;

pub use marschner_lobb::MarschnerLobb;
pub use phantom::{Phantom, PHANTOM_ELLIPSOIDS, PHANTOM_ISO};
pub use sampling::{sample_on_cubic, sample_on_lattice};
pub use spec::{Shape, SyntheticSpec, MAX_SAMPLES};
pub use sphere::Sphere;
pub use torus::Torus;

/// Where a ray first meets the object: parameter t (in units of the ray's direction),
/// world point and outward unit normal there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub t: f64,
    pub point: [f64; 3],
    pub normal: [f64; 3],
}

/// An analytic scalar field over a world box, with its exact surface queries.
pub trait AnalyticField: Send + Sync + std::fmt::Debug {
    /// The field at world position x (defined everywhere, also outside the box).
    fn value(&self, x: [f64; 3]) -> f64;

    /// The analytic gradient of `value`, in world units (per unit of world length).
    fn gradient(&self, x: [f64; 3]) -> [f64; 3];

    /// The field's usual iso-value.
    fn iso(&self) -> f64;

    /// The box [0, world_max] the object lives in.
    fn world_max(&self) -> [f64; 3];

    /// Exact signed distance to the iso-surface at `iso()`, positive inside, where it is
    /// known in closed form (sphere, torus; ignoring the box); None otherwise.
    fn signed_distance(&self, _x: [f64; 3]) -> Option<f64> {
        None
    }

    /// Outward unit normal of the iso-surface through (or near) x: −∇v/|∇v| unless the
    /// field knows it exactly. None where the gradient vanishes.
    fn surface_normal(&self, x: [f64; 3]) -> Option<[f64; 3]> {
        crate::geometry::normalize(crate::geometry::scale(self.gradient(x), -1.0))
    }

    /// Whether x is in the object at `iso`: inside the box and value ≥ iso.
    fn is_inside_at(&self, iso: f64, x: [f64; 3]) -> bool {
        let m = self.world_max();
        (0..3).all(|a| 0.0 <= x[a] && x[a] <= m[a]) && self.value(x) >= iso
    }

    /// The first point of origin + t·dir, t in [t_min, t_max], that is in the object at
    /// `iso` (value ≥ iso and inside the box). Where that point is on the box boundary
    /// (the ray enters the box inside the object) the normal is the face's outward
    /// normal; where it is the ray's start (the ray starts inside the object) t = t_min and
    /// the normal is the surface normal there. `dir` need not be unit. None for a miss or
    /// non-finite input.
    fn intersect_at(
        &self,
        iso: f64,
        origin: [f64; 3],
        dir: [f64; 3],
        t_min: f64,
        t_max: f64,
    ) -> Option<Hit>;

    /// `intersect_at` the field's own `iso()`.
    fn intersect(&self, origin: [f64; 3], dir: [f64; 3], t_min: f64, t_max: f64) -> Option<Hit> {
        self.intersect_at(self.iso(), origin, dir, t_min, t_max)
    }
}
