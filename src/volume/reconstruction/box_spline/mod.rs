//! Box-spline reconstruction of BCC and FCC volumes: the linear (4 directions) and C2
//! quintic (8) box splines of BCC, the C1 cubic six-direction box spline of FCC.
//!
//! Each box spline is held as exact polynomial pieces per cell of its knot planes
//! (`table`, built once per process from the definition by segment convolutions), so a
//! value and its gradient are one polynomial per overlapping shift. The shifts of a box
//! spline over its lattice form a stable basis, so the interpolating coefficients solve
//! the Toeplitz system of its values at lattice points quickly by conjugate gradients.
//! Beyond the box the coefficients are 0: the spline interpolates every sample and fades
//! to 0 within its support outside the box. On BCC the linear box spline is 1 at its own
//! lattice point and 0 at every other, so its coefficients are the samples.

mod arrangement;
mod filter;
mod interpolant;
mod polynomial;
mod stencil;
mod table;

pub use filter::BoxFilter;
pub use interpolant::BoxSpline;
#[cfg(test)]
mod tests;
