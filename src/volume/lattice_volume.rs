use crate::lattice::{Lattice, LatticeGrid, LatticeKind};

use super::CubicVolume;

/// A scalar field sampled on a lattice placed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct LatticeVolume {
    pub lattice: Lattice,
    pub grid: LatticeGrid<f32>,
}

impl LatticeVolume {
    /// The same samples as a cubic volume, when this is a CC lattice whose first point is
    /// at world 0 (as a cubic input resampled at density 1 and a synthetic volume on CC
    /// are): so both reconstruct with one B-spline and render alike.
    pub fn as_cubic(&self) -> Option<CubicVolume> {
        let layout = self.grid.layout();
        let [coset] = layout.cosets() else {
            return None;
        };
        let at_zero = layout.lo() == [0; 3] && self.lattice.origin() == [0.0; 3];
        (self.lattice.kind == LatticeKind::Cc && at_zero).then(|| {
            CubicVolume::new(
                coset.dims,
                [self.lattice.spacing(); 3],
                self.grid.data().to_vec(),
            )
        })
    }
}
