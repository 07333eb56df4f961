//! The coset-sum interpolating cubic B-spline of a lattice volume (see the module notes).

use crate::lattice::{Lattice, LatticeLayout};
use crate::volume::{Cancel, LatticeVolume, VolumeError};

use super::axis::AxisTaps;
use super::build::{solve, SolveOptions, SolveReport};

/// One coset of the spline: where its (padded) coefficients are and which line per axis
/// it uses.
#[derive(Debug, Clone, Copy, PartialEq)]
struct CosetLines {
    base: usize,
    dims: [usize; 3],
    /// Per axis, 0 for a coset whose first point is on the box's low face, 1 for one a
    /// lattice unit inside it.
    line: [usize; 3],
}

/// Σ over the lattice's cosets and their points q of c[q]·β³((x − q)/a) per axis, with
/// c solved so that the sum passes through every sample (see the module notes).
#[derive(Debug, Clone, PartialEq)]
pub struct LatticeSpline {
    lattice: Lattice,
    layout: LatticeLayout,
    /// Per live coset, its coefficients padded by the ghosts, x fastest.
    coefficients: Vec<f32>,
    cosets: Vec<CosetLines>,
    /// Per axis and per `CosetLines::line`: the lattice coordinate of the padded line's
    /// first coefficient and its length.
    lines: [[(f64, usize); 2]; 3],
    /// Lines per axis: the coset stride (1 for CC, 2 for BCC and FCC).
    stride: usize,
    report: SolveReport,
}

impl LatticeSpline {
    /// The spline through every sample of `volume`, solved with the default options.
    pub fn interpolate(volume: &LatticeVolume) -> Result<LatticeSpline, VolumeError> {
        LatticeSpline::interpolate_with(volume, SolveOptions::default(), Cancel::NEVER)
    }

    /// The spline through every sample of `volume` (samples must be finite), solved by
    /// conjugate gradients as `options` say, asking `cancel` once per iteration (a
    /// cancelled solve ends with `VolumeError::Cancelled`).
    pub fn interpolate_with(
        volume: &LatticeVolume,
        options: SolveOptions,
        cancel: Cancel<'_>,
    ) -> Result<LatticeSpline, VolumeError> {
        let solved = solve(volume, options, cancel)?;
        let layout = volume.grid.layout().clone();
        let lo = layout.lo();
        let mut lines = [[(0.0, 0); 2]; 3];
        let mut cosets = Vec::with_capacity(solved.cosets.len());
        for (c, p) in &solved.cosets {
            let line = [0, 1, 2].map(|a| (c.first[a] - lo[a]) as usize);
            for a in 0..3 {
                lines[a][line[a]] = (p.first[a] as f64, p.dims[a]);
            }
            cosets.push(CosetLines {
                base: p.base,
                dims: p.dims,
                line,
            });
        }
        Ok(LatticeSpline {
            lattice: volume.lattice,
            stride: layout.kind().coset_stride() as usize,
            layout,
            coefficients: solved.coefficients,
            cosets,
            lines,
            report: solved.report,
        })
    }

    pub fn lattice(&self) -> &Lattice {
        &self.lattice
    }

    pub fn layout(&self) -> &LatticeLayout {
        &self.layout
    }

    /// Coefficients: per coset with at least one point, in the layout's order, its
    /// points' and two ghosts past them per side and axis, x fastest.
    pub fn coefficients(&self) -> &[f32] {
        &self.coefficients
    }

