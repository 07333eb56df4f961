use std::collections::BTreeMap;

use serde::Serialize;

use super::truth::FrameErrors;

/// Milliseconds per stage (CONTRACT.md `stats.json`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Timings {
    pub load: f64,
    pub resample: f64,
    pub surface: f64,
    pub render: f64,
    /// Comparing with the analytic truth (synthetic volumes only; not in `total`).
    pub errors: f64,
    pub total: f64,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StepsPerRay {
    pub mean: f64,
    pub max: u64,
}

/// The lattice a job used.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LatticeStats {
    pub kind: String,
    pub density: f64,
    pub spacing: f64,
}

/// One view's frame in `stats.json`'s `frames`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct FrameStats {
    pub render_ms: f64,
    pub rays: u64,
    pub hits: u64,
}

/// `stats.json`. With several views `rays`, `hits` and `steps_per_ray` are over all the
/// frames, `timings_ms.render` is the sum of the frames' `render_ms`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JobStats {
    pub timings_ms: Timings,
    /// Stages taken from the cache.
    pub cached: Vec<String>,
    /// Stages (or parts) skipped, and why.
    pub skipped: BTreeMap<String, String>,
    /// Samples on the lattice.
    pub samples: usize,
    /// Cells of the smooth surface (the band).
    pub surface_cells: usize,
    pub rays: u64,
    pub steps_per_ray: StepsPerRay,
    /// Pixels whose centre ray hit the surface.
    pub hits: u64,
    pub lattice: LatticeStats,
    pub estimator: String,
    /// With the gradient estimator: the reconstruction filter of lattice samples (a cubic
    /// input is read through its own cubic B-spline).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reconstruction: Option<String>,
    pub tracer: String,
    /// Band cells without an estimate (given ±½ cube side by their class); absent when the
    /// coefficients were not estimated (`skipped.coefficients` says why).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallback_cells: Option<usize>,
    pub surface_bytes: usize,
    /// One entry per view, in the order of the cameras.
    pub frames: Vec<FrameStats>,
    /// Against the analytic truth, over the pixels of every frame pooled.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub errors: Option<FrameErrors>,
}
