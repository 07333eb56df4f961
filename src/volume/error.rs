use thiserror::Error;

use crate::lattice::LatticeError;

/// What can be wrong with a volume or its file. Messages say what was found and what was
/// expected.
#[derive(Debug, Error)]
pub enum VolumeError {
    #[error(transparent)]
    Lattice(#[from] LatticeError),
    #[error("{0}")]
    Invalid(String),
}
