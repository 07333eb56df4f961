use crate::lattice::{Lattice, LatticeGrid};

/// A scalar field sampled on a lattice placed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct LatticeVolume {
    pub lattice: Lattice,
    pub grid: LatticeGrid<f32>,
}
