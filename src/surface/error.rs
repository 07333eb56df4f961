use thiserror::Error;

use crate::lattice::LatticeError;
use crate::volume::Cancelled;

#[derive(Debug, Error)]
pub enum SurfaceError {
    #[error(transparent)]
    Lattice(#[from] LatticeError),
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
    #[error("iso value must be finite, got {0}")]
    BadIso(f64),
    #[error("surface offset must be finite, got {0}")]
    BadOffset(f64),
    #[error("the lattice box is too large for the surface band: {0:?} lattice units (at most ±2^20 per axis)")]
    TooLarge([i64; 3]),
}
