//! Lattice-native reconstruction of a lattice volume from its own samples.
//!
//! `LatticeSpline`, the coset-sum interpolating cubic B-spline: every lattice point q
//! carries a tensor cubic B-spline of cube side a centred on it, f(x) = Σ_q c[q]·β³((x −
//! q)/a) per axis, with c solved so that f passes through every sample. On CC this is the
//! usual interpolating cubic B-spline; on BCC and FCC it sums the two or four cubic
//! cosets' splines. An evaluation reads 4×4×4 coefficients per coset (64, 128, 256).
//!
//! Boundaries: beyond the box every coset line carries two fixed ghost coefficients per
//! side, its samples / cosets point-reflected through its end sample (`ghosts`), and the
//! coefficients at the box's points solve A·c = s − (the ghosts' share), A[p, q] = B(p − q)
//! over the box's points. A linear function's coefficients are its values / cosets, so
//! linear functions are reproduced exactly up to the faces, and A stays symmetric positive
//! definite (a principal submatrix of the B-spline's Toeplitz operator, whose Fourier
//! transform is positive almost everywhere). Ghosts tied to the unknowns by any rule that
//! reproduces constants (mirroring, as `bspline::BSpline` does on CC, or extrapolation)
//! would make A singular on BCC and FCC instead: each coset's B-splines sum to 1, so +1 on
//! one coset and −1 on another is 0 everywhere. On CC the result differs from
//! `BSpline`'s only near the faces (by a factor 0.268 less per cube side inwards).
//!
//! Solving: conjugate gradients preconditioned by the exact inverse of each coset's own
//! block (exact on CC: one iteration). On BCC and FCC the coefficients are not a stable
//! basis: A's symbol vanishes at the Brillouin zone's vertices, where a smooth field +v on
//! one coset and −v on another is nearly 0 (eigenvalue ≈ 0.0026·Σ ω_a⁴, ω in radians per
//! cube side), so the solve takes hundreds to thousands of iterations; `SolveOptions`
//! bounds them and `SolveReport` says where it stopped. The spline itself is defined
//! everywhere and is 0 from four cube sides outside the box.

mod axis;
mod block_jacobi;
mod box_spline;
mod build;
mod cg;
mod ghosts;
mod operator;
mod spline;

pub use box_spline::{BoxFilter, BoxSpline};
pub use build::{SolveOptions, SolveReport};
pub use spline::LatticeSpline;
#[cfg(test)]
mod marschner_lobb_normals;
#[cfg(test)]
mod test_support;
