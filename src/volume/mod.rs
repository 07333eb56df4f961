//! Volumes: cubic input grids (ingest), analytic synthetic fields, and resampling onto a
//! lattice with a cubic B-spline. Depends on `lattice` only.

pub mod bspline;
mod cancel;
mod cubic;
mod error;
mod field;
pub mod ingest;
mod lattice_volume;
pub mod placement;
pub mod reconstruction;
pub mod resample;
pub mod synthetic;
pub mod threshold;

#[cfg(test)]
pub(crate) use cancel::test_support;
pub use cancel::{Cancel, Cancelled};
pub(crate) use cubic::all_finite;
pub use cubic::CubicVolume;
pub use error::VolumeError;
pub use field::{AnalyticScalarField, CellBounded, ScalarField};
pub use lattice_volume::LatticeVolume;
