use thiserror::Error;

use crate::lattice::LatticeError;

use super::Cancelled;

/// What can be wrong with a volume or its file. Messages say what was found and what was
/// expected.
#[derive(Debug, Error)]
pub enum VolumeError {
    #[error(transparent)]
    Lattice(#[from] LatticeError),
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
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
    #[error(
        "wrong amount of sample data: expected {expected} bytes (dims × sample size), \
         got {got}"
    )]
    ByteCount { expected: u64, got: u64 },
    #[error(
        "wrong amount of sample data: expected {expected} bytes (dims × sample size), \
         got more than {at_least}"
    )]
    ExcessData { expected: u64, at_least: u64 },
    #[error("dims must all be at least 1, got {dims:?}")]
    ZeroDims { dims: [u64; 3] },
    #[error("dims {dims:?} are too large: their sample count overflows")]
    SizeOverflow { dims: [u64; 3] },
    #[error(
        "dims {dims:?} hold {samples} samples, more than the limit of {max} \
         (1024³) samples per volume"
    )]
    TooLarge {
        dims: [u64; 3],
        samples: u64,
        max: u64,
    },
    #[error(
        "the data decodes to {samples} samples ({file_bytes} bytes of samples, {} bytes \
         as f32), more than the limit of {max_samples} samples",
        samples * 4
    )]
    DecodedTooLarge {
        samples: u64,
        file_bytes: u64,
        max_samples: u64,
    },
    #[error("spacing must be three finite numbers > 0, got {0:?}")]
    BadSpacing([f64; 3]),
    #[error("sample {index:?} (i, j, k) is {value}: samples must be finite numbers")]
    NotFinite { index: [usize; 3], value: f32 },
    #[error(
        "sample {index:?} (i, j, k) of lattice coset {coset} is {value}: samples must be \
         finite numbers"
    )]
    LatticeNotFinite {
        coset: usize,
        index: [usize; 3],
        value: f32,
    },
    #[error("unsupported {format} data type '{found}': supported are {supported}")]
    UnsupportedType {
        format: &'static str,
        found: String,
        supported: &'static str,
    },
    #[error("unsupported NRRD encoding '{found}': supported are {supported}")]
    UnsupportedEncoding {
        found: String,
        supported: &'static str,
    },
    #[error("the compressed data (gzip or zlib) is truncated or corrupt: {0}")]
    Gzip(String),
    #[error("the {format} file is {found}: only 3-D volumes are supported")]
    NotThreeD { format: &'static str, found: String },
    #[error("the NRRD header lacks the required field '{0}'")]
    MissingField(&'static str),
    #[error("NRRD header line {line}: {message}")]
    NrrdHeader { line: usize, message: String },
    #[error("NIfTI header: {0}")]
    NiftiHeader(String),
    /// A DICOM series that cannot be read as one volume.
    #[error("DICOM: {0}")]
    Dicom(String),
    /// A file's placement in scanner space that cannot be used.
    #[error("scanner placement: {0}")]
    BadPlacement(String),
    #[error("MetaImage header line {line}: {message}")]
    MetaImageHeader { line: usize, message: String },
    #[error(
        "the MetaImage header names a separate data file ('{0}'), but an upload is one file: \
         send a .mha with ElementDataFile = LOCAL"
    )]
    MetaImageDetached(String),
    /// A VTK image data file (.vti) that cannot be read.
    #[error("VTK image data: {0}")]
    Vti(String),
    #[error(
        "cannot tell the format of {what}: it is neither NIfTI-1 (.nii, .nii.gz), NRRD \
         (.nrrd), MetaImage (.mha, .mhd), VTK image data (.vti) nor a zip of DICOM slices, so raw data needs dims, \
         dtype, endian and spacing"
    )]
    UnknownFormat { what: String },
    #[error("cannot read {path}: {message}")]
    Io { path: String, message: String },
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
