//! What can be wrong with a camera, lights, antialiasing or an output. Every message says
//! what was found and what was expected.

use std::path::PathBuf;

use thiserror::Error;

#[derive(Debug, Error)]
pub enum RenderError {
    #[error("cannot trace a ray: {0}")]
    Trace(#[from] crate::lattice::LatticeError),
    #[error("the render was cancelled")]
    Cancelled,
    #[error("camera {field} must be finite numbers, got {value}")]
    NonFinite { field: &'static str, value: String },
    #[error("camera eye and target are the same point {0:?}: expected distinct points")]
    EyeIsTarget([f64; 3]),
    #[error(
        "camera eye {eye:?} and target {target:?} are too far apart: their distance \
         overflows; expected coordinates of magnitude below 1e150"
    )]
    EyeTooFar { eye: [f64; 3], target: [f64; 3] },
    #[error(
        "camera up {up:?} is zero or parallel to the view direction {forward:?}: \
         expected an up vector that is not parallel to target − eye"
    )]
    UpParallelToView { up: [f64; 3], forward: [f64; 3] },
    #[error("camera fov_deg must be in (0, 180), got {0}")]
    FovOutOfRange(f64),
    #[error("orthographic camera height must be positive, got {0}")]
    NonPositiveHeight(f64),
    #[error("orthographic camera needs \"height\" (the image plane height in world units)")]
    MissingHeight,
    #[error("camera field \"{field}\" is only allowed with \"projection\": \"{projection}\"")]
    FieldNeedsProjection {
        field: &'static str,
        projection: &'static str,
    },
    #[error("image size must be at least 1×1 pixels, got {width}×{height}")]
    EmptyImage { width: u32, height: u32 },
    #[error("at most {max} lights are supported, got {count}")]
    TooManyLights { count: usize, max: usize },
    #[error(
        "light {index} direction {direction:?} is zero or not finite: expected a non-zero vector"
    )]
    BadLightDirection { index: usize, direction: [f64; 3] },
    #[error("light {index} intensity must be finite and ≥ 0, got {intensity}")]
    BadLightIntensity { index: usize, intensity: f64 },
    #[error("material {field} must be {expected}, got {value}")]
    BadMaterial {
        field: &'static str,
        expected: &'static str,
        value: f64,
    },
    #[error("background colour channels must be in [0, 1], got {0:?}")]
    BadBackground([f64; 3]),
    #[error("{buffer} buffer has {got} entries, expected {expected} for a {width}×{height} frame")]
    BufferSize {
        buffer: &'static str,
        got: usize,
        expected: usize,
        width: u32,
        height: u32,
    },
    #[error("pixel ({i}, {j}) is outside the {width}×{height} frame")]
    PixelOutside {
        i: u32,
        j: u32,
        width: u32,
        height: u32,
    },
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot encode the frame as PNG: {0}")]
    Png(String),
}
