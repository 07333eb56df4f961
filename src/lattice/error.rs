use thiserror::Error;

/// What can be wrong with input to the lattice layer.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LatticeError {
    #[error("unknown lattice kind '{0}': expected cc, bcc or fcc")]
    UnknownKind(String),
    #[error("{what} must be finite, got {value:?}")]
    NotFinite { what: &'static str, value: [f64; 3] },
    #[error("the direction is the zero vector: a ray needs a direction of non-zero length")]
    ZeroDirection,
    #[error("from and to are the same point {0:?}: a line needs two distinct points")]
    ZeroLength([f64; 3]),
    #[error("cube side must be finite and > 0, got {0}")]
    BadSpacing(f64),
    #[error("segment too long: {steps} lattice steps, at most {max} are allowed")]
    TooLong { steps: u64, max: u64 },
    #[error("coordinates too large: {0:?} lies beyond ±{1} lattice units")]
    OutOfRange([f64; 3], f64),
    #[error("the lattice box is empty: lo {lo:?} is above hi {hi:?}")]
    EmptyBox { lo: [i64; 3], hi: [i64; 3] },
}
