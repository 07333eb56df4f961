//! Where a ray first meets the smooth surface: the surface's own intersection query. The
//! chosen tracer (the paper's line, or the exact cell walk) follows the ray through the
//! lattice from the first occupied block of the band's bounding box. Where the surface has
//! the samples' reconstruction (the `gradient` estimator), every stretch of the ray at a
//! band or object cell the trace visits is marched on it (`refine::March`): the first iso
//! crossing there is the hit and the reconstruction's gradient its normal, so hits keep the
//! samples' detail and the first crossing is found, not the one the band's models point
//! at. Without a reconstruction, at each step from a non-object cell into an object cell
//! and at each band cell, the local models of the band cells there (`LocalModel`,
//! quadratics through the coefficients) are solved along the ray in closed form; a root is
//! accepted only where it lies in the cell whose model gave it and the model rises into the
//! object there. Either way a ray that enters object cells without a hit and goes on into
//! an interior cell has crossed the surface, and is a hit where it entered: the object is
//! closed, and no ray passes through it.

use crate::geometry::{at, dot, scale, sub};
use crate::lattice::{
    clip_ray_to_box_inverse, nearest, CellWalk, DiscreteLine, LatticeError, TracePoint, Tracer,
};

use super::refine::{Crossing, March};
use super::{LocalModel, Surface, TraceCell};

/// How far (cube sides) from a visited cell's centre its model's root is looked for: a
/// little past the 2.1 the model was fitted over, so the first band cell a ray meets
/// already reaches the root instead of costing a solve for nothing, and not so far that
/// the search leaps past cells the line has not visited. Such a root only names the cell
/// to ask; that cell's own model decides.
const SEARCH_RADIUS: f64 = 2.5;

/// Where a trace stepped into an object cell: the ray parameter at the cell before (still
/// outside) and at the object cell, the object cell and its band slot.
#[derive(Debug, Clone, Copy)]
struct Entry {
    t_out: f64,
    t_in: f64,
    point: [i64; 3],
    slot: Option<usize>,
}

impl Entry {
    /// The trace stepping into object cell `cell` at `tp`, from a cell it entered at t_out.
    fn at(t_out: f64, tp: TracePoint, cell: TraceCell) -> Entry {
        Entry {
            t_out,
            t_in: tp.t,
            point: tp.point,
            slot: cell.slot(),
        }
    }
}

/// Where the ray entered object cells without a hit: a ray that goes on from there into
/// an interior cell (object, no face on the surface) has passed the surface, and met it
/// where it entered. A ray that only grazes band cells is left to the smooth surface,
/// which decides silhouettes.
struct Entries(Option<Entry>);

impl Entries {
    fn new(first: TracePoint, cell: TraceCell) -> Self {
        Entries(cell.is_object().then(|| Entry::at(first.t, first, cell)))
    }

    /// The trace's step into `cell` at tp from a cell it entered at prev_t: the entry of
    /// a ray that has just passed the surface, None otherwise.
    fn step(&mut self, prev_t: f64, tp: TracePoint, cell: TraceCell) -> Option<Entry> {
        self.0 = match (cell.is_object(), self.0) {
            (false, _) => None,
            (true, None) => Some(Entry::at(prev_t, tp, cell)),
            (true, Some(e)) if !cell.is_band() => return Some(e),
            (true, kept) => kept,
        };
        None
    }
}

/// The ray of one query: origin, unit direction, its interval and where its trace ends.
#[derive(Debug, Clone, Copy)]
struct Ray {
    origin: [f64; 3],
    dir: [f64; 3],
    t_min: f64,
    t_max: f64,
    t_end: f64,
}

/// A ray's first hit: distance along the unit direction, world point, outward normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceHit {
    pub t: f64,
    pub point: [f64; 3],
    pub normal: [f64; 3],
}

/// A hit (or none) and the tracer steps it took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceResult {
    pub hit: Option<SurfaceHit>,
    pub steps: u64,
    /// Empty blocks of the occupancy grid crossed without tracing.
    pub empty_blocks: u64,
    /// The ray missed the object's bounding box: nothing was traced.
    pub missed_box: bool,
}

