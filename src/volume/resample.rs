//! Resampling a cubic volume onto a lattice with its interpolating cubic B-spline (the
//! paper, section 6: a 100³ CT resampled onto BCC, doubling the voxels).
//!
//! The lattice is `placement::place_with_density`'s (split into `cube_side` and `place`
//! so the sample count can be checked before anything is allocated). Every coset of its
//! layout is a Cartesian product grid, first + stride·(i, j, k) in lattice units, so each
//! coset is evaluated separably (`bspline::evaluate_product_grid`).

use crate::lattice::{Lattice, LatticeGrid, LatticeKind, LatticeLayout};

use super::bspline::{check_volume, evaluate_product_grid, BSpline, ProductGrid};
use super::placement::{cube_side, place, Placement};
use super::{Cancel, CubicVolume, LatticeVolume, VolumeError};

/// The most samples a resampling may produce (4 GiB of f32 values).
pub const MAX_RESAMPLED_SAMPLES: usize = 1 << 30;

/// Why `resample` did not interpolate: CC at density 1 over isotropic spacing is the input
/// grid itself.
pub const SKIP_COINCIDENT: &str =
    "cc at density 1 with isotropic spacing coincides with the input grid: samples copied";
/// As `SKIP_COINCIDENT`, when a gradient was asked for: it still comes from the spline.
pub const SKIP_COINCIDENT_GRADIENT: &str =
    "cc at density 1 with isotropic spacing coincides with the input grid: samples copied, \
     gradient from the spline";

/// Relative tolerance for "density 1" and "isotropic" (spacings read from file headers
/// often differ in the last bits).
const COINCIDENCE_TOLERANCE: f64 = 1e-9;

/// A volume resampled onto a lattice.
#[derive(Debug, Clone, PartialEq)]
pub struct Resampled {
    pub volume: LatticeVolume,
    /// The spline's gradient in world units at every lattice point, when asked for.
    pub gradient: Option<LatticeGrid<[f32; 3]>>,
    /// Why the interpolation of the values was skipped, if it was.
    pub skipped: Option<&'static str>,
    /// The interpolating spline the values (or the gradient) came from, for the stages
    /// after resampling that read it; None when the samples were only copied.
    pub spline: Option<BSpline>,
    /// Peak heap bytes of the resampling: the coefficient array, the outputs and the
    /// largest coset's intermediate arrays (the input volume not counted).
    pub peak_bytes: usize,
}

/// True when the lattice of (kind, density) over a grid of `spacing` is that grid itself.
pub fn coincides_with_input(kind: LatticeKind, density: f64, spacing: [f64; 3]) -> bool {
    let close = |a: f64, b: f64| (a - b).abs() <= COINCIDENCE_TOLERANCE * b.abs();
    kind == LatticeKind::Cc
        && close(density, 1.0)
        && close(spacing[1], spacing[0])
        && close(spacing[2], spacing[0])
}

/// The input itself as a CC lattice volume (cube side sx, origin 0), samples unchanged.
/// Only isotropic spacing describes a cubic lattice.
pub fn as_cc_lattice(volume: &CubicVolume) -> Result<LatticeVolume, VolumeError> {
    check_volume(volume)?;
    if !coincides_with_input(LatticeKind::Cc, 1.0, volume.spacing) {
        return Err(VolumeError::AnisotropicSpacing {
            spacing: volume.spacing,
        });
    }
    let lattice = Lattice::new(LatticeKind::Cc, volume.spacing[0], [0.0; 3])?;
    let hi = volume.dims.map(|n| n as i64 - 1);
    let layout = LatticeLayout::new(LatticeKind::Cc, [0; 3], hi)?;
    let grid =
        LatticeGrid::from_vec(layout, volume.data.clone()).ok_or(VolumeError::ShapeMismatch {
            dims: volume.dims,
            found: volume.data.len(),
        })?;
    Ok(LatticeVolume { lattice, grid })
}

