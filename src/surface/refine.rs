//! The continuous reconstruction of the samples, on which a surface's hits are found: the
//! band cells a ray's trace visits say where the surface can be, and a march of the
//! reconstruction over those stretches of the ray finds its first iso crossing (bracketed
//! on a grid of a quarter cube side, then Newton steps kept in the bracket), with the
//! reconstruction's gradient as the normal. So hits and normals keep the detail of the
//! samples, which models fitted over two cube sides smooth away.

use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, OnceLock};

use crate::geometry::{at, dot, length, scale};
use crate::lattice::clip_ray_to_box;
use crate::volume::{CellBounded, ScalarField};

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
    /// The lattice's cube side (world units), the scale of the march and its tolerances.
    cube_side: f64,
    /// Per cell of the field, whether it stays below iso, for the march to step over points
    /// that cannot reach it; made on the first march, shared by clones.
    ceilings: Arc<OnceLock<Option<Ceilings>>>,
}

/// Per cell of a cell-bounded field, whether its ceiling (the upper bound of its values)
/// lies below iso, decided the first time a march asks about the cell (a frame meets a thin
/// shell of the cells, and many rays meet each of those). Two bits a cell, sixteen cells
/// to an atomic word, so the verdicts of a whole volume stay in cache; set without a lock
/// by `fetch_or`: two threads deciding the same cell set the same bits.
struct Ceilings {
    cells: [usize; 3],
    words: Vec<AtomicU32>,
}

/// A cell's two bits: decided, and (when decided) below iso.
const DECIDED: u32 = 0b01;
const BELOW: u32 = 0b10;

impl Ceilings {
    fn new(field: &dyn CellBounded) -> Self {
        let cells = field.cells();
        let count: usize = cells.iter().product();
        Ceilings {
            cells,
            words: (0..count.div_ceil(16)).map(|_| AtomicU32::new(0)).collect(),
        }
    }

    fn bytes(&self) -> usize {
        self.words.len() * std::mem::size_of::<AtomicU32>()
    }

    /// The index of the cell of x.
    #[inline]
    fn cell_index(&self, field: &dyn CellBounded, x: [f64; 3]) -> usize {
        let c = field.cell_of(x);
        (c[2] * self.cells[1] + c[1]) * self.cells[0] + c[0]
    }

    /// Whether every value of `field` in cell k (`cell_index`) is below `iso`.
    #[inline]
    fn below(&self, field: &dyn CellBounded, k: usize, iso: f64) -> bool {
        let (word, shift) = (&self.words[k / 16], 2 * (k % 16) as u32);
        let mut bits = (word.load(Ordering::Relaxed) >> shift) & 0b11;
        if bits & DECIDED == 0 {
            let [nx, ny, _] = self.cells;
            let cell = [k % nx, (k / nx) % ny, k / (nx * ny)];
            bits = DECIDED
                | if field.cell_ceiling(cell) < iso {
                    BELOW
                } else {
                    0
                };
            word.fetch_or(bits << shift, Ordering::Relaxed);
        }
        bits & BELOW != 0
    }
}