/// The surface's ray query for one frame: the surface, the tracer, and what every ray
/// shares, prepared once.
pub struct HitFinder<'a> {
    surface: &'a Surface,
    tracer: Tracer,
    /// The band's bounding box in lattice units (the occupancy grid's).
    lo: [f64; 3],
    hi: [f64; 3],
    /// Distance (cube sides) from a cell centre within which a root belongs to that cell:
    /// the Voronoi cell's circumradius (CC √3/2, BCC √5/4, FCC ½) with a margin.
    cell_radius: f64,
    /// 1 / cube side: a multiplication per root instead of a division.
    per_cube_side: f64,
    /// Lattice units per cube side (the coset stride).
    units_per_cube_side: f64,
}

impl<'a> HitFinder<'a> {
    pub fn new(surface: &'a Surface, tracer: Tracer) -> Self {
        let circumradius = match surface.lattice().kind {
            crate::lattice::LatticeKind::Cc => 0.866,
            crate::lattice::LatticeKind::Bcc => 0.559,
            crate::lattice::LatticeKind::Fcc => 0.5,
        };
        let (lo, hi) = surface.occupancy().bounds();
        HitFinder {
            surface,
            tracer,
            lo,
            hi,
            cell_radius: circumradius * 1.05,
            per_cube_side: 1.0 / surface.lattice().spacing(),
            units_per_cube_side: surface.lattice().kind.coset_stride() as f64,
        }
    }

    /// The first hit of origin + t·dir (world, dir unit) with t in [t_min, t_max].
    pub fn first_hit(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        t_min: f64,
        t_max: f64,
    ) -> Result<TraceResult, LatticeError> {
        self.first_hit_between(origin, dir, t_min, t_max, (t_min, f64::INFINITY))
    }

    /// `first_hit(origin, dir, 0, ∞)` for a ray known to meet occupied blocks only for t
    /// in `span` (`BlockFootprint::span`): the same hit, with the empty blocks before the
    /// span and everything after it left out.
    pub fn first_hit_in_span(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        span: (f64, f64),
    ) -> Result<TraceResult, LatticeError> {
        self.first_hit_between(origin, dir, 0.0, f64::INFINITY, span)
    }

    fn first_hit_between(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        t_min: f64,
        t_max: f64,
        (near, far): (f64, f64),
    ) -> Result<TraceResult, LatticeError> {
        let miss = TraceResult {
            hit: None,
            steps: 0,
            empty_blocks: 0,
            missed_box: true,
        };
        if self.surface.band_cells() == 0 {
            return Ok(miss);
        }
        let lattice = self.surface.lattice();
        let o = lattice.to_lattice(origin);
        let d = lattice.dir_to_lattice(dir);
        let inv = d.map(|c| 1.0 / c);
        let Some((t0, t1)) = clip_ray_to_box_inverse(o, inv, self.lo, self.hi, t_min) else {
            return Ok(miss);
        };
        let t1 = t1.min(t_max);
        if t0 > t1 {
            return Ok(miss);
        }
        let not_traced = TraceResult {
            missed_box: false,
            ..miss
        };
        // Where occupied blocks can be: the block walk starts there, the tracer ends there.
        let (t_from, t1) = (t0.max(near), t1.min(far));
        if t_from > t1 {
            return Ok(not_traced);
        }
        let kind = lattice.kind;
        let Some((start, empty)) = self
            .surface
            .occupancy()
            .first_occupied(o, d, inv, t_from, t1)
        else {
            return Ok(not_traced);
        };
        let eye_inside = start <= t0;
        let ray = Ray {
            origin,
            dir,
            t_min,
            t_max,
            t_end: t1,
        };
        let (hit, steps) = match self.tracer {
            // The trace by reference: moving it by value would copy it once per ray.
            Tracer::Line => {
                let mut line = DiscreteLine::new(kind, o, d, start, t1)?;
                self.scan(&mut line, ray, eye_inside)
            }
            Tracer::Walk => {
                let mut walk = CellWalk::new(kind, o, d, start, t1)?;
                self.scan(&mut walk, ray, eye_inside)
            }
        };
        Ok(TraceResult {
            hit,
            steps,
            empty_blocks: empty,
            missed_box: false,
        })
    }

