//! World ↔ lattice mapping and the nearest lattice point (the Voronoi cell holding a point).

use crate::geometry::sub;

use super::{LatticeError, LatticeKind};

/// Coordinates beyond this many lattice units are refused: past it an f64 no longer
/// resolves a cell to better than 1e-6 of its size and i64 products in the tracers could
/// overflow.
pub const MAX_COORD: f64 = 1.0e9;

/// A lattice placed in the world: kind, cube side `a` and the world position of the
/// lattice point (0,0,0). World x = origin + p · unit, unit = a (CC) or a/2 (BCC, FCC).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lattice {
    pub kind: LatticeKind,
    spacing: f64,
    origin: [f64; 3],
    /// World length of one lattice unit, kept: the renderer converts per ray and per root.
    unit: f64,
}

impl Lattice {
    pub fn new(kind: LatticeKind, spacing: f64, origin: [f64; 3]) -> Result<Self, LatticeError> {
        if !(spacing.is_finite() && spacing > 0.0) {
            return Err(LatticeError::BadSpacing(spacing));
        }
        check_finite("lattice origin", origin)?;
        Ok(Lattice {
            kind,
            spacing,
            origin,
            unit: spacing * kind.unit(),
        })
    }

    /// Cube side a.
    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    pub fn origin(&self) -> [f64; 3] {
        self.origin
    }

    /// World length of one lattice unit.
    pub fn unit_length(&self) -> f64 {
        self.unit
    }

    /// World position → continuous lattice coordinates.
    pub fn to_lattice(&self, w: [f64; 3]) -> [f64; 3] {
        let u = self.unit_length();
        [
            (w[0] - self.origin[0]) / u,
            (w[1] - self.origin[1]) / u,
            (w[2] - self.origin[2]) / u,
        ]
    }

    /// World direction → lattice direction (same orientation, lattice units).
    pub fn dir_to_lattice(&self, d: [f64; 3]) -> [f64; 3] {
        let u = self.unit_length();
        [d[0] / u, d[1] / u, d[2] / u]
    }

    /// Lattice point (or continuous lattice coordinates) → world position.
    pub fn to_world(&self, p: [f64; 3]) -> [f64; 3] {
        let u = self.unit_length();
        [
            self.origin[0] + p[0] * u,
            self.origin[1] + p[1] * u,
            self.origin[2] + p[2] * u,
        ]
    }

    pub fn point_to_world(&self, p: [i64; 3]) -> [f64; 3] {
        self.to_world([p[0] as f64, p[1] as f64, p[2] as f64])
    }

    /// The lattice point whose Voronoi cell holds world position `w`.
    pub fn nearest_point(&self, w: [f64; 3]) -> Result<[i64; 3], LatticeError> {
        let x = self.to_lattice(w);
        check_range(x)?;
        Ok(nearest(self.kind, x))
    }
}

pub(crate) fn check_finite(what: &'static str, v: [f64; 3]) -> Result<(), LatticeError> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(LatticeError::NotFinite { what, value: v })
    }
}

pub(crate) fn check_range(x: [f64; 3]) -> Result<(), LatticeError> {
    check_finite("position", x)?;
    if x.iter().all(|c| c.abs() <= MAX_COORD) {
        Ok(())
    } else {
        Err(LatticeError::OutOfRange(x, MAX_COORD))
    }
}

/// Nearest integer with ties going up (towards +∞): one rule for every orientation,
/// unlike `f64::round`, which rounds ties away from zero.
fn round_half_up(x: f64) -> f64 {
    let f = x.floor();
    // x − floor(x) is exact for |x| < 2^52, so this has no double rounding.
    if x - f >= 0.5 {
        f + 1.0
    } else {
        f
    }
}

/// The lattice point whose Voronoi cell holds `x` (continuous lattice coordinates, finite
/// and within `MAX_COORD`). Ties on a Voronoi face, edge or vertex are broken by fixed
/// rules: per axis towards +∞; in BCC the even sub-grid wins; in FCC the first axis of
/// largest rounding error is re-rounded.
pub fn nearest(kind: LatticeKind, x: [f64; 3]) -> [i64; 3] {
    let r = |v: [f64; 3]| [v[0] as i64, v[1] as i64, v[2] as i64];
    match kind {
        LatticeKind::Cc => r(x.map(round_half_up)),
        LatticeKind::Bcc => {
            // Per axis the nearest even and the nearest odd integer are floor(x) and
            // floor(x) + 1 in the order of floor(x)'s parity (ties up, as round_half_up
            // would give them); the errors are exact, so the choice between the two
            // sub-grids is the same as comparing the two rounded points' distances.
            let f = x.map(f64::floor);
            let odd_floor = f.map(|c| (c as i64) & 1);
            let frac = sub(x, f);
            let err = |a: usize, parity: i64| {
                if odd_floor[a] == parity {
                    frac[a]
                } else {
                    (f[a] + 1.0) - x[a]
                }
            };
            let d_even = err(0, 0).powi(2) + err(1, 0).powi(2) + err(2, 0).powi(2);
            let d_odd = err(0, 1).powi(2) + err(1, 1).powi(2) + err(2, 1).powi(2);
            let parity = (d_even > d_odd) as i64;
            [0, 1, 2].map(|a| f[a] as i64 + (odd_floor[a] != parity) as i64)
        }
        LatticeKind::Fcc => {
            // Conway & Sloane's decoder for D3: round, and if the sum is odd re-round the
            // coordinate that was rounded furthest the other way.
            let mut p = x.map(round_half_up);
            if (p[0] + p[1] + p[2]).rem_euclid(2.0) != 0.0 {
                let mut axis = 0;
                let mut worst = -1.0;
                for (i, (&xi, &pi)) in x.iter().zip(p.iter()).enumerate() {
                    let e = (xi - pi).abs();
                    if e > worst {
                        worst = e;
                        axis = i;
                    }
                }
                p[axis] += if x[axis] >= p[axis] { 1.0 } else { -1.0 };
            }
            r(p)
        }
    }
}

/// Ray against an axis-aligned box (slab test), in any consistent units.
/// Returns the parameter interval [t0, t1] with t0 ≥ `t_min`, or None when the ray misses.
/// Zero direction components are handled without 0·∞ = NaN.
pub fn clip_ray_to_box(
    origin: [f64; 3],
    dir: [f64; 3],
    lo: [f64; 3],
    hi: [f64; 3],
    t_min: f64,
) -> Option<(f64, f64)> {
    clip_ray_to_box_inverse(origin, dir.map(|c| 1.0 / c), lo, hi, t_min)
}

/// `clip_ray_to_box` for a caller that has the direction's inverse (1/dir per axis)
/// already: the tracer shares it with the block walk.
pub fn clip_ray_to_box_inverse(
    origin: [f64; 3],
    inv_dir: [f64; 3],
    lo: [f64; 3],
    hi: [f64; 3],
    t_min: f64,
) -> Option<(f64, f64)> {
    let mut t0 = t_min;
    let mut t1 = f64::INFINITY;
    for a in 0..3 {
        let inv = inv_dir[a];
        // A zero (or subnormal, whose inverse overflows) component: parallel to the slab.
        if !inv.is_finite() {
            if origin[a] < lo[a] || origin[a] > hi[a] {
                return None;
            }
            continue;
        }
        let (mut ta, mut tb) = ((lo[a] - origin[a]) * inv, (hi[a] - origin[a]) * inv);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        t0 = t0.max(ta);
        t1 = t1.min(tb);
        if t0 > t1 {
            return None;
        }
    }
    Some((t0, t1))
}
