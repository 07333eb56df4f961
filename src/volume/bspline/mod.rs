//! Interpolating cubic B-spline of a `CubicVolume` (the paper's resampling interpolator).
//!
//! `BSpline::interpolate` runs the exact recursive prefilter (see `prefilter`), so the
//! spline passes through every sample. Coefficients are stored as f32, one per sample.
//!
//! Boundaries: the coefficients are extended mirror-symmetrically (c[−j] = c[j]) both in
//! the prefilter and in evaluation, so the spline is even about each face of the box and
//! its normal derivative there is 0. A position outside the box [0, (n−1)·s] is clamped
//! to the box per axis: value and gradient are those of the nearest box point, except
//! that the gradient component along a clamped axis is 0 (the spline is constant along it
//! out there) — which is also the mirrored spline's derivative on the face, so value and
//! gradient stay continuous across the faces.

mod blocks;
mod kernel;
mod prefilter;
mod separable;

pub use blocks::{evaluate_product_box, BlockRanges, BlockSide, BoxScratch, BLOCK_CELLS};
use kernel::bezier_max;
pub use kernel::{derivative_weights, locate, mirror, weights, Tap};
pub use prefilter::POLE;
pub use separable::{evaluate_product_grid, ProductGrid};

use std::sync::Arc;

use super::{all_finite, Cancel, CubicVolume, VolumeError};

/// Interpolating cubic B-spline coefficients of a volume, with its grid geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct BSpline {
    dims: [usize; 3],
    spacing: [f64; 3],
    /// 1 / spacing: `value` locates a point by a product, not a division.
    per_spacing: [f64; 3],
    coefficients: Vec<f32>,
}

/// Checks what the spline needs of a volume: dims ≥ 1 matching the data, finite spacing
/// > 0 and finite samples (one NaN would spread along every line through it).
pub fn check_volume(volume: &CubicVolume) -> Result<(), VolumeError> {
    check_shape(volume)?;
    let dims = volume.dims;
    // A branch-free scan first (it vectorises); the position only when something is wrong.
    if !all_finite(&volume.data) {
        let i = volume.data.iter().position(|v| !v.is_finite()).unwrap_or(0);
        return Err(non_finite(&volume.data, dims, i));
    }
    Ok(())
}

/// The error of the non-finite sample at linear index `i` of an x-fastest grid.
fn non_finite(data: &[f32], dims: [usize; 3], i: usize) -> VolumeError {
    let (x, rest) = (i % dims[0], i / dims[0]);
    VolumeError::NonFiniteSample {
        at: [x, rest % dims[1], rest / dims[1]],
        value: data[i],
    }
}

/// `check_volume` but for the samples' finiteness, which the prefilter checks slab by
/// slab as it reads them.
fn check_shape(volume: &CubicVolume) -> Result<(), VolumeError> {
    let dims = volume.dims;
    let count = dims.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d));
    if dims.contains(&0) || count != Some(volume.data.len()) {
        return Err(VolumeError::ShapeMismatch {
            dims,
            found: volume.data.len(),
        });
    }
    if volume.spacing.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(VolumeError::Invalid(format!(
            "spacing must be three finite numbers > 0, got {:?}",
            volume.spacing
        )));
    }
    Ok(())
}

/// Prefilters `data` (samples of a grid of `dims`) into coefficients, refusing the first
/// non-finite sample (`data` is then partly filtered).
fn prefilter_finite(
    data: &mut [f32],
    dims: [usize; 3],
    cancel: Cancel<'_>,
) -> Result<(), VolumeError> {
    match prefilter::prefilter(data, dims, cancel) {
        Ok(()) => Ok(()),
        Err(prefilter::Refused::Cancelled(c)) => Err(c.into()),
        Err(prefilter::Refused::NonFinite(i)) => Err(non_finite(data, dims, i)),
    }
}

impl BSpline {
    /// The spline through every sample of `volume` (checked with `check_volume`).
    pub fn interpolate(volume: &CubicVolume) -> Result<BSpline, VolumeError> {
        BSpline::interpolate_with(volume, Cancel::NEVER)
    }