    /// Follows the trace until it finds the hit or ends at `t_end`; returns the hit and
    /// the steps taken. The state lives in locals and the first point is handled before
    /// the loop, so a step that meets no band cell is a flag look-up and two moves.
    fn scan(
        &self,
        trace: &mut impl Iterator<Item = TracePoint>,
        ray: Ray,
        eye_inside: bool,
    ) -> (Option<SurfaceHit>, u64) {
        let s = self.surface;
        let Some(first) = trace.next() else {
            return (None, 0);
        };
        let cell = s.trace_cell(first.point);
        if cell.is_object() && eye_inside {
            // The eye is inside the object: it sees the inside of the surface at once.
            let hit = SurfaceHit {
                t: first.t,
                point: at(ray.origin, ray.dir, first.t),
                normal: scale(ray.dir, -1.0),
            };
            return (Some(hit), 0);
        }
        match s.reconstruction() {
            Some(r) => match March::new(r, ray.origin, ray.dir, ray.t_min, ray.t_max) {
                Some(march) => self.scan_reconstruction(trace, first, cell, march, ray),
                // Outside the box the volume is empty: a ray that misses it meets nothing.
                None => (None, 0),
            },
            None => self.scan_models(trace, first, cell, ray),
        }
    }

    /// The scan on the reconstruction: wherever the trace is in a band or object cell,
    /// the stretch of the ray from the previous trace point to this one is marched for
    /// the first iso crossing, which is the hit, with the reconstruction's normal.
    fn scan_reconstruction(
        &self,
        trace: &mut impl Iterator<Item = TracePoint>,
        first: TracePoint,
        cell: TraceCell,
        mut march: March<'_>,
        ray: Ray,
    ) -> (Option<SurfaceHit>, u64) {
        let s = self.surface;
        let near = |c: TraceCell| c.is_band() || c.is_object();
        let found = |c: Crossing| SurfaceHit {
            t: c.t,
            point: at(ray.origin, ray.dir, c.t),
            normal: c.normal,
        };
        let mut entries = Entries::new(first, cell);
        let (mut prev_t, mut prev_near, mut steps) = (first.t, near(cell), 0);
        for tp in trace {
            steps += 1;
            let cell = s.trace_cell(tp.point);
            let is_near = near(cell);
            if prev_near || is_near {
                if let Some(c) = march.over(prev_t, tp.t) {
                    return (Some(found(c)), steps);
                }
            }
            // Outside the box the volume is empty: the cells of the samples on its faces
            // reach past it, and a ray through them there passes nothing.
            if let Some(e) = entries.step(prev_t, tp, cell).filter(|_| march.holds(tp.t)) {
                let e = Entry {
                    t_out: march.clamp(e.t_out),
                    t_in: march.clamp(e.t_in),
                    ..e
                };
                return (Some(self.unresolved_hit(e, ray.origin, ray.dir)), steps);
            }
            prev_t = tp.t;
            prev_near = is_near;
        }
        let last = prev_near.then(|| march.over(prev_t, ray.t_end)).flatten();
        (last.map(found), steps)
    }

