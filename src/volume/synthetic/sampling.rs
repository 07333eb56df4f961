//! Sampling a synthetic field directly onto a lattice (never through a cubic grid), or
//! onto its own cubic grid for tests of the resampler.

use rayon::prelude::*;

use super::SyntheticSpec;
use crate::lattice::{LatticeGrid, LatticeKind};
use crate::volume::placement::place_with_density;
use crate::volume::{CubicVolume, LatticeVolume, VolumeError};

/// The field of `spec` at every point of the `kind` lattice with `density` × (size
/// product) samples over the world box (CONTRACT.md, "Lattices"), in parallel.
pub fn sample_on_lattice(
    spec: &SyntheticSpec,
    kind: LatticeKind,
    density: f64,
) -> Result<LatticeVolume, VolumeError> {
    let placement = place_with_density(kind, density, [1.0; 3], spec.world_max())?;
    let field = spec.field();
    let lattice = placement.lattice;
    let grid = LatticeGrid::from_fn(placement.layout, |p| {
        field.value(lattice.point_to_world(p)) as f32
    });
    Ok(LatticeVolume { lattice, grid })
}

/// The field on the cubic grid of `size`, spacing 1: sample (i, j, k) at world (i, j, k).
pub fn sample_on_cubic(spec: &SyntheticSpec) -> CubicVolume {
    let dims = spec.size();
    let field = spec.field();
    let mut data = vec![0.0f32; spec.sample_count()];
    data.par_chunks_mut(dims[0])
        .enumerate()
        .for_each(|(row, out)| {
            let (j, k) = (row % dims[1], row / dims[1]);
            for (i, v) in out.iter_mut().enumerate() {
                *v = field.value([i as f64, j as f64, k as f64]) as f32;
            }
        });
    CubicVolume::new(dims, [1.0; 3], data)
}
