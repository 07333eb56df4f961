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
    /// A synthetic volume parameter out of range.
    #[error("synthetic {kind}: `{field}` must be {expected}, got {got}")]
    SyntheticParam {
        kind: &'static str,
        field: &'static str,
        expected: String,
        got: String,
    },
    /// A synthetic volume description that is not valid JSON for the spec (unknown kind
    /// or field, wrong type, or a parameter out of range).
    #[error("synthetic volume: {0}")]
    SyntheticJson(String),
}