    /// The scan on the band's local models, for a surface without a reconstruction.
    fn scan_models(
        &self,
        trace: &mut impl Iterator<Item = TracePoint>,
        first: TracePoint,
        cell: TraceCell,
        ray: Ray,
    ) -> (Option<SurfaceHit>, u64) {
        let s = self.surface;
        let (origin, dir) = (ray.origin, ray.dir);
        // Band cells whose model was solved for this ray at the previous step without a
        // root: at the next step the same cell comes back as `prev`, and solving it again
        // would give the same answer.
        let mut unsolved = None;
        if cell.is_object() || cell.is_band() {
            if let Some(hit) = self.solve_around((first.point, cell.slot()), None, origin, dir) {
                return (Some(hit), 0);
            }
            unsolved = Some(first.point);
        }
        let mut entries = Entries::new(first, cell);
        let (mut prev, mut prev_t, mut prev_cell, mut steps) = (first.point, first.t, cell, 0);
        for tp in trace {
            steps += 1;
            let cell = s.trace_cell(tp.point);
            // At a class change, and in the band cells just inside it, look for the root.
            // Also in non-object band cells: the paper's line can pass a grazing surface
            // without ever stepping into an object cell, which would tear the silhouette.
            if (cell.is_object() && !prev_cell.is_object()) || cell.is_band() {
                // Only a band cell has a model to ask.
                let other = prev_cell
                    .slot()
                    .filter(|_| unsolved != Some(prev))
                    .map(|slot| (prev, slot));
                if let Some(hit) = self.solve_around((tp.point, cell.slot()), other, origin, dir) {
                    return (Some(hit), steps);
                }
                unsolved = Some(tp.point);
            } else {
                unsolved = None;
            }
            if let Some(e) = entries.step(prev_t, tp, cell) {
                return (Some(self.unresolved_hit(e, origin, dir)), steps);
            }
            prev = tp.point;
            prev_t = tp.t;
            prev_cell = cell;
        }
        (None, steps)
    }

    /// The hit found from the model of cell c, or else of band cell `other` (each with its
    /// band slot; c's is None when c is not a band cell). The paper's line visits cells up
    /// to 0.83 a off the ray, so a candidate root is taken anywhere in the model's own reach
    /// (the object cell's model first), and kept if it lies in that cell, or else solved
    /// again with the model of the cell that holds it.
    fn solve_around(
        &self,
        c: ([i64; 3], Option<usize>),
        other: Option<([i64; 3], usize)>,
        origin: [f64; 3],
        dir: [f64; 3],
    ) -> Option<SurfaceHit> {
        let lattice = self.surface.lattice();
        for (c, slot) in std::iter::once(c).chain(other.map(|(p, slot)| (p, Some(slot)))) {
            let Some(first) =
                slot.and_then(|slot| self.root_in_cell(c, slot, origin, dir, SEARCH_RADIUS))
            else {
                continue;
            };
            // The root in lattice units from the model's frame (cube sides from c): no
            // world round trip.
            let x = [0, 1, 2].map(|k| c[k] as f64 + first.w[k] * self.units_per_cube_side);
            let q = nearest(lattice.kind, x);
            let root = if q == c {
                Some(first)
            } else {
                let q_slot = self.surface.trace_cell(q).slot();
                q_slot.and_then(|slot| self.root_in_cell(q, slot, origin, dir, self.cell_radius))
            };
            // The normal only for the root kept: most first roots lie in another cell.
            if let Some(hit) = root.and_then(|r| r.hit(origin, dir)) {
                return Some(hit);
            }
        }
        None
    }

    /// The hit of a ray that entered the object at `e` without a model root there: the
    /// reconstruction's crossing between the last cell outside and the object cell, or
    /// the object cell's entry with its model's normal (facing the ray where it has none).
    fn unresolved_hit(&self, e: Entry, origin: [f64; 3], dir: [f64; 3]) -> SurfaceHit {
        let s = self.surface;
        let (t, normal) = match s.reconstruction() {
            Some(r) => {
                let c = r.crossing_between(origin, dir, e.t_out, e.t_in);
                (c.t, c.normal)
            }
            None => {
                let point = at(origin, dir, e.t_in);
                let w = scale(
                    sub(point, s.lattice().point_to_world(e.point)),
                    self.per_cube_side,
                );
                let normal = e
                    .slot
                    .and_then(|slot| s.model(slot))
                    .and_then(|m| m.normal(w))
                    .filter(|n| dot(*n, dir) < 0.0)
                    .unwrap_or(scale(dir, -1.0));
                (e.t_in, normal)
            }
        };
        SurfaceHit {
            t,
            point: at(origin, dir, t),
            normal,
        }
    }

