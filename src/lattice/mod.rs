//! The lattices, their placement in the world, storage and the two tracers: the paper's
//! discrete line and the exact Voronoi cell walk. Everything here works in integer lattice
//! units (see `kind`).

mod bits;
mod cone;
mod error;
mod kind;
mod line;
mod placement;
mod storage;
mod walk;

pub use bits::{bits_at, set_bit, set_bits, BitRows, LatticeBits};
pub use cone::{decompose, decompose_integer, in_cone_basis, Cone, ConeDecomposition};
pub use error::LatticeError;
pub use kind::LatticeKind;
pub use line::{trace_segment, DiscreteLine, SegmentLine, Tracer};
pub use placement::{clip_ray_to_box, clip_ray_to_box_inverse, nearest, Lattice, MAX_COORD};
pub use storage::{Coset, LatticeGrid, LatticeLayout, StorageWindow};
pub use walk::CellWalk;

/// One point visited by a tracer, and the ray parameter at which the tracer moved there
/// (t0 of the trace for the first point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TracePoint {
    pub point: [i64; 3],
    pub t: f64,
}