    /// `interpolate`, asking `cancel` between the prefilter's passes.
    pub fn interpolate_with(
        volume: &CubicVolume,
        cancel: Cancel<'_>,
    ) -> Result<BSpline, VolumeError> {
        check_shape(volume)?;
        let mut coefficients = volume.data.clone();
        prefilter_finite(&mut coefficients, volume.dims, cancel)?;
        Ok(BSpline {
            dims: volume.dims,
            spacing: volume.spacing,
            per_spacing: volume.spacing.map(|s| 1.0 / s),
            coefficients,
        })
    }

    /// `interpolate_with` of a volume nothing reads afterwards: the coefficients are
    /// computed in its samples' own buffer, so the two are never held at once. The same
    /// coefficients as `interpolate_with`; on an error the samples are gone.
    pub fn interpolate_owned(
        volume: CubicVolume,
        cancel: Cancel<'_>,
    ) -> Result<BSpline, VolumeError> {
        check_shape(&volume)?;
        let CubicVolume {
            dims,
            spacing,
            data: mut coefficients,
            ..
        } = volume;
        prefilter_finite(&mut coefficients, dims, cancel)?;
        Ok(BSpline {
            dims,
            spacing,
            per_spacing: spacing.map(|s| 1.0 / s),
            coefficients,
        })
    }

    /// `interpolate_owned` when `volume` has no other holder; otherwise `interpolate_with`
    /// on a copy, so whoever else holds it (a cache) keeps its samples unchanged.
    pub fn interpolate_shared(
        volume: Arc<CubicVolume>,
        cancel: Cancel<'_>,
    ) -> Result<BSpline, VolumeError> {
        match Arc::try_unwrap(volume) {
            Ok(only) => BSpline::interpolate_owned(only, cancel),
            Err(shared) => BSpline::interpolate_with(&shared, cancel),
        }
    }

    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The world box [0, (n−1)·s] per axis, as `CubicVolume::world_max` of its samples.
    pub fn world_max(&self) -> [f64; 3] {
        [0, 1, 2].map(|a| (self.dims[a].saturating_sub(1)) as f64 * self.spacing[a])
    }

    pub fn spacing(&self) -> [f64; 3] {
        self.spacing
    }

    /// Coefficients, x fastest, as the input samples.
    pub fn coefficients(&self) -> &[f32] {
        &self.coefficients
    }

