//! The object and its smooth surface (paper, sections 3 and 4): classification of the
//! lattice samples, the object surface (the Voronoi faces between object and non-object
//! cells), and the smooth surface, every cell touching such a face with a signed int8
//! coefficient: the sub-voxel distance from the cell centre to the boundary, positive
//! inside; and where a ray first meets that surface (`HitFinder`), the way a shape owns
//! its intersection. Depends on `geometry`, `lattice` and `volume`.

mod band;
mod band_search;
mod build;
mod classify;
mod coefficient;
mod error;
mod estimator;
mod gradient;
mod hit;
mod model;
mod moments;
mod occupancy;
mod refine;
mod solve;
mod trace_cells;

pub use band::{BandKey, SurfaceBand};
pub use build::{Surface, SurfaceParams};
pub use classify::Classification;
pub use coefficient::{dequantize, quantize, COEFF_PER_CUBE_SIDE};
pub use error::SurfaceError;
pub use estimator::{Estimator, EstimatorSource};
pub use hit::{HitFinder, SurfaceHit, TraceResult};
pub use model::{LocalModel, MODEL_RADIUS};
pub use moments::MomentOperator;
pub use occupancy::Occupancy;
pub use refine::{Crossing, Reconstruction};
pub use trace_cells::TraceCell;
