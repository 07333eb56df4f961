//! The continuous reconstruction of the samples, which a surface's hits are refined on: the
//! band's int8 coefficients and local models find where a ray meets the surface to within
//! a fraction of a cell, and the reconstruction's own iso crossing and gradient there keep
//! the detail that models fitted over two cube sides smooth away.

use std::sync::Arc;

use crate::geometry::{at, dot, length, scale};
use crate::volume::ScalarField;

/// Newton steps at most per refinement; each costs one evaluation of the field.
const MAX_STEPS: usize = 8;
/// A refinement has converged when a step moves the point less than this many cube sides.
const CONVERGED: f64 = 1e-5;
/// Below this gradient magnitude (per world unit) the field is flat: no normal from it.
const FLAT: f64 = 1e-12;

/// The field the surface was estimated from, the iso-value of the object and the world box
/// outside which the volume is empty.
#[derive(Clone)]
pub struct Reconstruction {
    field: Arc<dyn ScalarField>,
    iso: f64,
    world_max: [f64; 3],
    /// How far (world units) a refined crossing may lie from the band's estimate: one cube
    /// side, so a refinement never jumps to another sheet of the surface.
    reach: f64,
}

impl std::fmt::Debug for Reconstruction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Reconstruction")
            .field("iso", &self.iso)
            .field("reach", &self.reach)
            .finish_non_exhaustive()
    }
}

/// A crossing of the reconstruction along a ray: its parameter and the outward normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    pub t: f64,
    pub normal: [f64; 3],
}

impl Reconstruction {
    pub fn new(field: Arc<dyn ScalarField>, iso: f64, world_max: [f64; 3], cube_side: f64) -> Self {
        Reconstruction {
            field,
            iso,
            world_max,
            reach: cube_side,
        }
    }

    /// Bytes of the field's coefficients.
    pub fn bytes(&self) -> usize {
        self.field.bytes()
    }

    fn inside_box(&self, x: [f64; 3]) -> bool {
        (0..3).all(|a| (0.0..=self.world_max[a]).contains(&x[a]))
    }

    /// The outward unit normal of the reconstruction at world x (down its gradient: the
    /// object is where the value is at least iso), None where it is flat or outside the box.
    pub fn normal_at(&self, x: [f64; 3]) -> Option<[f64; 3]> {
        if !self.inside_box(x) {
            return None;
        }
        let (_, g) = self.field.value_gradient(x);
        outward(g)
    }

    /// The iso crossing of origin + t·dir (dir unit) where the ray enters the object, found
    /// by Newton steps from `t0` (the band's estimate) and kept within `reach` of it and
    /// inside the box; None when the steps leave that interval or do not converge.
    pub fn crossing_near(&self, origin: [f64; 3], dir: [f64; 3], t0: f64) -> Option<Crossing> {
        let (lo, hi) = (t0 - self.reach, t0 + self.reach);
        let mut t = t0;
        for _ in 0..MAX_STEPS {
            let x = at(origin, dir, t);
            let (v, g) = self.field.value_gradient(x);
            let slope = dot(g, dir);
            // Entering the object, the value rises along the ray.
            if slope.is_nan() || slope <= FLAT || !v.is_finite() {
                return None;
            }
            let step = (v - self.iso) / slope;
            t -= step;
            if !(lo..=hi).contains(&t) {
                return None;
            }
            // Converged: the last step moved the point by under 1e-5 cube sides, so the
            // gradient just evaluated is the crossing's, with no evaluation more.
            if step.abs() <= CONVERGED * self.reach {
                if !self.inside_box(at(origin, dir, t)) {
                    return None;
                }
                return Some(Crossing {
                    t,
                    normal: outward(g)?,
                });
            }
        }
        None
    }

    /// The best point of a crossing that the band's models did not resolve: the ray enters
    /// an object cell between t_out (last seen outside) and t_in. Bisection on the
    /// reconstruction where its sign changes there, else t_in; the normal is the
    /// reconstruction's, or the one facing the ray where it is flat.
    pub fn crossing_between(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        t_out: f64,
        t_in: f64,
    ) -> Crossing {
        let g = |t: f64| self.field.value(at(origin, dir, t)) - self.iso;
        let (mut a, mut b) = (t_out, t_in);
        let t = if g(a) < 0.0 && g(b) >= 0.0 {
            for _ in 0..40 {
                let m = 0.5 * (a + b);
                if g(m) < 0.0 {
                    a = m;
                } else {
                    b = m;
                }
                if b - a <= CONVERGED * self.reach {
                    break;
                }
            }
            b
        } else {
            t_in
        };
        let x = at(origin, dir, t);
        let normal = self
            .normal_at(x)
            .filter(|n| dot(*n, dir) < 0.0)
            .unwrap_or(scale(dir, -1.0));
        Crossing { t, normal }
    }
}

fn outward(g: [f64; 3]) -> Option<[f64; 3]> {
    let m = length(g);
    if m.is_nan() || m <= FLAT {
        return None;
    }
    Some(scale(g, -1.0 / m))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear ramp rising along x through iso 0.5 at x = 10.
    struct Ramp;
    impl ScalarField for Ramp {
        fn value_gradient(&self, x: [f64; 3]) -> (f64, [f64; 3]) {
            (0.5 + 0.1 * (x[0] - 10.0), [0.1, 0.0, 0.0])
        }
    }

    fn ramp() -> Reconstruction {
        Reconstruction::new(Arc::new(Ramp), 0.5, [20.0; 3], 1.0)
    }

    #[test]
    fn a_crossing_near_the_estimate_is_found_exactly() {
        let dir = [0.6, 0.8, 0.0];
        let c = ramp()
            .crossing_near([0.0, 0.0, 5.0], dir, 10.0 / 0.6 + 0.7)
            .expect("a crossing within one cube side");
        assert!((c.t - 10.0 / 0.6).abs() < 1e-9, "{}", c.t);
        assert_eq!(c.normal, [-1.0, 0.0, 0.0]);
    }

    #[test]
    fn a_crossing_out_of_reach_or_leaving_the_object_is_none() {
        let r = ramp();
        assert!(r
            .crossing_near([0.0, 5.0, 5.0], [1.0, 0.0, 0.0], 12.5)
            .is_none());
        // Along −x the value falls: the ray leaves the object there.
        assert!(r
            .crossing_near([20.0, 5.0, 5.0], [-1.0, 0.0, 0.0], 10.0)
            .is_none());
    }

    #[test]
    fn an_unresolved_crossing_is_bisected_or_taken_at_the_object_cell() {
        let r = ramp();
        let c = r.crossing_between([0.0, 5.0, 5.0], [1.0, 0.0, 0.0], 9.2, 10.6);
        assert!((c.t - 10.0).abs() < 1e-4, "{}", c.t);
        // No sign change in the interval: the object cell's point, facing the ray.
        let c = r.crossing_between([0.0, 5.0, 5.0], [1.0, 0.0, 0.0], 11.0, 11.5);
        assert_eq!(c.t, 11.5);
        assert_eq!(c.normal, [-1.0, 0.0, 0.0]);
    }
}