    /// Bytes of coefficient storage.
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(self.coefficients.as_slice())
    }

    /// The tap of world coordinate `x` on axis `a`, clamped to the box: outside it the
    /// derivative weights are 0 (see the module notes).
    pub(crate) fn axis_tap(&self, a: usize, x: f64) -> Tap {
        let u = x / self.spacing[a];
        let outside = u < 0.0 || u > (self.dims[a] - 1) as f64;
        let scale = if outside { 0.0 } else { 1.0 / self.spacing[a] };
        Tap::new(u, self.dims[a], scale)
    }

    /// The cell i and fraction t of world coordinate `x` on axis `a`, clamped to the box:
    /// the one place `value` and `cell_of` locate a point, so they agree on its cell.
    #[inline]
    fn locate_axis(&self, a: usize, x: f64) -> (i64, f64) {
        locate(x * self.per_spacing[a], self.dims[a])
    }

    /// The four coefficient indices (mirrored at the box's faces) of cell i on axis `a`.
    #[inline]
    fn cell_indices(&self, a: usize, i: i64) -> [usize; 4] {
        let n = self.dims[a];
        if i >= 1 && i + 2 < n as i64 {
            let i = i as usize;
            [i - 1, i, i + 1, i + 2]
        } else {
            [0, 1, 2, 3].map(|q| mirror(i - 1 + q as i64, n))
        }
    }

    /// The spline's value at world position `w`; NaN for a NaN position. Σ over the 4×4×4
    /// neighbourhood of c · wx·wy·wz: each row of four x taps in f32 lanes weighted by
    /// wy·wz (the march evaluates this a dozen times a ray), the four lanes summed in f64;
    /// it agrees with the exact spline to ~1e-6 of the largest coefficient it reads.
    pub fn value(&self, w: [f64; 3]) -> f64 {
        let (ix, tx) = self.locate_axis(0, w[0]);
        let (iy, ty) = self.locate_axis(1, w[1]);
        let (iz, tz) = self.locate_axis(2, w[2]);
        let (wx, wy, wz) = (weights_f32(tx), weights_f32(ty), weights_f32(tz));
        let [nx, ny, _] = self.dims;
        let plane = nx * ny;
        let mut lanes = [0.0f32; 4];
        if let Some(base) = self.interior_base([ix, iy, iz]) {
            // No folding: every row is four consecutive coefficients, one vector.
            for (q, &fz) in wz.iter().enumerate() {
                for (r, &fy) in wy.iter().enumerate() {
                    let f = fz * fy;
                    let start = base + q * plane + r * nx;
                    let row = &self.coefficients[start..start + 4];
                    for s in 0..4 {
                        lanes[s] += f * row[s];
                    }
                }
            }
        } else {
            let jx = self.cell_indices(0, ix);
            let jy = self.cell_indices(1, iy);
            let jz = self.cell_indices(2, iz);
            for q in 0..4 {
                for r in 0..4 {
                    let f = wz[q] * wy[r];
                    let row = &self.coefficients[jz[q] * plane + jy[r] * nx..];
                    let c = [row[jx[0]], row[jx[1]], row[jx[2]], row[jx[3]]];
                    for s in 0..4 {
                        lanes[s] += f * c[s];
                    }
                }
            }
        }
        (wx[0] as f64 * lanes[0] as f64 + wx[1] as f64 * lanes[1] as f64)
            + (wx[2] as f64 * lanes[2] as f64 + wx[3] as f64 * lanes[3] as f64)
    }

    /// The index of the first coefficient cell i reads when no axis folds at the faces
    /// (1 ≤ i and i + 2 < n on each axis), None otherwise.
    #[inline]
    fn interior_base(&self, i: [i64; 3]) -> Option<usize> {
        let [nx, ny, nz] = self.dims.map(|n| n as i64);
        let inside = |i: i64, n: i64| i >= 1 && i + 2 < n;
        (inside(i[0], nx) && inside(i[1], ny) && inside(i[2], nz))
            .then(|| (((i[2] - 1) * ny + (i[1] - 1)) * nx + (i[0] - 1)) as usize)
    }

    /// The cells of the spline's box: on each (an interval between two samples per axis,
    /// or the single sample of a one-sample axis) it is one tensor cubic polynomial.
    pub fn cells(&self) -> [usize; 3] {
        self.dims.map(|n| n.saturating_sub(1).max(1))
    }

    /// The cell whose polynomial `value` evaluates at world position `w` (clamped to the
    /// box as `value` clamps it; a NaN coordinate gives cell 0 on its axis).
    #[inline]
    pub fn cell_of(&self, w: [f64; 3]) -> [usize; 3] {
        [
            self.locate_axis(0, w[0]).0 as usize,
            self.locate_axis(1, w[1]).0 as usize,
            self.locate_axis(2, w[2]).0 as usize,
        ]
    }

    /// An upper bound of every value `value` returns in `cell` (`cells`): the greatest of
    /// the polynomial's Bézier coefficients on the cell (the convex hull property),
    /// bounded separably, along z and y in lanes of the four x taps and then along x,
    /// widened by the rounding of `value` and of these f32 sums.
    pub fn cell_ceiling(&self, cell: [usize; 3]) -> f64 {
        let jx = self.cell_indices(0, cell[0] as i64);
        let jy = self.cell_indices(1, cell[1] as i64);
        let jz = self.cell_indices(2, cell[2] as i64);
        let [nx, ny, _] = self.dims;
        let mut largest = [0.0f32; 4];
        let along_z: [[f32; 4]; 4] = std::array::from_fn(|r| {
            let c: [[f32; 4]; 4] = std::array::from_fn(|q| {
                let row = &self.coefficients[(jz[q] * ny + jy[r]) * nx..];
                jx.map(|j| row[j])
            });
            for row in &c {
                for (l, v) in largest.iter_mut().zip(row) {
                    *l = if v.abs() > *l { v.abs() } else { *l };
                }
            }
            bezier_max([&c[0], &c[1], &c[2], &c[3]])
        });
        let along_y = bezier_max([&along_z[0], &along_z[1], &along_z[2], &along_z[3]]);
        let ceiling = bezier_max([&[along_y[0]], &[along_y[1]], &[along_y[2]], &[along_y[3]]]);
        // `value` rounds its weights and lanes to f32, and these sums round too: a few
        // 1e-7 of the largest coefficient each, widened tenfold.
        let largest = largest
            .iter()
            .fold(0.0f32, |m, &l| if l > m { l } else { m });
        f64::from(ceiling[0]) + 2e-5 * f64::from(largest)
    }

    /// Value and gradient (world units: d/dx of the world coordinate) at world position `w`.
    /// One pass over the 4×4×4 coefficients: each row of four is read once and feeds the
    /// value and all three derivatives (the surface's gradient estimator calls this a few
    /// times per band cell).
    pub fn value_and_gradient(&self, w: [f64; 3]) -> (f64, [f64; 3]) {
        let (jx, wx, dx) = self.gradient_axis(0, w[0]);
        let (jy, wy, dy) = self.gradient_axis(1, w[1]);
        let (jz, wz, dz) = self.gradient_axis(2, w[2]);
        let [nx, ny, _] = self.dims;
        let plane = nx * ny;
        // Per x tap, in f32 lanes: Σ c·wy·wz (for the value and ∂x), Σ c·dy·wz (∂y) and
        // Σ c·wy·dz (∂z); the lanes are then weighted by the x weights and summed in f64.
        let (mut a, mut b, mut c) = ([0.0f32; 4], [0.0f32; 4], [0.0f32; 4]);
        let consecutive = jx[3] == jx[0] + 3;
        for q in 0..4 {
            for r in 0..4 {
                let (fa, fb, fc) = (wz[q] * wy[r], wz[q] * dy[r], dz[q] * wy[r]);
                let start = jz[q] * plane + jy[r] * nx;
                let row = if consecutive {
                    let row = &self.coefficients[start + jx[0]..start + jx[0] + 4];
                    [row[0], row[1], row[2], row[3]]
                } else {
                    let row = &self.coefficients[start..];
                    [row[jx[0]], row[jx[1]], row[jx[2]], row[jx[3]]]
                };
                for s in 0..4 {
                    a[s] += fa * row[s];
                    b[s] += fb * row[s];
                    c[s] += fc * row[s];
                }
            }
        }
        let dot = |w: [f32; 4], l: [f32; 4]| {
            (w[0] as f64 * l[0] as f64 + w[1] as f64 * l[1] as f64)
                + (w[2] as f64 * l[2] as f64 + w[3] as f64 * l[3] as f64)
        };
        (dot(wx, a), [dot(dx, a), dot(wx, b), dot(wx, c)])
    }

    /// The coefficient indices, value weights and world-unit derivative weights of world
    /// coordinate `x` on axis `a`: `axis_tap`'s without the cell, located as `value` locates.
    #[inline]
    fn gradient_axis(&self, a: usize, x: f64) -> ([usize; 4], [f32; 4], [f32; 4]) {
        let u = x * self.per_spacing[a];
        let n = self.dims[a];
        let outside = u < 0.0 || u > (n - 1) as f64;
        let scale = if outside { 0.0 } else { self.per_spacing[a] };
        let (i, t) = locate(u, n);
        let (w, d) = (weights(t), derivative_weights(t));
        (
            self.cell_indices(a, i),
            [w[0] as f32, w[1] as f32, w[2] as f32, w[3] as f32],
            [
                (d[0] * scale) as f32,
                (d[1] * scale) as f32,
                (d[2] * scale) as f32,
                (d[3] * scale) as f32,
            ],
        )
    }
}

