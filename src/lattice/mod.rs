//! Lattice geometry, storage and the two tracers: the paper's discrete line and the
//! exact Voronoi cell walk. Everything here works in integer lattice units (see `kind`).

mod cone;
mod error;
mod geometry;
mod kind;
mod line;
mod storage;
mod walk;

pub use cone::{decompose, decompose_integer, in_cone_basis, Cone, ConeDecomposition};
pub use error::LatticeError;
pub use geometry::{clip_ray_to_box, clip_ray_to_box_inverse, nearest, Lattice, MAX_COORD};
pub use kind::LatticeKind;
pub use line::{trace_segment, DiscreteLine, SegmentLine, Tracer};
pub use storage::{Coset, LatticeGrid, LatticeLayout, StorageWindow};
pub use walk::CellWalk;

/// One point visited by a tracer, and the ray parameter at which the tracer moved there
/// (t0 of the trace for the first point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TracePoint {
    pub point: [i64; 3],
    pub t: f64,
}

pub(crate) use kind::{dot_i, dot_if};