    /// Bytes of coefficient storage.
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(self.coefficients.as_slice())
    }

    pub fn report(&self) -> SolveReport {
        self.report
    }

    /// Coefficients read by one evaluation: 4×4×4 per coset (64, 128, 256).
    pub fn taps_per_evaluation(&self) -> usize {
        64 * self.cosets.len()
    }

    /// The spline's value at world position `w`: 0 four cube sides or more outside the
    /// box, NaN for a NaN position.
    pub fn value(&self, w: [f64; 3]) -> f64 {
        self.gather::<false>(w).0
    }

    /// Value and gradient (world units) at world position `w`.
    pub fn value_and_gradient(&self, w: [f64; 3]) -> (f64, [f64; 3]) {
        self.gather::<true>(w)
    }

    #[inline(always)]
    fn gather<const GRADIENT: bool>(&self, w: [f64; 3]) -> (f64, [f64; 3]) {
        let u = self.lattice.to_lattice(w);
        let stride = self.stride as f64;
        let to_world = 1.0 / self.lattice.spacing();
        let mut taps = [[AxisTaps::new(0.0, 0, 0.0); 2]; 3];
        for a in 0..3 {
            for (tap, &(first, n)) in taps[a].iter_mut().zip(&self.lines[a]).take(self.stride) {
                *tap = AxisTaps::new((u[a] - first) / stride, n, to_world);
            }
        }
        let (mut v, mut g) = (0.0f64, [0.0f64; 3]);
        for coset in &self.cosets {
            let [tx, ty, tz] = [0, 1, 2].map(|a| &taps[a][coset.line[a]]);
            let [nx, ny, nz] = coset.dims;
            let c = &self.coefficients[coset.base..coset.base + nx * ny * nz];
            for q in 0..4 {
                let plane = tz.index[q] * ny;
                for r in 0..4 {
                    let row = &c[(plane + ty.index[r]) * nx..][..nx];
                    let cx = tx.index.map(|i| row[i] as f64);
                    let line =
                        tx.w[0] * cx[0] + tx.w[1] * cx[1] + tx.w[2] * cx[2] + tx.w[3] * cx[3];
                    v += tz.w[q] * ty.w[r] * line;
                    if GRADIENT {
                        let dline = tx.dw[0] * cx[0]
                            + tx.dw[1] * cx[1]
                            + tx.dw[2] * cx[2]
                            + tx.dw[3] * cx[3];
                        g[0] += tz.w[q] * ty.w[r] * dline;
                        g[1] += tz.w[q] * ty.dw[r] * line;
                        g[2] += tz.dw[q] * ty.w[r] * line;
                    }
                }
            }
        }
        (v, g)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{
        box_volume, depth_in_box, point_inside, volume, worst_gradient_error, Rng,
    };
    use super::*;
    use crate::lattice::{LatticeGrid, LatticeKind};
    use crate::volume::bspline::BSpline;
    use crate::volume::test_support::CancelAfter;
    use crate::volume::CubicVolume;

    fn linear(w: [f64; 3]) -> f64 {
        0.3 + 0.2 * w[0] - 0.1 * w[1] + 0.05 * w[2]
    }

    fn quadratic(w: [f64; 3]) -> f64 {
        0.02 * (w[0] - 3.0) * (w[1] - 1.0) + 0.01 * w[2] * w[2] + 0.015 * w[0] * w[0]
    }

    fn cubic(w: [f64; 3]) -> f64 {
        0.001 * w[0] * w[1] * w[2] + 0.0005 * w[0].powi(3) - 0.0008 * w[1] * w[1] * w[2]
    }

    fn smooth(w: [f64; 3]) -> f64 {
        (0.5 * w[0] + 0.3 * w[1]).sin() * (0.4 * w[2]).cos() + 0.1 * w[0]
    }

    /// Max |spline − f| over `count` random points at least `margin` cube sides inside.
    fn max_error(kind: LatticeKind, f: fn([f64; 3]) -> f64, margin: f64, count: usize) -> f64 {
        let v = box_volume(kind, 10, f);
        let s = LatticeSpline::interpolate(&v).unwrap();
        assert!(s.report().converged, "{kind:?}: {:?}", s.report());
        let mut rng = Rng(3);
        (0..count).fold(0.0, |m, _| {
            let w = point_inside(&mut rng, &v, margin);
            m.max((s.value(w) - f(w)).abs())
        })
    }

    #[test]
    fn interpolates_random_samples_on_every_lattice() {
        // Max error over the samples / value range: measured 4.7e-8 (CC), 8.1e-7 (BCC),
        // 3.8e-6 (FCC, whose coefficients reach 10³ × the samples, so f32 rounding
        // shows). Odd and even extents and a box off the origin: cosets of unequal dims.
        for (kind, extent, bound) in [
            (LatticeKind::Cc, [6, 7, 8], 1.5e-7),
            (LatticeKind::Bcc, [12, 13, 14], 2.5e-6),
            (LatticeKind::Fcc, [9, 10, 11], 1.2e-5),
        ] {
            let lo = [-3, 2, 1];
            let hi = [0, 1, 2].map(|a| lo[a] + extent[a]);
            let shape = volume(kind, 0.9, [1.0, 0.5, -2.0], lo, hi, |_| 0.0);
            let mut rng = Rng(kind as u64 + 11);
            let data: Vec<f32> = (0..shape.grid.layout().len())
                .map(|_| rng.uniform(-1.0, 1.0) as f32)
                .collect();
            let grid = LatticeGrid::from_vec(shape.grid.layout().clone(), data).unwrap();
            let v = LatticeVolume {
                lattice: shape.lattice,
                grid,
            };
            let s = LatticeSpline::interpolate(&v).unwrap();
            assert!(s.report().converged, "{kind:?}: {:?}", s.report());
            let layout = v.grid.layout();
            let worst = (0..layout.len()).fold(0.0f64, |m, i| {
                let w = v.lattice.point_to_world(layout.point(i));
                m.max((s.value(w) - v.grid.data()[i] as f64).abs())
            });
            assert!(worst / 2.0 <= bound, "{kind:?}: max error {worst}");
            // The report measures the same error through the separable operator.
            assert!(
                (s.report().max_sample_error - worst).abs() <= 1e-9,
                "{kind:?}"
            );
        }
    }

    #[test]
    fn reproduces_linear_functions_everywhere_in_the_box() {
        // Measured up to the faces: 5.5e-8 (CC), 6.4e-8 (BCC), 1.0e-7 (FCC) for values
        // up to 3.4, the f32 rounding of the coefficients.
        for (kind, bound) in [
            (LatticeKind::Cc, 1.5e-7),
            (LatticeKind::Bcc, 1.8e-7),
            (LatticeKind::Fcc, 3e-7),
        ] {
            let e = max_error(kind, linear, 0.0, 4000);
            assert!(e <= bound, "{kind:?}: {e}");
        }
    }

    #[test]
    fn quadratics_and_cubics_within_measured_bounds() {
        // Max errors at least 2 and 4 cube sides inside a box of 10, values up to ~3:
        // the ghosts reproduce only linear functions, and the difference decays inwards.
        for (kind, quadratic_bounds, cubic_bounds) in [
            (LatticeKind::Cc, [6e-4, 3.5e-5], [6e-4, 4e-5]),
            (LatticeKind::Bcc, [8e-4, 2.5e-4], [9e-4, 2.5e-4]),
            (LatticeKind::Fcc, [9e-5, 1.8e-5], [7e-5, 7e-6]),
        ] {
            for (margin, q, c) in [
                (2.0, quadratic_bounds[0], cubic_bounds[0]),
                (4.0, quadratic_bounds[1], cubic_bounds[1]),
            ] {
                let eq = max_error(kind, quadratic, margin, 2000);
                let ec = max_error(kind, cubic, margin, 2000);
                assert!(eq <= q, "{kind:?} quadratic at {margin}: {eq}");
                assert!(ec <= c, "{kind:?} cubic at {margin}: {ec}");
            }
        }
    }

    #[test]
    fn gradient_matches_central_differences() {
        // Measured |∇ − central difference (h = 1e-4)|: 6.0e-10 (CC), 3.4e-9 (BCC), 3.5e-9
        // (FCC), the differences' own truncation error.
        for (kind, bound) in [
            (LatticeKind::Cc, 1.8e-9),
            (LatticeKind::Bcc, 1e-8),
            (LatticeKind::Fcc, 1e-8),
        ] {
            let v = box_volume(kind, 8, smooth);
            let s = LatticeSpline::interpolate(&v).unwrap();
            // Points up to a cube side outside the box too: the ghosts' region.
            let worst =
                worst_gradient_error(&v, |w| s.value(w), |w| s.value_and_gradient(w), 1e-4, false);
            assert!(worst <= bound, "{kind:?}: {worst}");
        }
    }

    #[test]
    fn outside_the_box_is_finite_and_fades_to_zero() {
        for kind in LatticeKind::ALL {
            let v = box_volume(kind, 6, smooth);
            let s = LatticeSpline::interpolate(&v).unwrap();
            let a = v.lattice.spacing();
            let lo = v.lattice.point_to_world([0; 3]);
            let hi = v.lattice.point_to_world(v.grid.layout().hi());
            let mid = [0, 1, 2].map(|i| 0.5 * (lo[i] + hi[i]));
            for d in [0.5, 1.0, 2.0, 3.0, 3.9] {
                for p in [
                    [lo[0] - d * a, mid[1], mid[2]],
                    [mid[0], hi[1] + d * a, hi[2] + d * a],
                ] {
                    let (value, g) = s.value_and_gradient(p);
                    assert!(
                        value.is_finite() && g.iter().all(|c| c.is_finite()),
                        "{kind:?} {p:?}"
                    );
                }
            }
            for p in [
                [lo[0] - 4.0 * a, mid[1], mid[2]],
                [mid[0], mid[1], hi[2] + 4.0 * a],
                [1e300, 0.0, 0.0],
                [f64::NEG_INFINITY, mid[1], mid[2]],
            ] {
                assert_eq!(s.value_and_gradient(p), (0.0, [0.0; 3]), "{kind:?} {p:?}");
            }
            assert!(s.value([f64::NAN, mid[1], mid[2]]).is_nan());
        }
    }

    #[test]
    fn cc_agrees_with_the_cubic_bspline_away_from_the_faces() {
        let v = volume(LatticeKind::Cc, 1.0, [0.0; 3], [0; 3], [14; 3], smooth);
        let s = LatticeSpline::interpolate(&v).unwrap();
        let cubic = CubicVolume::new([15; 3], [1.0; 3], v.grid.data().to_vec());
        let b = BSpline::interpolate(&cubic).unwrap();
        let mut rng = Rng(9);
        let mut by_depth = [0.0f64; 3];
        for _ in 0..4000 {
            let w = point_inside(&mut rng, &v, 1.0);
            let d = (((depth_in_box(&v, w) - 1.0) / 2.0).floor() as usize).min(2);
            let (sv, sg) = s.value_and_gradient(w);
            let (bv, bg) = b.value_and_gradient(w);
            let e = (0..3).fold((sv - bv).abs(), |m, i| m.max((sg[i] - bg[i]).abs()));
            by_depth[d] = by_depth[d].max(e);
        }
        // The two differ in their boundaries only (point reflection against mirroring),
        // and that difference decays by 0.268 (the B-spline filter's pole) per cube side:
        // measured 0.12, 1.0e-2 and 6.7e-4 from 1, 3 and 5 cube sides inside on.
        assert!(by_depth[2] <= 2e-3, "{by_depth:?}");
        assert!(
            by_depth[1] <= 0.1 * by_depth[0] && by_depth[2] <= 0.1 * by_depth[1],
            "{by_depth:?}"
        );
    }

    #[test]
    fn tiny_boxes_with_empty_cosets_interpolate() {
        for (kind, hi) in [
            (LatticeKind::Cc, [0, 0, 0]),
            (LatticeKind::Bcc, [0, 0, 0]),
            (LatticeKind::Bcc, [1, 1, 1]),
            (LatticeKind::Fcc, [1, 1, 0]),
            (LatticeKind::Fcc, [2, 1, 1]),
        ] {
            let v = volume(kind, 1.0, [0.0; 3], [0; 3], hi, |w| 1.0 + w[0] - 2.0 * w[1]);
            let s = LatticeSpline::interpolate(&v).unwrap();
            let layout = v.grid.layout();
            for i in 0..layout.len() {
                let w = v.lattice.point_to_world(layout.point(i));
                let e = (s.value(w) - v.grid.data()[i] as f64).abs();
                assert!(
                    e < 1e-5,
                    "{kind:?} {hi:?} point {:?}: error {e}",
                    layout.point(i)
                );
            }
        }
    }

    #[test]
    fn refuses_non_finite_samples_and_a_bad_tolerance() {
        let mut v = volume(LatticeKind::Fcc, 1.0, [0.0; 3], [0; 3], [5; 3], smooth);
        let c = v.grid.layout().cosets()[2];
        let mut data = v.grid.data().to_vec();
        data[c.base + 1] = f32::INFINITY;
        v.grid = LatticeGrid::from_vec(v.grid.layout().clone(), data).expect("same layout");
        let err = LatticeSpline::interpolate(&v).unwrap_err();
        assert!(
            matches!(
                err,
                VolumeError::LatticeNotFinite {
                    coset: 2,
                    index: [1, 0, 0],
                    ..
                }
            ),
            "{err}"
        );
        let v = volume(LatticeKind::Cc, 1.0, [0.0; 3], [0; 3], [3; 3], smooth);
        let bad = SolveOptions {
            tolerance: f64::NAN,
            max_iterations: 10,
        };
        let err = LatticeSpline::interpolate_with(&v, bad, Cancel::NEVER).unwrap_err();
        assert!(err.to_string().contains("tolerance"), "{err}");
    }

    #[test]
    fn taps_and_bytes() {
        for (kind, taps) in [
            (LatticeKind::Cc, 64),
            (LatticeKind::Bcc, 128),
            (LatticeKind::Fcc, 256),
        ] {
            let v = box_volume(kind, 4, smooth);
            let s = LatticeSpline::interpolate(&v).unwrap();
            assert_eq!(s.taps_per_evaluation(), taps);
            // Per coset (d + 4)³ coefficients for d points per axis.
            let padded: usize = v
                .grid
                .layout()
                .cosets()
                .iter()
                .map(|c| c.dims.iter().map(|d| d + 4).product::<usize>())
                .sum();
            assert_eq!(s.bytes(), 4 * padded);
        }
    }

    #[test]
    fn a_cancelled_check_stops_the_solve_and_a_silent_one_changes_nothing() {
        let v = volume(LatticeKind::Fcc, 1.0, [0.0; 3], [0; 3], [12; 3], smooth);
        let options = SolveOptions::default();
        let after = CancelAfter::new(3);
        let keep_going = || after.keep_going();
        let err =
            LatticeSpline::interpolate_with(&v, options, Cancel::new(&keep_going)).unwrap_err();
        assert!(matches!(err, VolumeError::Cancelled(_)), "{err}");
        assert_eq!(after.calls(), 4);
        let never = CancelAfter::new(usize::MAX);
        let keep_going = || never.keep_going();
        let checked = LatticeSpline::interpolate_with(&v, options, Cancel::new(&keep_going));
        let plain = LatticeSpline::interpolate_with(&v, options, Cancel::NEVER).unwrap();
        let checked = checked.unwrap();
        assert_eq!(checked.coefficients(), plain.coefficients());
        assert_eq!(checked.report(), plain.report());
        assert_eq!(never.calls(), plain.report().iterations);
    }
}
