//! A reference ray caster on a continuous reconstruction, written to be obviously right
//! rather than fast: every pixel's centre ray of the scene's camera marches the field in
//! steps of at most `STEP` world units inside the volume box, bisects the first step whose
//! value rises through the iso-value, and takes the normal from the field's gradient
//! there. The box closes the object, as in the analytic truth: a ray that enters the box
//! inside the object hits the box face.

use latticeray::geometry::{at, length, scale};
use latticeray::lattice::clip_ray_to_box;
use latticeray::render::{Camera, Frame};
use latticeray::volume::ScalarField;

/// March step in world units (a tenth of a voxel of the tests' volumes).
pub const STEP: f64 = 0.1;
/// Bisection steps on the bracketing step: 0.1 / 2⁴⁰ is far below f32 depth.
const BISECTIONS: usize = 40;

/// The first hit of origin + t·dir (dir unit) with the object {x in [0, world_max] :
/// field(x) ≥ iso}: its distance and outward unit normal.
pub fn first_hit(
    field: &dyn ScalarField,
    iso: f64,
    world_max: [f64; 3],
    origin: [f64; 3],
    dir: [f64; 3],
) -> Option<(f64, [f64; 3])> {
    let (t0, t1) = clip_ray_to_box(origin, dir, [0.0; 3], world_max, 0.0)?;
    let g = |t: f64| field.value(at(origin, dir, t)) - iso;
    if g(t0) >= 0.0 {
        // Inside the object at the box entry: the face the ray came in through.
        let x = at(origin, dir, t0);
        let face = (0..3)
            .min_by(|&a, &b| {
                let d = |a: usize| x[a].abs().min((x[a] - world_max[a]).abs());
                d(a).total_cmp(&d(b))
            })
            .expect("three axes");
        let mut n = [0.0; 3];
        n[face] = if x[face].abs() < (x[face] - world_max[face]).abs() {
            -1.0
        } else {
            1.0
        };
        return Some((t0, n));
    }
    let steps = ((t1 - t0) / STEP).ceil().max(1.0) as usize;
    let h = (t1 - t0) / steps as f64;
    let mut a = t0;
    for k in 1..=steps {
        let b = t0 + k as f64 * h;
        if g(b) >= 0.0 {
            let (mut lo, mut hi) = (a, b);
            for _ in 0..BISECTIONS {
                let m = 0.5 * (lo + hi);
                if g(m) >= 0.0 {
                    hi = m;
                } else {
                    lo = m;
                }
            }
            let (_, grad) = field.value_gradient(at(origin, dir, hi));
            let m = length(grad);
            let normal = if m > 0.0 {
                scale(grad, -1.0 / m)
            } else {
                scale(dir, -1.0)
            };
            return Some((hi, normal));
        }
        a = b;
    }
    None
}

/// The frame of depth and normal buffers the reference sees through `camera`.
pub fn cast(field: &dyn ScalarField, iso: f64, world_max: [f64; 3], camera: &Camera) -> Frame {
    let (w, h) = (camera.width(), camera.height());
    let mut frame = Frame::new(w, h, [0; 3], true, true).expect("a non-empty image");
    let hits: Vec<Option<(f64, [f64; 3])>> = {
        use rayon::prelude::*;
        (0..w * h)
            .into_par_iter()
            .map(|k| {
                let ray = camera.pixel_ray(k % w, k / w);
                first_hit(field, iso, world_max, ray.origin, ray.direction)
            })
            .collect()
    };
    for (k, hit) in hits.into_iter().enumerate() {
        let (i, j) = (k as u32 % w, k as u32 / w);
        let hit = hit.map(|(t, n)| (t as f32, n.map(|c| c as f32)));
        frame
            .set(i, j, [255; 3], hit)
            .expect("a pixel of the frame");
    }
    frame
}