impl std::fmt::Debug for Reconstruction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Reconstruction")
            .field("iso", &self.iso)
            .field("cube_side", &self.cube_side)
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
            cube_side,
            ceilings: Arc::new(OnceLock::new()),
        }
    }

    /// The field's ceilings, made on first use; None when the field has no cells to bound.
    fn ceilings(&self) -> Option<&Ceilings> {
        self.ceilings
            .get_or_init(|| self.field.cell_bounded().map(Ceilings::new))
            .as_ref()
    }

    /// The field the hits are marched on.
    pub fn field(&self) -> &dyn ScalarField {
        self.field.as_ref()
    }

    /// The iso-value of the object.
    pub fn iso(&self) -> f64 {
        self.iso
    }

    /// The world box's far corner; the volume is empty outside [0, world_max].
    pub fn world_max(&self) -> [f64; 3] {
        self.world_max
    }

    /// Bytes of the field's coefficients and of its ceilings once they are made.
    pub fn bytes(&self) -> usize {
        let ceilings = self.ceilings.get().and_then(Option::as_ref);
        self.field.bytes() + ceilings.map_or(0, Ceilings::bytes)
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
                if b - a <= CONVERGED * self.cube_side {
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

/// March step in cube sides: a crossing pair closer than this along a ray (a grazing
/// touch of the surface) can be stepped over, and each step costs one evaluation.
const MARCH_STEP: f64 = 0.25;
/// Newton or bisection steps at most to pin a bracketed crossing down.
const MAX_REFINE: usize = 40;

/// One ray's march over the reconstruction, segment by segment of the ray: the value
/// minus iso on a grid of `step` along the ray, inside the box, with the last point
/// marched (below iso) carried from one segment to the next, so that a segment costs
/// at most its length / step evaluations and a crossing in a stretch that was not marched
/// is still bracketed when the march resumes. A point whose cell's ceiling lies below iso
/// is known to be below iso without an evaluation: its value is computed only if it turns
/// out to bracket a crossing, so the march finds what evaluating every point would.
pub struct March<'r> {
    reconstruction: &'r Reconstruction,
    /// The field's cells and their ceilings, when it has them.
    bounded: Option<(&'r dyn CellBounded, &'r Ceilings)>,
    origin: [f64; 3],
    dir: [f64; 3],
    /// The ray's span inside the box (and the query's interval).
    span: (f64, f64),
    step: f64,
    /// Whether the ray starts inside the box (the eye is in the volume).
    starts_inside: bool,
    /// The last point marched and its value − iso (negative: outside the object; None
    /// when only its ceiling was looked at).
    last: Option<(f64, Option<f64>)>,
    /// The cell of the last ceiling looked at and its verdict: the next points of the
    /// march mostly lie in the same cell.
    verdict: (usize, bool),
}

impl<'r> March<'r> {
    /// The march of origin + t·dir (dir unit), t in [t_min, t_max]; None when the ray
    /// misses the box there.
    pub fn new(
        reconstruction: &'r Reconstruction,
        origin: [f64; 3],
        dir: [f64; 3],
        t_min: f64,
        t_max: f64,
    ) -> Option<Self> {
        let (t0, t1) = clip_ray_to_box(origin, dir, [0.0; 3], reconstruction.world_max, t_min)?;
        let t1 = t1.min(t_max);
        let bounded = reconstruction
            .field
            .cell_bounded()
            .zip(reconstruction.ceilings());
        (t0 <= t1).then(|| March {
            reconstruction,
            bounded,
            origin,
            dir,
            span: (t0, t1),
            step: MARCH_STEP * reconstruction.cube_side,
            starts_inside: t0 <= t_min && reconstruction.inside_box(at(origin, dir, t_min)),
            last: None,
            verdict: (usize::MAX, false),
        })
    }

    /// Whether the ray at t is inside the box (and the query's interval).
    pub fn holds(&self, t: f64) -> bool {
        (self.span.0..=self.span.1).contains(&t)
    }

    /// t moved into the box's span.
    pub fn clamp(&self, t: f64) -> f64 {
        t.clamp(self.span.0, self.span.1)
    }

    /// The march that evaluates every point (no ceilings): what the ceilings must not change.
    #[cfg(test)]
    fn evaluating_every_point(mut self) -> Self {
        self.bounded = None;
        self
    }

    fn excess(&self, t: f64) -> f64 {
        let r = self.reconstruction;
        r.field.value(at(self.origin, self.dir, t)) - r.iso
    }

    /// The value − iso at t, or None where the ceiling of its cell says it is below iso.
    #[inline]
    fn excess_unless_below(&mut self, t: f64) -> Option<f64> {
        let r = self.reconstruction;
        let x = at(self.origin, self.dir, t);
        if let Some((field, ceilings)) = self.bounded {
            let k = ceilings.cell_index(field, x);
            if k != self.verdict.0 {
                self.verdict = (k, ceilings.below(field, k, r.iso));
            }
            if self.verdict.1 {
                return None;
            }
        }
        Some(r.field.value(x) - r.iso)
    }

    /// The value − iso of a marched point at t, evaluated now if only its ceiling was.
    fn known(&self, t: f64, g: Option<f64>) -> f64 {
        g.unwrap_or_else(|| self.excess(t))
    }

    /// The first crossing of the ray into the object with t in [from, to], marched from
    /// the last point evaluated when that is at most a step before `from` (else from
    /// `from`, bracketing any crossing since the last point); None when the value stays
    /// below iso there.
    pub fn over(&mut self, from: f64, to: f64) -> Option<Crossing> {
        let (b0, b1) = self.span;
        let (from, to) = (from.max(b0), to.min(b1));
        if from.is_nan() || to.is_nan() || from > to {
            return None;
        }
        let (mut t, mut g) = match self.last {
            Some((t, g)) if t >= from - self.step => (t, g),
            last => match self.excess_unless_below(from) {
                Some(g) if g >= 0.0 => {
                    return Some(match last {
                        Some((lt, lg)) => self.refine(lt, self.known(lt, lg), from, g),
                        None => self.start_inside(from),
                    });
                }
                g => (from, g),
            },
        };
        // At most (to − from) / step + 1 steps.
        let steps = ((to - t) / self.step).floor().max(0.0) as usize;
        for _ in 0..steps {
            let next = t + self.step;
            let gn = self.excess_unless_below(next);
            if let Some(gn) = gn.filter(|gn| *gn >= 0.0) {
                return Some(self.refine(t, self.known(t, g), next, gn));
            }
            (t, g) = (next, gn);
        }
        self.last = Some((t, g));
        None
    }

    /// The crossing where the march starts already inside the object at t: the box face
    /// the ray entered through, the inside of the surface facing an eye within the
    /// object, or else t itself with the reconstruction's normal.
    fn start_inside(&self, t: f64) -> Crossing {
        let r = self.reconstruction;
        let x = at(self.origin, self.dir, t);
        let facing = scale(self.dir, -1.0);
        let normal = if t <= self.span.0 && self.starts_inside {
            facing
        } else if t <= self.span.0 {
            box_face_normal(x, r.world_max)
        } else {
            r.normal_at(x)
                .filter(|n| dot(*n, self.dir) < 0.0)
                .unwrap_or(facing)
        };
        Crossing { t, normal }
    }

    /// The crossing bracketed by a (value − iso = ga < 0) and b (gb ≥ 0): Newton steps
    /// kept inside the bracket, bisection where a step would leave it.
    fn refine(&self, a: f64, ga: f64, b: f64, gb: f64) -> Crossing {
        let r = self.reconstruction;
        let (mut lo, mut hi) = (a, b);
        let mut t = a + (b - a) * (ga / (ga - gb));
        if !(lo..=hi).contains(&t) {
            t = 0.5 * (lo + hi);
        }
        let mut grad = [0.0; 3];
        for _ in 0..MAX_REFINE {
            let (v, g) = r.field.value_gradient(at(self.origin, self.dir, t));
            grad = g;
            let e = v - r.iso;
            if e < 0.0 {
                lo = t;
            } else {
                hi = t;
            }
            let newton = t - e / dot(g, self.dir);
            let next = if newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            let done =
                (next - t).abs() <= CONVERGED * r.cube_side || hi - lo <= CONVERGED * r.cube_side;
            t = next;
            if done {
                break;
            }
        }
        Crossing {
            t,
            normal: outward(grad).unwrap_or(scale(self.dir, -1.0)),
        }
    }
}

/// The outward normal of the box face nearest to x (a point on the box's surface).
fn box_face_normal(x: [f64; 3], world_max: [f64; 3]) -> [f64; 3] {
    let gap = |a: usize| x[a].abs().min((world_max[a] - x[a]).abs());
    let axis = (1..3).fold(0, |best, a| if gap(a) < gap(best) { a } else { best });
    let mut n = [0.0; 3];
    n[axis] = if x[axis].abs() <= (world_max[axis] - x[axis]).abs() {
        -1.0
    } else {
        1.0
    };
    n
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

    fn march(origin: [f64; 3], dir: [f64; 3]) -> (Reconstruction, [f64; 3], [f64; 3]) {
        (ramp(), origin, dir)
    }

    #[test]
    fn a_march_finds_the_first_crossing_exactly() {
        let (r, o, d) = march([0.0, 5.0, 5.0], [0.6, 0.8, 0.0]);
        let mut m = March::new(&r, o, d, 0.0, f64::INFINITY).expect("the ray meets the box");
        // Below iso on the first stretch; the crossing at x = 10 (t = 16.67) on the next.
        assert!(m.over(1.0, 9.0).is_none());
        let c = m.over(9.0, 20.0).expect("the crossing");
        assert!((c.t - 10.0 / 0.6).abs() < 1e-5, "{}", c.t);
        assert_eq!(c.normal, [-1.0, 0.0, 0.0]);
    }

    #[test]
    fn a_crossing_in_a_stretch_not_marched_is_still_bracketed() {
        let (r, o, d) = march([0.0, 5.0, 5.0], [1.0, 0.0, 0.0]);
        let mut m = March::new(&r, o, d, 0.0, f64::INFINITY).unwrap();
        assert!(m.over(2.0, 4.0).is_none());
        // [4, 12] is not marched: the crossing at 10 lies in it.
        let c = m.over(12.0, 14.0).expect("the bracketed crossing");
        assert!((c.t - 10.0).abs() < 1e-5, "{}", c.t);
    }

    #[test]
    fn a_march_starting_inside_hits_the_box_face_or_the_eye() {
        let r = ramp();
        // From x > 20 towards −x: the box face x = 20 is inside the object (value 1.5).
        let mut m = March::new(&r, [25.0, 5.0, 5.0], [-1.0, 0.0, 0.0], 0.0, 1e9).unwrap();
        let c = m.over(0.0, 6.0).expect("the face");
        assert_eq!((c.t, c.normal), (5.0, [1.0, 0.0, 0.0]));
        // An eye inside the object sees the inside of the surface at once.
        let mut m = March::new(&r, [15.0, 5.0, 5.0], [0.0, 1.0, 0.0], 0.0, 1e9).unwrap();
        let c = m.over(0.0, 3.0).expect("the eye's point");
        assert_eq!((c.t, c.normal), (0.0, [0.0, -1.0, 0.0]));
        // A ray that misses the box has no march.
        assert!(March::new(&r, [0.0, 30.0, 5.0], [1.0, 0.0, 0.0], 0.0, 1e9).is_none());
    }

    /// A pseudo-random number in [0, 1) from a 64-bit LCG state.
    fn uniform(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The spline of dims samples of f at unit spacing.
    fn spline(dims: [usize; 3], f: impl Fn([f64; 3]) -> f64) -> crate::volume::bspline::BSpline {
        let mut data = Vec::new();
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    data.push(f([i as f64, j as f64, k as f64]) as f32);
                }
            }
        }
        let volume = crate::volume::CubicVolume::new(dims, [1.0; 3], data);
        crate::volume::bspline::BSpline::interpolate(&volume).unwrap()
    }

    #[test]
    fn the_ceilings_change_no_crossing_of_the_march() {
        let mut noise = 7u64;
        let rough: Vec<f64> = (0..20 * 20 * 20).map(|_| uniform(&mut noise)).collect();
        // Each field with its iso and the least fraction of points its ceilings must decide
        // (white noise bounds poorly: it tests only that nothing changes).
        let fields: [(&str, crate::volume::bspline::BSpline, f64, f64); 3] = [
            (
                "ball",
                spline([24, 20, 18], |w| {
                    let d = [w[0] - 11.0, w[1] - 9.5, w[2] - 8.0];
                    -(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
                }),
                -6.0,
                0.2,
            ),
            (
                "waves",
                spline([30, 30, 30], |w| {
                    (0.9 * w[0]).sin() * (0.7 * w[1]).cos() + 0.3 * (1.3 * w[2]).sin()
                }),
                0.4,
                0.2,
            ),
            (
                "noise",
                spline([20, 20, 20], |w| {
                    rough[(w[2] as usize * 20 + w[1] as usize) * 20 + w[0] as usize]
                }),
                0.7,
                0.0,
            ),
        ];
        for (name, field, iso, decided) in fields {
            let max = field.dims().map(|n| (n - 1) as f64);
            let r = Reconstruction::new(Arc::new(field), iso, max, 1.0);
            let (mut hits, mut skipped, mut marched) = (0, 0, 0);
            let mut state = 11u64;
            for _ in 0..400 {
                let centre = max.map(|m| m * (0.2 + 0.6 * uniform(&mut state)));
                let z = 2.0 * uniform(&mut state) - 1.0;
                let phi = std::f64::consts::TAU * uniform(&mut state);
                let s = (1.0 - z * z).sqrt();
                let dir = [s * phi.cos(), s * phi.sin(), z];
                let origin = at(centre, dir, -60.0);
                let Some(mut fast) = March::new(&r, origin, dir, 0.0, f64::INFINITY) else {
                    continue;
                };
                let mut plain = March::new(&r, origin, dir, 0.0, f64::INFINITY)
                    .unwrap()
                    .evaluating_every_point();
                let (t0, t1) = fast.span;
                let (field, ceilings) = fast.bounded.expect("a spline has ceilings");
                let mut t = t0 - 0.5;
                while t < t1 + 0.5 {
                    marched += 1;
                    let k = ceilings.cell_index(field, at(origin, dir, t));
                    skipped += ceilings.below(field, k, iso) as usize;
                    t += 0.25;
                }
                // Stretches of random length with gaps between them, as a trace gives.
                let mut from = t0 - 1.0;
                while from < t1 + 1.0 {
                    let to = from + 3.0 * uniform(&mut state);
                    let (a, b) = (fast.over(from, to), plain.over(from, to));
                    assert_eq!(a, b, "{name}: ray {origin:?} {dir:?} over [{from}, {to}]");
                    if a.is_some() {
                        hits += 1;
                        break;
                    }
                    from =
                        to + 2.0 * uniform(&mut state) * (uniform(&mut state) < 0.3) as u8 as f64;
                }
            }
            assert!(hits > 50, "{name}: {hits} hits");
            assert!(
                skipped as f64 >= decided * marched as f64,
                "{name}: ceilings below iso at {skipped} of {marched} points"
            );
        }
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