    /// The first entering root of band cell c's model (in band slot `slot`) along the ray
    /// within `radius` cube sides of the cell centre.
    fn root_in_cell(
        &self,
        c: [i64; 3],
        slot: usize,
        origin: [f64; 3],
        dir: [f64; 3],
        radius: f64,
    ) -> Option<Root<'a>> {
        let s = self.surface;
        let model = s.model(slot)?;
        let a = s.lattice().spacing();
        let centre = s.lattice().point_to_world(c);
        // Parametrise by s (cube sides) around the ray point nearest the cell centre.
        let tc = dot(sub(centre, origin), dir);
        let wc = scale(sub(at(origin, dir, tc), centre), self.per_cube_side);
        let [qa, qb, qc] = model.along(wc, dir);
        // wc ⟂ dir and |dir| = 1, so the root's squared distance from the centre is
        // |wc|² + r²: no square root per candidate.
        let room = radius * radius - dot(wc, wc);
        let r = entering_root(qa, qb, qc)?;
        if r * r > room {
            return None;
        }
        Some(Root {
            t: tc + r * a,
            w: at(wc, dir, r),
            model,
        })
    }
}

/// A model's root along a ray: the ray parameter, the point in the model's frame (cube
/// sides from its cell centre) and the model, for the normal.
struct Root<'a> {
    t: f64,
    w: [f64; 3],
    model: &'a LocalModel,
}

impl Root<'_> {
    fn hit(&self, origin: [f64; 3], dir: [f64; 3]) -> Option<SurfaceHit> {
        Some(SurfaceHit {
            t: self.t,
            point: at(origin, dir, self.t),
            normal: self.model.normal(self.w)?,
        })
    }
}

/// The root of a·s² + b·s + c where it rises through zero (2a·s + b = +√disc > 0: the
/// ray enters the object), None when there is none. A quadratic has at most one such
/// root, so one square root and one division find it, in the form that does not cancel
/// for either sign of b; as a → 0 it tends to the linear root −c/b when b > 0, and to
/// +∞ (no root in reach) when b < 0.
#[inline]
fn entering_root(a: f64, b: f64, c: f64) -> Option<f64> {
    let disc = b * b - 4.0 * a * c;
    // A double root only touches zero: no entry.
    if disc.is_nan() || disc <= 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let r = if b < 0.0 {
        (sq - b) / (2.0 * a)
    } else {
        -2.0 * c / (sq + b)
    };
    // ±∞ (a → 0 with b < 0: the model falls along the whole ray) is no root.
    r.is_finite().then_some(r)
}

#[cfg(test)]
mod tests {
    use super::entering_root;

    #[test]
    fn the_entering_root_is_the_one_where_the_quadratic_rises() {
        // k·(s − r1)(s − r2): for k > 0 it rises through zero at the larger root, for
        // k < 0 at the smaller one; scaled over many orders of magnitude.
        for &(r1, r2) in &[(-2.0, 3.0), (0.5, 0.5000001), (-1e-9, 1e-9), (4.0, 1e6)] {
            for &k in &[1e-6, 1.0, 1e6] {
                for sign in [1.0, -1.0] {
                    let a = sign * k;
                    let (b, c) = (-a * (r1 + r2), a * r1 * r2);
                    let want: f64 = if sign > 0.0 { r2 } else { r1 };
                    let got = entering_root(a, b, c).expect("two real roots");
                    assert!(
                        (got - want).abs() <= 1e-6 * want.abs().max(1.0),
                        "{a} {b} {c}: {got} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn lines_touches_and_flat_models() {
        // Linear: rising (b > 0) gives −c/b; falling gives none.
        assert_eq!(entering_root(0.0, 2.0, -1.0), Some(0.5));
        assert_eq!(entering_root(0.0, -2.0, 1.0), None);
        // A double root touches zero without entering.
        assert_eq!(entering_root(1.0, -2.0, 1.0), None);
        // No real root, and a constant model.
        assert_eq!(entering_root(1.0, 0.0, 1.0), None);
        assert_eq!(entering_root(0.0, 0.0, 0.0), None);
        assert_eq!(entering_root(0.0, 0.0, 1.0), None);
    }
}
