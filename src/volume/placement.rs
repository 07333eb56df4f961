//! Where a lattice goes when a volume is (re)sampled on it (CONTRACT.md, "Lattices"): its
//! origin at world 0, its points covering the world box [0, max], and ρ × (input sample
//! count) samples, i.e. ρ samples per input voxel volume sx·sy·sz.

use crate::lattice::{Lattice, LatticeKind, LatticeLayout};

use super::VolumeError;

/// A lattice placed over a world box, and the layout of its points inside the box.
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    pub lattice: Lattice,
    pub layout: LatticeLayout,
}

/// The cube side that gives `density` samples per input voxel of `spacing`:
/// a³ = samples_per_cube · sx·sy·sz / ρ.
pub fn cube_side(kind: LatticeKind, density: f64, spacing: [f64; 3]) -> Result<f64, VolumeError> {
    if !(density.is_finite() && density > 0.0) {
        return Err(VolumeError::Invalid(format!(
            "lattice density must be a finite number > 0, got {density}"
        )));
    }
    if spacing.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(VolumeError::Invalid(format!(
            "spacing must be three finite numbers > 0, got {spacing:?}"
        )));
    }
    let cell = spacing[0] * spacing[1] * spacing[2];
    Ok((kind.samples_per_cube() as f64 * cell / density).cbrt())
}

/// Places a lattice of `kind` with cube side `a` over the world box [0, world_max].
pub fn place(kind: LatticeKind, a: f64, world_max: [f64; 3]) -> Result<Placement, VolumeError> {
    let lattice = Lattice::new(kind, a, [0.0; 3])?;
    let h = lattice.unit_length();
    // A point that lies on the far face up to rounding still belongs to the box.
    let hi = world_max.map(|w| (w / h + 1e-9).floor() as i64);
    let layout = LatticeLayout::new(kind, [0; 3], hi)?;
    Ok(Placement { lattice, layout })
}

/// `cube_side` then `place`: the lattice for a volume of `spacing` over [0, world_max].
pub fn place_with_density(
    kind: LatticeKind,
    density: f64,
    spacing: [f64; 3],
    world_max: [f64; 3],
) -> Result<Placement, VolumeError> {
    place(kind, cube_side(kind, density, spacing)?, world_max)
}
