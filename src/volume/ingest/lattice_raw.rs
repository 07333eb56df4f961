//! Lattice files: volumes already sampled on a BCC or FCC lattice (or CC), stored
//! interleaved as the lattice's cubic cosets.
//!
//! Layout: a headerless body holding the cosets one after another in the order of
//! `LatticeKind::cosets()` — BCC (0,0,0), (1,1,1); FCC (0,0,0), (1,1,0), (1,0,1), (0,1,1);
//! CC just (0,0,0) — each coset an n_x × n_y × n_z grid stored x fastest, all cosets with
//! the same dims. With cube side `a` (the isotropic spacing), sample (i, j, k) of the
//! coset with offset o sits at world (2·(i, j, k) + o)·a/2 for BCC and FCC, i.e. at
//! lattice point 2·(i, j, k) + o in doubled lattice units with the lattice origin at
//! world 0 (for CC at (i, j, k)·a). This is exactly the storage of a `LatticeGrid` over
//! the lattice box [0, stride·n − 1] per axis, so the bytes become the grid as they are.

use std::io::Read;

use super::sample::{self, DType, Endian, Scale};
use crate::lattice::{Lattice, LatticeGrid, LatticeKind, LatticeLayout};
use crate::volume::{LatticeVolume, VolumeError};

/// A lattice volume streamed from `reader`, which must hold exactly the samples of every
/// coset (see the module doc for the layout).
pub fn read_lattice_raw<R: Read>(
    reader: R,
    kind: LatticeKind,
    dims_per_coset: [usize; 3],
    dtype: DType,
    endian: Endian,
    spacing_a: f64,
) -> Result<LatticeVolume, VolumeError> {
    let lattice = Lattice::new(kind, spacing_a, [0.0; 3])?;
    let count = sample::sample_count(dims_per_coset, kind.cosets().len())?;
    let layout = layout_for(kind, dims_per_coset)?;
    let data = sample::read_samples(reader, count, dtype, endian, Scale::IDENTITY)
        .map_err(|f| sample::failure("the lattice input", f))?
        .data;
    let grid = LatticeGrid::from_vec(layout, data).ok_or_else(|| {
        VolumeError::Invalid(format!(
            "the lattice layout for {kind:?} cosets of dims {dims_per_coset:?} does not hold \
             {count} samples"
        ))
    })?;
    for (c, coset) in grid.layout().cosets().iter().enumerate() {
        let len = coset.dims.iter().product::<usize>();
        // The cosets tile the grid's data exactly, so the range is always inside it.
        let samples = grid.data().get(coset.base..coset.base + len).unwrap_or(&[]);
        if let Some((index, value)) = sample::first_non_finite(samples, coset.dims) {
            return Err(VolumeError::LatticeNotFinite {
                coset: c,
                index,
                value,
            });
        }
    }
    Ok(LatticeVolume { lattice, grid })
}

/// The layout whose every coset has dims `n`: the lattice box [0, stride·n − 1] per axis.
pub fn layout_for(kind: LatticeKind, n: [usize; 3]) -> Result<LatticeLayout, VolumeError> {
    let stride = kind.coset_stride();
    // n ≤ MAX_SAMPLES was checked, so stride·n fits an i64.
    let hi = n.map(|d| stride * d as i64 - 1);
    Ok(LatticeLayout::new(kind, [0; 3], hi)?)
}