/// The value weights of fraction t, as f32.
#[inline]
fn weights_f32(t: f64) -> [f32; 4] {
    let w = weights(t);
    [w[0] as f32, w[1] as f32, w[2] as f32, w[3] as f32]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn volume(dims: [usize; 3], spacing: [f64; 3], f: impl Fn([f64; 3]) -> f64) -> CubicVolume {
        let mut data = Vec::new();
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let w = [
                        i as f64 * spacing[0],
                        j as f64 * spacing[1],
                        k as f64 * spacing[2],
                    ];
                    data.push(f(w) as f32);
                }
            }
        }
        CubicVolume::new(dims, spacing, data)
    }

    #[test]
    fn a_cancelled_check_stops_the_prefilter_and_a_silent_one_changes_nothing() {
        let v = volume([9, 8, 7], [1.0; 3], |w| {
            (w[0] * 0.3).sin() + w[1] * w[2] * 0.01
        });
        let calls = std::sync::atomic::AtomicUsize::new(0);
        let second_pass_cancels = || calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed) < 1;
        let err = BSpline::interpolate_with(&v, Cancel::new(&second_pass_cancels)).unwrap_err();
        assert!(matches!(err, VolumeError::Cancelled(_)), "{err:?}");
        assert_eq!(calls.into_inner(), 2);
        let always = || true;
        let checked = BSpline::interpolate_with(&v, Cancel::new(&always)).unwrap();
        assert_eq!(
            checked.coefficients,
            BSpline::interpolate(&v).unwrap().coefficients
        );
    }

    #[test]
    fn coefficients_in_the_samples_buffer_are_those_of_a_copy() {
        let v = volume([11, 9, 7], [0.5, 1.0, 2.0], |w| {
            ((w[0] * 3.1 + w[1] * 1.7 + w[2]).sin() * 50.0).round()
        });
        let copied = BSpline::interpolate(&v).unwrap();
        let samples = v.data.clone();
        let owned = BSpline::interpolate_owned(v.clone(), Cancel::NEVER).unwrap();
        assert_eq!(owned, copied);
        // A sole holder gives its buffer; a shared volume is copied and left as it was.
        let only = Arc::new(v.clone());
        let buffer = only.data.as_ptr();
        let spline = BSpline::interpolate_shared(only, Cancel::NEVER).unwrap();
        assert_eq!(spline.coefficients().as_ptr(), buffer);
        assert_eq!(spline, copied);
        let shared = Arc::new(v);
        let kept = shared.clone();
        let spline = BSpline::interpolate_shared(shared, Cancel::NEVER).unwrap();
        assert_eq!(spline, copied);
        assert_ne!(spline.coefficients().as_ptr(), kept.data.as_ptr());
        assert_eq!(kept.data, samples);
        assert_eq!(copied.world_max(), kept.world_max());
    }

    /// Integer samples of a sine across the axes, amplitude 50: rough at the scale of a cell.
    fn rough_volume(dims: [usize; 3], spacing: [f64; 3]) -> CubicVolume {
        volume(dims, spacing, |w| {
            ((w[0] * 3.1 + w[1] * 1.7 + w[2]).sin() * 50.0).round()
        })
    }

    #[test]
    fn passes_through_the_samples_of_a_rough_volume() {
        let (dims, spacing) = ([9, 7, 5], [0.5, 1.0, 2.0]);
        let v = rough_volume(dims, spacing);
        let s = BSpline::interpolate(&v).unwrap();
        let range = 100.0;
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let w = [
                        i as f64 * spacing[0],
                        j as f64 * spacing[1],
                        k as f64 * spacing[2],
                    ];
                    let err = (s.value(w) - v.at(i, j, k) as f64).abs() / range;
                    assert!(err <= 1e-5, "({i},{j},{k}): relative error {err}");
                }
            }
        }
    }

    #[test]
    fn outside_the_box_is_clamped_with_zero_normal_derivative() {
        let v = volume([6, 6, 6], [1.0; 3], |w| w[0] * w[0] + w[1] - w[2]);
        let s = BSpline::interpolate(&v).unwrap();
        let (inside, g_in) = s.value_and_gradient([5.0, 2.5, 3.0]);
        let (outside, g_out) = s.value_and_gradient([9.0, 2.5, 3.0]);
        assert_eq!(inside, outside);
        assert!(
            g_in[0].abs() < 1e-4,
            "mirror symmetry: zero normal derivative on the face"
        );
        assert_eq!(g_out[0], 0.0);
        assert_eq!(g_in[1], g_out[1]);
        assert!(s.value([f64::NAN, 0.0, 0.0]).is_nan());
    }

    #[test]
    fn cell_ceilings_bound_every_value_in_their_cells() {
        let spacing = [0.5, 1.0, 2.0];
        let s = BSpline::interpolate(&rough_volume([7, 6, 5], spacing)).unwrap();
        assert_eq!(s.cells(), [6, 5, 4]);
        let mut tightest = f64::INFINITY;
        for k in 0..4 {
            for j in 0..5 {
                for i in 0..6 {
                    let ceiling = s.cell_ceiling([i, j, k]);
                    let (mut vmin, mut vmax) = (f64::INFINITY, f64::NEG_INFINITY);
                    for q in 0..125 {
                        // Five points per axis, both faces of the cell included.
                        let f = [q % 5, (q / 5) % 5, q / 25].map(|d| d as f64 / 4.0);
                        let w = [i, j, k].map(|c| c as f64);
                        let x = [0, 1, 2].map(|a| (w[a] + f[a]) * spacing[a]);
                        let inner = f.iter().all(|&f| f < 1.0);
                        assert!(!inner || s.cell_of(x) == [i, j, k], "{x:?}");
                        // A point on a far face belongs to the next cell as well.
                        let ceiling = if inner {
                            ceiling
                        } else {
                            s.cell_ceiling(s.cell_of(x))
                        };
                        let value = s.value(x);
                        assert!(value <= ceiling, "{value} {ceiling}");
                        (vmin, vmax) = (vmin.min(value), vmax.max(value));
                    }
                    tightest = tightest.min((ceiling - vmin) / (vmax - vmin).max(1e-9));
                }
            }
        }
        // The hull is a bound, not the greatest of the coefficients.
        assert!(tightest < 2.0, "{tightest}");
        // Outside the box a point lies in the nearest cell, whose ceiling bounds it.
        let far = [-4.0, 2.5, 30.0];
        assert_eq!(s.cell_of(far), [0, 2, 3]);
        assert!(s.value(far) <= s.cell_ceiling(s.cell_of(far)));
    }

    #[test]
    fn bad_volumes_are_refused() {
        let ok = CubicVolume::new([2, 2, 2], [1.0; 3], vec![0.0; 8]);
        let mut short = ok.clone();
        short.data.pop();
        assert!(matches!(
            BSpline::interpolate(&short),
            Err(VolumeError::ShapeMismatch { .. })
        ));
        let mut zero = ok.clone();
        zero.dims = [0, 2, 2];
        zero.data.clear();
        assert!(matches!(
            BSpline::interpolate(&zero),
            Err(VolumeError::ShapeMismatch { .. })
        ));
        let mut nan = ok.clone();
        nan.data[5] = f32::NAN;
        let err = BSpline::interpolate(&nan).unwrap_err();
        assert!(
            matches!(err, VolumeError::NonFiniteSample { at: [1, 0, 1], .. }),
            "{err}"
        );
        // The first in x-fastest order of several, whichever slab is filtered first.
        let mut many = CubicVolume::new([3, 2, 9], [1.0; 3], vec![1.0; 54]);
        many.data[6 * 8 + 1] = f32::INFINITY;
        many.data[6 * 3 + 4] = f32::NAN;
        many.data[6 * 3 + 5] = f32::NAN;
        let err = BSpline::interpolate_owned(many, Cancel::NEVER).unwrap_err();
        assert!(
            matches!(err, VolumeError::NonFiniteSample { at: [1, 1, 3], .. }),
            "{err}"
        );
        let mut flat = ok;
        flat.spacing[1] = 0.0;
        assert!(matches!(
            BSpline::interpolate(&flat),
            Err(VolumeError::Invalid(_))
        ));
    }
}
