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
pub use kernel::{derivative_weights, locate, mirror, weights, Tap};
pub use prefilter::POLE;
pub use separable::{evaluate_product_grid, ProductGrid};

use super::{Cancel, CubicVolume, VolumeError};

/// Interpolating cubic B-spline coefficients of a volume, with its grid geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct BSpline {
    dims: [usize; 3],
    spacing: [f64; 3],
    coefficients: Vec<f32>,
}

/// Checks what the spline needs of a volume: dims ≥ 1 matching the data, finite spacing
/// > 0 and finite samples (one NaN would spread along every line through it).
pub fn check_volume(volume: &CubicVolume) -> Result<(), VolumeError> {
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
    // A branch-free scan first (it vectorises); the position only when something is wrong.
    let all_finite = volume.data.iter().fold(true, |ok, v| ok & v.is_finite());
    if !all_finite {
        let i = volume.data.iter().position(|v| !v.is_finite()).unwrap_or(0);
        let (x, rest) = (i % dims[0], i / dims[0]);
        return Err(VolumeError::NonFiniteSample {
            at: [x, rest % dims[1], rest / dims[1]],
            value: volume.data[i],
        });
    }
    Ok(())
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
        check_volume(volume)?;
        let mut coefficients = volume.data.clone();
        prefilter::prefilter(&mut coefficients, volume.dims, cancel)?;
        Ok(BSpline {
            dims: volume.dims,
            spacing: volume.spacing,
            coefficients,
        })
    }

    pub fn dims(&self) -> [usize; 3] {
        self.dims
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

    fn taps(&self, w: [f64; 3]) -> [Tap; 3] {
        [0, 1, 2].map(|a| self.axis_tap(a, w[a]))
    }

    /// The four coefficient indices and value weights of world coordinate `x` on axis `a`,
    /// clamped to the box: `axis_tap` without the derivative weights, which the march's
    /// value-only evaluations never read.
    #[inline]
    fn value_tap(&self, a: usize, x: f64) -> ([usize; 4], [f32; 4]) {
        let n = self.dims[a];
        let (i, t) = locate(x / self.spacing[a], n);
        let index = if i >= 1 && i + 2 < n as i64 {
            let i = i as usize;
            [i - 1, i, i + 1, i + 2]
        } else {
            [0, 1, 2, 3].map(|q| mirror(i - 1 + q as i64, n))
        };
        (index, weights(t).map(|x| x as f32))
    }

    /// The spline's value at world position `w`; NaN for a NaN position. Σ over the 4×4×4
    /// neighbourhood of c · wx·wy·wz, in f64.
    pub fn value(&self, w: [f64; 3]) -> f64 {
        let [(ix, wx), (iy, wy), (iz, wz)] = [0, 1, 2].map(|a| self.value_tap(a, w[a]));
        let [nx, ny, _] = self.dims;
        let mut total = 0.0;
        for (kz, &fz) in iz.iter().zip(&wz) {
            for (ky, &fy) in iy.iter().zip(&wy) {
                let row = &self.coefficients[(kz * ny + ky) * nx..];
                let line: f64 = ix
                    .iter()
                    .zip(&wx)
                    .map(|(&kx, &fx)| fx as f64 * row[kx] as f64)
                    .sum();
                total += fz as f64 * fy as f64 * line;
            }
        }
        total
    }

    /// Value and gradient (world units: d/dx of the world coordinate) at world position `w`.
    /// One pass over the 4×4×4 coefficients: each row of four is read once and feeds the
    /// value and all three derivatives (the surface's gradient estimator calls this a few
    /// times per band cell).
    pub fn value_and_gradient(&self, w: [f64; 3]) -> (f64, [f64; 3]) {
        let t = self.taps(w);
        let [nx, ny, _] = self.dims;
        let (mut v, mut gx, mut gy, mut gz) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for q in 0..4 {
            let (kz, wz, dz) = (t[2].index[q], t[2].w[q] as f64, t[2].dw[q] as f64);
            for r in 0..4 {
                let (ky, wy, dy) = (t[1].index[r], t[1].w[r] as f64, t[1].dw[r] as f64);
                let row = &self.coefficients[(kz * ny + ky) * nx..];
                // The four x taps in f32 lanes (a sum of four products loses ~1e-7 of the
                // row's magnitude); the sixteen rows are combined in f64.
                let c = t[0].index.map(|i| row[i]);
                let mut lane = [0.0f32; 4];
                let mut dlane = [0.0f32; 4];
                for s in 0..4 {
                    lane[s] = t[0].w[s] * c[s];
                    dlane[s] = t[0].dw[s] * c[s];
                }
                let line = ((lane[0] + lane[1]) + (lane[2] + lane[3])) as f64;
                let dline = ((dlane[0] + dlane[1]) + (dlane[2] + dlane[3])) as f64;
                v += wz * wy * line;
                gx += wz * wy * dline;
                gy += wz * dy * line;
                gz += dz * wy * line;
            }
        }
        (v, [gx, gy, gz])
    }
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
    fn passes_through_the_samples_of_a_rough_volume() {
        let dims = [9, 7, 5];
        let spacing = [0.5, 1.0, 2.0];
        let v = volume(dims, spacing, |w| {
            ((w[0] * 3.1 + w[1] * 1.7 + w[2]).sin() * 50.0).round()
        });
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
        let mut flat = ok;
        flat.spacing[1] = 0.0;
        assert!(matches!(
            BSpline::interpolate(&flat),
            Err(VolumeError::Invalid(_))
        ));
    }
}
