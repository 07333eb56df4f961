//! Resampling cubic volumes onto lattices: the separable resampler against the point
//! evaluator, the Marschner–Lobb signal against its analytic values, the coincident CC
//! case, and bad inputs.

use latticeray::lattice::LatticeKind;
use latticeray::volume::bspline::BSpline;
use latticeray::volume::resample::{
    as_cc_lattice, resample, MAX_RESAMPLED_SAMPLES, SKIP_COINCIDENT, SKIP_COINCIDENT_GRADIENT,
};
use latticeray::volume::{CubicVolume, VolumeError};
use proptest::prelude::*;

fn sample(dims: [usize; 3], spacing: [f64; 3], f: impl Fn([f64; 3]) -> f64) -> CubicVolume {
    let mut data = Vec::with_capacity(dims.iter().product());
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

/// A smooth field with detail at a few samples' scale, values in about [0, 200].
fn wavy(w: [f64; 3]) -> f64 {
    100.0
        + 60.0 * (0.9 * w[0] + 0.4 * w[1]).sin() * (0.7 * w[2]).cos()
        + 30.0 * (0.5 * w[1] * w[2]).sin()
}

/// A small deterministic generator for picking lattice points.
struct Lcg(u64);

impl Lcg {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) % n as u64) as usize
    }
}

#[test]
fn separable_resampler_agrees_with_the_point_evaluator() {
    let v = sample([21, 18, 15], [1.0, 0.8, 1.3], wavy);
    let spline = BSpline::interpolate(&v).unwrap();
    let range = 200.0;
    let mut rng = Lcg(7);
    for (kind, density) in [
        (LatticeKind::Bcc, 2.0),
        (LatticeKind::Bcc, 0.7),
        (LatticeKind::Fcc, 1.0),
        (LatticeKind::Cc, 1.0),
        (LatticeKind::Cc, 3.0),
    ] {
        let r = resample(&v, kind, density, true).unwrap();
        assert_eq!(r.skipped, None);
        let layout = r.volume.grid.layout();
        let gradient = r.gradient.as_ref().unwrap();
        assert_eq!(gradient.layout(), layout);
        let mut worst = (0.0f64, 0.0f64);
        for _ in 0..2000 {
            let index = rng.below(layout.len());
            let w = r.volume.lattice.point_to_world(layout.point(index));
            let (value, g) = spline.value_and_gradient(w);
            let got = r.volume.grid.data()[index] as f64;
            worst.0 = worst.0.max((got - value).abs() / range);
            let got_g = gradient.data()[index];
            for a in 0..3 {
                // Gradients reach about 60 per world unit here.
                worst.1 = worst.1.max((got_g[a] as f64 - g[a]).abs() / 60.0);
            }
        }
        println!(
            "{kind:?} ρ {density}: value error {:.2e}, gradient error {:.2e}",
            worst.0, worst.1
        );
        // Both are the same spline: the difference is f32 rounding.
        assert!(
            worst.0 <= 4e-7,
            "{kind:?} ρ {density}: value error {}",
            worst.0
        );
        assert!(
            worst.1 <= 1.2e-6,
            "{kind:?} ρ {density}: gradient error {}",
            worst.1
        );
    }
}

/// Marschner–Lobb ρ on [−1, 1]³ (LATTICE_NOTES.md), α = 0.25, f_M = 6.
fn marschner_lobb(p: [f64; 3]) -> f64 {
    use std::f64::consts::PI;
    let (alpha, fm) = (0.25, 6.0);
    let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
    let rho_r = (2.0 * PI * fm * (PI * r / 2.0).cos()).cos();
    (1.0 - (PI * p[2] / 2.0).sin() + alpha * (1.0 + rho_r)) / (2.0 * (1.0 + alpha))
}

#[test]
fn marschner_lobb_resampled_onto_bcc_matches_the_analytic_signal() {
    let n = 41;
    let to_unit = |w: [f64; 3]| w.map(|x| -1.0 + 2.0 * x / (n - 1) as f64);
    let v = sample([n; 3], [1.0; 3], |w| marschner_lobb(to_unit(w)));
    let r = resample(&v, LatticeKind::Bcc, 2.0, false).unwrap();
    let layout = r.volume.grid.layout();
    assert!(
        layout.len() > 2 * n * n * n - 3 * n * n,
        "density 2 doubles the samples"
    );
    let mut sum2 = 0.0;
    for (index, value) in r.volume.grid.data().iter().enumerate() {
        let w = r.volume.lattice.point_to_world(layout.point(index));
        sum2 += (*value as f64 - marschner_lobb(to_unit(w))).powi(2);
    }
    let rms = (sum2 / layout.len() as f64).sqrt();
    println!("Marschner–Lobb 41³ onto BCC ρ 2: RMS error {rms:.5}");
    // The signal lies just below Nyquist at 41³, so this is interpolation error, far above
    // rounding, and stable: the bound is ~10 % over it.
    assert!(rms < 0.021, "RMS error {rms}");
}

