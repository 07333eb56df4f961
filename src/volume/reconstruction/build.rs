//! Solving the coefficients of a `LatticeSpline`: ghosts from the samples beyond the box,
//! then block-Jacobi preconditioned conjugate gradients for the coefficients at the
//! box's points, all in f64; the coefficients are stored as f32 and the interpolation
//! error is measured on what is stored.

use crate::lattice::Coset;
use crate::volume::ingest::first_non_finite;
use crate::volume::{Cancel, LatticeVolume, VolumeError};

use super::block_jacobi::BlockJacobi;
use super::cg::{conjugate_gradients, CgOutcome};
use super::ghosts::{extend, inside_rows, padded};
use super::operator::CosetOperator;

/// When the conjugate-gradient solve stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOptions {
    /// Stop when ‖s − f(p)‖ ≤ tolerance · ‖s‖ over the samples s at the lattice points p
    /// (Euclidean norms).
    pub tolerance: f64,
    /// Stop after this many iterations (one operator application each) regardless.
    pub max_iterations: usize,
}

impl SolveOptions {
    /// The tolerance must be a finite number ≥ 0.
    pub(super) fn check(&self) -> Result<(), VolumeError> {
        if self.tolerance.is_finite() && self.tolerance >= 0.0 {
            Ok(())
        } else {
            Err(VolumeError::Invalid(format!(
                "the solver tolerance must be a finite number ≥ 0, got {}",
                self.tolerance
            )))
        }
    }
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            tolerance: 1e-6,
            max_iterations: 4000,
        }
    }
}

/// How the coefficients were solved, measured on the stored (f32) coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveReport {
    /// Conjugate-gradient iterations (operator applications) run.
    pub iterations: usize,
    /// Whether the solver reached its tolerance within its iteration bound.
    pub converged: bool,
    /// ‖s − f(p)‖ / ‖s‖ over the samples s at the lattice points p.
    pub relative_residual: f64,
    /// max |s − f(p)|, in sample units.
    pub max_sample_error: f64,
}

impl SolveReport {
    /// The report of a solve that ended with `outcome` (aiming at residual `target`),
    /// whose stored coefficients give `fitted` at the lattice points of the `samples`.
    pub(super) fn measure(
        samples: &[f64],
        fitted: &[f64],
        outcome: CgOutcome,
        target: f64,
    ) -> Self {
        let (mut squared, mut worst, mut norm) = (0.0f64, 0.0f64, 0.0f64);
        for (s, f) in samples.iter().zip(fitted) {
            squared += (s - f) * (s - f);
            worst = worst.max((s - f).abs());
            norm += s * s;
        }
        SolveReport {
            iterations: outcome.iterations,
            converged: outcome.residual <= target,
            relative_residual: if norm > 0.0 {
                (squared / norm).sqrt()
            } else {
                0.0
            },
            max_sample_error: worst,
        }
    }
}

/// The solved coefficients: per coset with points, the coset and its padded twin (whose
/// `base` is in `coefficients`).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Solved {
    pub coefficients: Vec<f32>,
    pub cosets: Vec<(Coset, Coset)>,
    pub report: SolveReport,
}

/// The coefficients of the spline through every sample of `volume`; `cancel` is asked
/// once per conjugate-gradient iteration.
pub(super) fn solve(
    volume: &LatticeVolume,
    options: SolveOptions,
    cancel: Cancel<'_>,
) -> Result<Solved, VolumeError> {
    options.check()?;
    check_samples(volume)?;
    let layout = volume.grid.layout();
    let stride = layout.kind().coset_stride();
    let all = layout.cosets();
    let mut cosets = Vec::new();
    let mut padded_len = 0;
    for c in all.iter().filter(|c| c.dims.iter().all(|&n| n > 0)) {
        let p = padded(c, stride, padded_len);
        padded_len += len(&p);
        cosets.push((*c, p));
    }
    let padded_cosets: Vec<Coset> = cosets.iter().map(|(_, p)| *p).collect();
    let samples: Vec<f64> = volume.grid.data().iter().map(|&v| v as f64).collect();
    // Each coset's B-splines sum to 1, so c ≈ s / cosets for smooth data: the start of
    // the solve inside the box and the ghosts beyond it.
    let share = 1.0 / cosets.len() as f64;
    let mut coefficients = vec![0.0; padded_len];
    for (c, p) in &cosets {
        let out = &mut coefficients[p.base..p.base + len(p)];
        extend(&samples[c.base..c.base + len(c)], c.dims, share, out);
        for (at, _) in inside_rows(c.dims) {
            out[at..at + c.dims[0]].fill(0.0);
        }
    }
    let mut with_ghosts = CosetOperator::new(all, &padded_cosets, stride);
    let mut rhs = vec![0.0; samples.len()];
    with_ghosts.apply(&coefficients, &mut rhs);
    rhs.iter_mut().zip(&samples).for_each(|(r, s)| *r = s - *r);
    let mut inside = CosetOperator::new(all, all, stride);
    let jacobi = BlockJacobi::new(all);
    let mut x: Vec<f64> = samples.iter().map(|s| s * share).collect();
    let target = options.tolerance * samples.iter().map(|s| s * s).sum::<f64>().sqrt();
    let outcome = conjugate_gradients(
        |v, out| inside.apply(v, out),
        |r, z| jacobi.apply(r, z),
        &rhs,
        &mut x,
        target,
        options.max_iterations,
        cancel,
    )?;
    for (c, p) in &cosets {
        for (at, from) in inside_rows(c.dims) {
            let row = &x[c.base + from..c.base + from + c.dims[0]];
            coefficients[p.base + at..p.base + at + c.dims[0]].copy_from_slice(row);
        }
    }
    let coefficients: Vec<f32> = coefficients.iter().map(|&v| v as f32).collect();
    let stored: Vec<f64> = coefficients.iter().map(|&v| v as f64).collect();
    let mut fitted = vec![0.0; samples.len()];
    with_ghosts.apply(&stored, &mut fitted);
    let report = SolveReport::measure(&samples, &fitted, outcome, target);
    Ok(Solved {
        coefficients,
        cosets,
        report,
    })
}

fn len(c: &Coset) -> usize {
    c.dims.iter().product()
}

/// Samples must be finite: one NaN would spread through every coefficient.
pub(super) fn check_samples(volume: &LatticeVolume) -> Result<(), VolumeError> {
    let data = volume.grid.data();
    for (c, coset) in volume.grid.layout().cosets().iter().enumerate() {
        if let Some((index, value)) =
            first_non_finite(&data[coset.base..coset.base + len(coset)], coset.dims)
        {
            return Err(VolumeError::LatticeNotFinite {
                coset: c,
                index,
                value,
            });
        }
    }
    Ok(())
}