/// Resamples `volume` onto the lattice of `kind` at `density` (samples per input sample)
/// covering its world box, with the spline's gradient when `with_gradient`.
///
/// Errors: a malformed volume (dims, spacing, non-finite samples), a density that is not a
/// finite number > 0, or more than `MAX_RESAMPLED_SAMPLES` output samples. A volume of one
/// sample is a constant and resamples to one lattice point of that value.
pub fn resample(
    volume: &CubicVolume,
    kind: LatticeKind,
    density: f64,
    with_gradient: bool,
) -> Result<Resampled, VolumeError> {
    resample_with(volume, kind, density, with_gradient, Cancel::NEVER)
}

/// `resample`, asking `cancel` once per z-slab of every coset's evaluation: a cancelled
/// resampling ends with `VolumeError::Cancelled`.
pub fn resample_with(
    volume: &CubicVolume,
    kind: LatticeKind,
    density: f64,
    with_gradient: bool,
    cancel: Cancel<'_>,
) -> Result<Resampled, VolumeError> {
    check_volume(volume)?;
    if coincides_with_input(kind, density, volume.spacing) {
        return resample_coincident(volume, with_gradient, cancel);
    }
    let placement = resampling_placement(volume, kind, density)?;
    let spline = BSpline::interpolate(volume)?;
    let out = evaluate_on_layout(
        &spline,
        &placement.lattice,
        &placement.layout,
        with_gradient,
        cancel,
    )?;
    let peak_bytes = spline.bytes() + out.bytes();
    let volume = LatticeVolume {
        lattice: placement.lattice,
        grid: out.values,
    };
    Ok(Resampled {
        volume,
        gradient: out.gradient,
        skipped: None,
        spline: Some(spline),
        peak_bytes,
    })
}

/// The lattice of `kind` at `density` over the world box of `volume`, refused before
/// anything is allocated when it would hold more than `MAX_RESAMPLED_SAMPLES` points.
pub fn resampling_placement(
    volume: &CubicVolume,
    kind: LatticeKind,
    density: f64,
) -> Result<Placement, VolumeError> {
    let a = cube_side(kind, density, volume.spacing)?;
    let world_max = volume.world_max();
    check_sample_count(kind, a, world_max)?;
    let placement = place(kind, a, world_max)?;
    if placement.layout.len() > MAX_RESAMPLED_SAMPLES {
        return Err(VolumeError::TooManySamples {
            requested: placement.layout.len() as f64,
            max: MAX_RESAMPLED_SAMPLES,
        });
    }
    Ok(placement)
}

/// The coincident case: values copied; a gradient, if asked for, from the spline on the
/// same grid (its values are discarded for the exact input samples).
fn resample_coincident(
    volume: &CubicVolume,
    with_gradient: bool,
    cancel: Cancel<'_>,
) -> Result<Resampled, VolumeError> {
    let copy = as_cc_lattice(volume)?;
    if !with_gradient {
        let peak_bytes = copy.grid.bytes();
        return Ok(Resampled {
            volume: copy,
            gradient: None,
            skipped: Some(SKIP_COINCIDENT),
            spline: None,
            peak_bytes,
        });
    }
    let spline = BSpline::interpolate(volume)?;
    let out = evaluate_on_layout(&spline, &copy.lattice, copy.grid.layout(), true, cancel)?;
    let peak_bytes = spline.bytes() + out.bytes() + copy.grid.bytes();
    Ok(Resampled {
        volume: copy,
        gradient: out.gradient,
        skipped: Some(SKIP_COINCIDENT_GRADIENT),
        spline: Some(spline),
        peak_bytes,
    })
}

/// Refuses, before anything is allocated, a lattice with more than `MAX_RESAMPLED_SAMPLES`
/// points in the box: ≈ Π(extent + 2) integer points, of which samples_per_cube·unit³ are
/// lattice points (CC all, BCC ¼, FCC ½).
fn check_sample_count(kind: LatticeKind, a: f64, world_max: [f64; 3]) -> Result<(), VolumeError> {
    let h = a * kind.unit();
    let share = kind.samples_per_cube() as f64 * kind.unit().powi(3);
    let estimate: f64 = world_max.iter().map(|w| w / h + 2.0).product::<f64>() * share;
    if estimate > MAX_RESAMPLED_SAMPLES as f64 {
        return Err(VolumeError::TooManySamples {
            requested: estimate,
            max: MAX_RESAMPLED_SAMPLES,
        });
    }
    Ok(())
}

