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
    #[error(
        "volume dims {dims:?} do not match its data: {found} samples found, expected every \
         dim ≥ 1 and nx·ny·nz samples"
    )]
    ShapeMismatch { dims: [usize; 3], found: usize },
    #[error("volume sample ({}, {}, {}) is {value}: samples must be finite numbers", at[0], at[1], at[2])]
    NonFiniteSample { at: [usize; 3], value: f32 },
    #[error(
        "resampling would produce about {requested:.3e} samples, more than the {max} allowed: \
         lower the density"
    )]
    TooManySamples { requested: f64, max: usize },
    #[error(
        "the volume's spacing {spacing:?} is not isotropic: a cubic lattice coincides with the \
         input grid only when sx = sy = sz"
    )]
    AnisotropicSpacing { spacing: [f64; 3] },
}
