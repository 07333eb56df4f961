//! The volume a job renders, resolved from the scene's `volume`.

use std::sync::Arc;

use crate::geometry::Affine;
use crate::volume::ingest::{load_path, read_lattice_raw, RawSpec};
use crate::volume::synthetic::SyntheticSpec;
use crate::volume::{CubicVolume, LatticeVolume};

use super::scene::{Endian, FileVolume, VolumeSpec};
use super::JobError;

/// A job's input volume.
#[derive(Debug, Clone)]
pub enum VolumeInput {
    /// An analytic volume, sampled straight onto the lattice.
    Synthetic(SyntheticSpec),
    /// A volume on a cubic grid (raw, NIfTI, NRRD), resampled onto the lattice.
    Cubic(Arc<CubicVolume>),
    /// A volume already sampled on a lattice.
    Lattice(Arc<LatticeVolume>),
}

impl VolumeInput {
    /// The world box [0, max] outside which the volume is empty.
    pub fn world_max(&self) -> [f64; 3] {
        match self {
            VolumeInput::Synthetic(s) => s.world_max(),
            VolumeInput::Cubic(v) => v.world_max(),
            VolumeInput::Lattice(v) => {
                let hi = v.grid.layout().hi();
                let h = v.lattice.unit_length();
                hi.map(|c| c as f64 * h)
            }
        }
    }

    /// World → scanner RAS: the file's placement for a cubic input, the identity for
    /// synthetic volumes and lattice files (whose world is their scanner space).
    pub fn to_scanner(&self) -> Affine {
        match self {
            VolumeInput::Cubic(v) => v.to_scanner,
            VolumeInput::Synthetic(_) | VolumeInput::Lattice(_) => Affine::IDENTITY,
        }
    }

    /// The analytic volume, when the input is synthetic.
    pub fn synthetic(&self) -> Option<&SyntheticSpec> {
        match self {
            VolumeInput::Synthetic(s) => Some(s),
            _ => None,
        }
    }
}

/// The raw-file description of a `{"file": …}` volume, when it has one.
fn raw_spec(f: &FileVolume) -> Option<RawSpec> {
    Some(RawSpec {
        dims: f.dims?,
        dtype: f.dtype?,
        endian: f.endian.unwrap_or(Endian::Little),
        spacing: f.spacing.unwrap_or([1.0; 3]),
    })
}

/// Resolves a synthetic or file volume. Ids name volumes stored by the server, which
/// resolves them itself.
pub fn load_volume(spec: &VolumeSpec) -> Result<VolumeInput, JobError> {
    match spec {
        VolumeSpec::Synthetic(v) => Ok(VolumeInput::Synthetic(SyntheticSpec::from_json(
            &v.to_string(),
        )?)),
        VolumeSpec::File(f) => match (f.lattice, raw_spec(f)) {
            (Some(kind), Some(raw)) => {
                if raw.spacing.iter().any(|&s| s != raw.spacing[0]) {
                    return Err(JobError::Unsupported(format!(
                        "a lattice file has one cube side: spacing must be equal on all axes, got {:?}",
                        raw.spacing
                    )));
                }
                let file = std::fs::File::open(&f.path).map_err(|e| {
                    JobError::Unsupported(format!("cannot open {}: {e}", f.path.display()))
                })?;
                let reader = std::io::BufReader::new(file);
                let v = read_lattice_raw(
                    reader,
                    kind,
                    raw.dims,
                    raw.dtype,
                    raw.endian,
                    raw.spacing[0],
                )?;
                Ok(VolumeInput::Lattice(Arc::new(v)))
            }
            (Some(_), None) => Err(JobError::Unsupported(
                "a lattice file needs \"dims\" (per coset) and \"dtype\"".into(),
            )),
            (None, raw) => Ok(VolumeInput::Cubic(Arc::new(load_path(
                &f.path,
                raw.as_ref(),
            )?))),
        },
        VolumeSpec::Id(id) => Err(JobError::Unsupported(format!(
            "volume id '{id}' names a volume stored by the server: use it over HTTP, or give \
             {{\"file\": {{\"path\": …}}}} or {{\"synthetic\": {{…}}}} on the command line"
        ))),
    }
}