/// Values (and gradients) of a spline at every point of a layout.
struct LayoutSamples {
    values: LatticeGrid<f32>,
    gradient: Option<LatticeGrid<[f32; 3]>>,
    working_bytes: usize,
}

impl LayoutSamples {
    fn bytes(&self) -> usize {
        self.values.bytes() + self.gradient.as_ref().map_or(0, |g| g.bytes()) + self.working_bytes
    }
}

/// Evaluates the spline coset by coset: coset c's points are world
/// origin + (first + stride·(i, j, k))·unit, a product grid.
fn evaluate_on_layout(
    spline: &BSpline,
    lattice: &Lattice,
    layout: &LatticeLayout,
    with_gradient: bool,
    cancel: Cancel<'_>,
) -> Result<LayoutSamples, VolumeError> {
    let h = lattice.unit_length();
    let step = layout.kind().coset_stride() as f64 * h;
    let origin = lattice.origin();
    let mut values = vec![0.0f32; layout.len()];
    let mut gradient = with_gradient.then(|| vec![[0.0f32; 3]; layout.len()]);
    let mut working_bytes = 0;
    for c in layout.cosets() {
        let n: usize = c.dims.iter().product();
        if n == 0 {
            continue;
        }
        let start = [0, 1, 2].map(|a| origin[a] + c.first[a] as f64 * h);
        let grid = ProductGrid::new(spline, start, [step; 3], c.dims);
        working_bytes = working_bytes.max(grid.working_bytes(spline, with_gradient));
        let g = gradient.as_mut().map(|g| &mut g[c.base..c.base + n]);
        evaluate_product_grid(spline, &grid, &mut values[c.base..c.base + n], g, cancel)?;
    }
    let wrap = |len: usize| {
        VolumeError::Invalid(format!(
            "internal: {len} resampled values for a layout of {} points",
            layout.len()
        ))
    };
    let values = LatticeGrid::from_vec(layout.clone(), values).ok_or_else(|| wrap(layout.len()))?;
    let gradient = match gradient {
        Some(g) => {
            let len = g.len();
            Some(LatticeGrid::from_vec(layout.clone(), g).ok_or_else(|| wrap(len))?)
        }
        None => None,
    };
    Ok(LayoutSamples {
        values,
        gradient,
        working_bytes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::test_support::CancelAfter;

    fn ramp(dims: [usize; 3]) -> CubicVolume {
        let data = (0..dims.iter().product::<usize>())
            .map(|i| ((i * 37) % 101) as f32 / 101.0)
            .collect();
        CubicVolume::new(dims, [1.0, 1.0, 1.2], data)
    }

    #[test]
    fn a_cancelled_check_stops_the_resampling_and_a_silent_one_changes_nothing() {
        let v = ramp([20, 18, 16]);
        for with_gradient in [false, true] {
            let plain = resample(&v, LatticeKind::Fcc, 2.0, with_gradient).unwrap();
            let after = CancelAfter::new(5);
            let keep_going = || after.keep_going();
            let cancel = Cancel::new(&keep_going);
            let err = resample_with(&v, LatticeKind::Fcc, 2.0, with_gradient, cancel).unwrap_err();
            assert!(matches!(err, VolumeError::Cancelled(_)), "{err}");
            // Slabs already started on other threads may ask once more each.
            let calls = after.calls();
            assert!(
                (6..=6 + rayon::current_num_threads()).contains(&calls),
                "{calls}"
            );

            let never = CancelAfter::new(usize::MAX);
            let keep_going = || never.keep_going();
            let cancel = Cancel::new(&keep_going);
            let checked = resample_with(&v, LatticeKind::Fcc, 2.0, with_gradient, cancel).unwrap();
            assert_eq!(checked, plain);
            // Once per input z-slice (16) and once per output z-slice, for each of four
            // cosets.
            assert!(never.calls() > 4 * 16, "{} calls", never.calls());
        }
    }
}
