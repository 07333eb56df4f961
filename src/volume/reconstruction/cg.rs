//! Preconditioned conjugate gradients for a symmetric positive definite operator, in f64,
//! with a bound on the iterations. Dot products sum fixed chunks in a fixed order, so a
//! solve gives the same bits on any number of threads.

use rayon::prelude::*;

use crate::volume::{Cancel, Cancelled};

/// Elements per parallel chunk of the vector operations.
const CHUNK: usize = 1 << 14;

/// How a solve ended: iterations run and the recursively updated residual norm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct CgOutcome {
    pub iterations: usize,
    pub residual: f64,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    let partial: Vec<f64> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum())
        .collect();
    partial.iter().sum()
}

/// Solves A·x = b from the initial x given until ‖b − A·x‖ ≤ `target` (Euclidean) or
/// after `max_iterations`; `apply(v, out)` writes A·v into out and `precondition(r, z)`
/// writes M⁻¹·r into z, M symmetric positive definite. `cancel` is asked once per
/// iteration.
pub(super) fn conjugate_gradients(
    mut apply: impl FnMut(&[f64], &mut [f64]),
    precondition: impl Fn(&[f64], &mut [f64]),
    b: &[f64],
    x: &mut [f64],
    target: f64,
    max_iterations: usize,
    cancel: Cancel<'_>,
) -> Result<CgOutcome, Cancelled> {
    let n = b.len();
    let mut r = vec![0.0; n];
    apply(x, &mut r);
    r.par_iter_mut().zip(b).for_each(|(r, b)| *r = b - *r);
    let mut z = vec![0.0; n];
    precondition(&r, &mut z);
    let mut p = z.clone();
    let mut ap = vec![0.0; n];
    let mut rr = dot(&r, &r);
    let mut rz = dot(&r, &z);
    let mut iterations = 0;
    while iterations < max_iterations && rr.sqrt() > target {
        cancel.check()?;
        apply(&p, &mut ap);
        let pap = dot(&p, &ap);
        // A positive definite operator keeps p·A·p > 0 while p ≠ 0; anything else is the
        // end of what the arithmetic can resolve.
        if pap.is_nan() || pap <= 0.0 {
            break;
        }
        let alpha = rz / pap;
        // x += α·p and r −= α·A·p, with r·r summed per chunk on the way.
        let partial: Vec<f64> = x
            .par_chunks_mut(CHUNK)
            .zip(r.par_chunks_mut(CHUNK))
            .zip(p.par_chunks(CHUNK).zip(ap.par_chunks(CHUNK)))
            .map(|((x, r), (p, ap))| {
                let mut sum = 0.0;
                for (((x, r), p), ap) in x.iter_mut().zip(r.iter_mut()).zip(p).zip(ap) {
                    *x += alpha * p;
                    *r -= alpha * ap;
                    sum += *r * *r;
                }
                sum
            })
            .collect();
        rr = partial.iter().sum();
        precondition(&r, &mut z);
        let rz_next = dot(&r, &z);
        let beta = rz_next / rz;
        rz = rz_next;
        p.par_chunks_mut(CHUNK)
            .zip(z.par_chunks(CHUNK))
            .for_each(|(p, z)| p.iter_mut().zip(z).for_each(|(p, z)| *p = z + beta * *p));
        iterations += 1;
    }
    Ok(CgOutcome {
        iterations,
        residual: rr.sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::test_support::CancelAfter;

    /// The 1-D Laplacian plus a shift: tridiagonal SPD with condition about 4/shift.
    fn laplacian(shift: f64) -> impl FnMut(&[f64], &mut [f64]) {
        move |v: &[f64], out: &mut [f64]| {
            let n = v.len();
            for i in 0..n {
                let left = if i > 0 { v[i - 1] } else { 0.0 };
                let right = if i + 1 < n { v[i + 1] } else { 0.0 };
                out[i] = (2.0 + shift) * v[i] - left - right;
            }
        }
    }

    #[test]
    fn solves_a_tridiagonal_system_to_the_tolerance() {
        let n = 300;
        let want: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; n];
        laplacian(0.01)(&want, &mut b);
        let mut x = vec![0.0; n];
        let target = 1e-10 * dot(&b, &b).sqrt();
        let out = conjugate_gradients(
            laplacian(0.01),
            |r, z| z.copy_from_slice(r),
            &b,
            &mut x,
            target,
            1000,
            Cancel::NEVER,
        )
        .unwrap();
        assert!(out.residual <= target, "{out:?}");
        // Condition number ~400, so about √400·ln(2/1e-10)/2 ≈ 240 at most: measured 190.
        assert!(out.iterations <= 240, "{out:?}");
        let err = x
            .iter()
            .zip(&want)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        // Measured 6.4e-10.
        assert!(err < 1.5e-9, "max error {err}");
    }

    #[test]
    fn an_exact_preconditioner_solves_in_one_iteration() {
        // A diagonal operator spanning six decades: plain CG needs an iteration per
        // distinct diagonal entry, its inverse as preconditioner one in all.
        let n = 200;
        let d: Vec<f64> = (0..n)
            .map(|i| 10f64.powf(6.0 * i as f64 / n as f64))
            .collect();
        let apply = |v: &[f64], out: &mut [f64]| {
            out.iter_mut()
                .zip(v)
                .zip(&d)
                .for_each(|((o, v), d)| *o = d * v);
        };
        let b: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
        let target = 1e-12 * dot(&b, &b).sqrt();
        let mut x = vec![0.0; n];
        let exact = |r: &[f64], z: &mut [f64]| {
            z.iter_mut()
                .zip(r)
                .zip(&d)
                .for_each(|((z, r), d)| *z = r / d);
        };
        let out = conjugate_gradients(apply, exact, &b, &mut x, target, 50, Cancel::NEVER).unwrap();
        assert_eq!(out.iterations, 1, "{out:?}");
        let mut x = vec![0.0; n];
        let copy = |r: &[f64], z: &mut [f64]| z.copy_from_slice(r);
        let out = conjugate_gradients(apply, copy, &b, &mut x, target, 50, Cancel::NEVER).unwrap();
        assert_eq!(out.iterations, 50, "{out:?}");
    }

    #[test]
    fn stops_at_the_iteration_bound_and_at_an_exact_start() {
        let n = 300;
        let b = vec![1.0; n];
        let mut x = vec![0.0; n];
        let out = conjugate_gradients(
            laplacian(1e-4),
            |r, z| z.copy_from_slice(r),
            &b,
            &mut x,
            1e-12,
            5,
            Cancel::NEVER,
        )
        .unwrap();
        assert_eq!(out.iterations, 5);
        assert!(out.residual > 1e-12);
        // A start that solves the system exactly takes no iteration, even at target 0.
        let mut x = vec![0.0; n];
        let out = conjugate_gradients(
            laplacian(1e-4),
            |r, z| z.copy_from_slice(r),
            &vec![0.0; n],
            &mut x,
            0.0,
            5,
            Cancel::NEVER,
        )
        .unwrap();
        assert_eq!((out.iterations, out.residual), (0, 0.0));
        assert!(x.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn a_cancelled_check_stops_the_solve_between_iterations() {
        let n = 300;
        let b = vec![1.0; n];
        let solve = |cancel: Cancel<'_>| {
            let mut x = vec![0.0; n];
            let copy = |r: &[f64], z: &mut [f64]| z.copy_from_slice(r);
            conjugate_gradients(laplacian(1e-4), copy, &b, &mut x, 1e-12, 40, cancel)
                .map(|out| (out, x))
        };
        let after = CancelAfter::new(7);
        let keep_going = || after.keep_going();
        assert_eq!(solve(Cancel::new(&keep_going)), Err(Cancelled));
        // Asked once per iteration: seven ran, the eighth was refused.
        assert_eq!(after.calls(), 8);
        let never = CancelAfter::new(usize::MAX);
        let keep_going = || never.keep_going();
        let checked = solve(Cancel::new(&keep_going)).unwrap();
        assert_eq!(checked, solve(Cancel::NEVER).unwrap());
        assert_eq!(never.calls(), 40);
    }
}