#[test]
fn cc_at_density_1_over_isotropic_spacing_is_the_input_unchanged() {
    let v = sample([7, 6, 5], [0.5; 3], wavy);
    let r = resample(&v, LatticeKind::Cc, 1.0, false).unwrap();
    assert_eq!(r.skipped, Some(SKIP_COINCIDENT));
    assert_eq!(r.volume.grid.data(), v.data.as_slice());
    assert_eq!(r.volume, as_cc_lattice(&v).unwrap());
    assert_eq!(r.volume.lattice.spacing(), 0.5);
    assert_eq!(r.volume.grid.get([6, 5, 4]), Some(&v.at(6, 5, 4)));

    // With a gradient the values are still the input's; the gradient is the spline's.
    let g = resample(&v, LatticeKind::Cc, 1.0, true).unwrap();
    assert_eq!(g.skipped, Some(SKIP_COINCIDENT_GRADIENT));
    assert_eq!(g.volume.grid.data(), v.data.as_slice());
    let spline = BSpline::interpolate(&v).unwrap();
    let (_, expected) = spline.value_and_gradient([1.5, 1.0, 0.5]);
    let got = g.gradient.unwrap().get([3, 2, 1]).copied().unwrap();
    for a in 0..3 {
        assert!(
            (got[a] as f64 - expected[a]).abs() < 1e-3,
            "{got:?} vs {expected:?}"
        );
    }
}

#[test]
fn other_cc_targets_are_interpolated() {
    let v = sample([7, 6, 5], [0.5, 0.5, 0.6], wavy);
    assert!(matches!(
        as_cc_lattice(&v),
        Err(VolumeError::AnisotropicSpacing { .. })
    ));
    let r = resample(&v, LatticeKind::Cc, 1.0, false).unwrap();
    assert_eq!(r.skipped, None);
    let iso = sample([7, 6, 5], [0.5; 3], wavy);
    assert_eq!(
        resample(&iso, LatticeKind::Cc, 1.5, false).unwrap().skipped,
        None
    );
}

#[test]
fn a_single_sample_resamples_to_a_constant() {
    let v = CubicVolume::new([1, 1, 1], [1.0; 3], vec![42.0]);
    for kind in LatticeKind::ALL {
        let r = resample(&v, kind, 2.0, true).unwrap();
        assert_eq!(r.volume.grid.data(), &[42.0]);
        assert_eq!(r.gradient.unwrap().data(), &[[0.0; 3]]);
    }
    // A line of samples is interpolated along its one axis and constant across it.
    let line = sample([1, 1, 9], [1.0; 3], |w| w[2] * w[2]);
    let r = resample(&line, LatticeKind::Bcc, 2.0, false).unwrap();
    assert!(r
        .volume
        .grid
        .get([0, 0, 16])
        .is_some_and(|v| (v - 64.0).abs() < 1e-4));
}

#[test]
fn bad_inputs_get_clear_errors() {
    let v = sample([4, 4, 4], [1.0; 3], wavy);
    for density in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = resample(&v, LatticeKind::Bcc, density, false).unwrap_err();
        assert!(err.to_string().contains("density"), "{density}: {err}");
    }
    let err = resample(&v, LatticeKind::Fcc, 1e12, false).unwrap_err();
    assert!(
        matches!(
            err,
            VolumeError::TooManySamples {
                max: MAX_RESAMPLED_SAMPLES,
                ..
            }
        ),
        "{err}"
    );
    let mut nan = v.clone();
    nan.data[3] = f32::INFINITY;
    let err = resample(&nan, LatticeKind::Bcc, 1.0, false).unwrap_err();
    assert!(err.to_string().contains("(3, 0, 0)"), "{err}");
    let mut short = v.clone();
    short.data.truncate(10);
    let err = resample(&short, LatticeKind::Bcc, 1.0, false).unwrap_err();
    assert!(matches!(err, VolumeError::ShapeMismatch { .. }), "{err}");
    let empty = CubicVolume::new([0, 0, 0], [1.0; 3], vec![]);
    assert!(resample(&empty, LatticeKind::Cc, 1.0, false).is_err());
    let mut flat = v;
    flat.spacing = [1.0, f64::NAN, 1.0];
    let err = resample(&flat, LatticeKind::Cc, 1.0, false).unwrap_err();
    assert!(err.to_string().contains("spacing"), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// A constant volume resamples to that constant with zero gradient on any lattice.
    #[test]
    fn constants_stay_constant(
        nx in 1usize..7, ny in 1usize..7, nz in 1usize..7,
        sx in 0.3f64..2.0, sy in 0.3f64..2.0, sz in 0.3f64..2.0,
        kind in 0usize..3, density in 0.2f64..3.0, c in -1000.0f32..1000.0,
    ) {
        let data = vec![c; nx * ny * nz];
        let v = CubicVolume::new([nx, ny, nz], [sx, sy, sz], data);
        let r = resample(&v, LatticeKind::ALL[kind], density, true).unwrap();
        prop_assert!(!r.volume.grid.data().is_empty());
        for value in r.volume.grid.data() {
            prop_assert!((value - c).abs() <= 1e-4 * c.abs().max(1.0), "{value} vs {c}");
        }
        for g in r.gradient.unwrap().data() {
            prop_assert!(g.iter().all(|x| x.abs() <= 1e-3 * c.abs().max(1.0)), "{g:?}");
        }
    }
}
