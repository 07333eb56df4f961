//! Raw volumes: headerless sample bytes, x fastest, described by a `RawSpec`.

use std::io::Read;

use serde::{Deserialize, Serialize};

use super::sample::{self, DType, Endian, Scale};
use crate::volume::{CubicVolume, VolumeError};

/// What a raw file holds: dims (x, y, z), sample type, byte order and world spacing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSpec {
    pub dims: [usize; 3],
    pub dtype: DType,
    pub endian: Endian,
    pub spacing: [f64; 3],
}

impl RawSpec {
    /// Samples described, after the size checks.
    pub fn sample_count(&self) -> Result<usize, VolumeError> {
        sample::check_spacing(self.spacing)?;
        sample::sample_count(self.dims, 1)
    }

    /// Bytes of sample data described, after the size checks.
    pub fn byte_count(&self) -> Result<u64, VolumeError> {
        Ok(self.sample_count()? as u64 * self.dtype.size() as u64)
    }
}

/// A raw volume held in memory; `bytes.len()` must be exactly dims × sample size.
pub fn parse_raw(bytes: &[u8], spec: &RawSpec) -> Result<CubicVolume, VolumeError> {
    let expected = spec.byte_count()?;
    if bytes.len() as u64 != expected {
        return Err(VolumeError::ByteCount {
            expected,
            got: bytes.len() as u64,
        });
    }
    read_raw(bytes, spec)
}

/// A raw volume streamed from `reader` (a file, a request body) until it ends; the
/// stream must hold exactly dims × sample size bytes.
pub fn read_raw<R: Read>(reader: R, spec: &RawSpec) -> Result<CubicVolume, VolumeError> {
    read_raw_from(reader, spec, "the raw input", sample::MAX_SAMPLES)
}

/// A raw volume of at most `max_samples` samples, refused from its spec otherwise.
pub(crate) fn read_raw_from<R: Read>(
    reader: R,
    spec: &RawSpec,
    name: &str,
    max_samples: u64,
) -> Result<CubicVolume, VolumeError> {
    read_raw_reserved(reader, spec, name, max_samples, None)
}

/// `read_raw_from` of a file of `len` bytes: when that is the spec's byte count, its
/// samples are read into one allocation of the right size.
pub(crate) fn read_raw_file(
    file: std::fs::File,
    spec: &RawSpec,
    name: &str,
    max_samples: u64,
) -> Result<CubicVolume, VolumeError> {
    let len = file.metadata().ok().map(|m| m.len());
    #[cfg(unix)]
    if spec.dtype == DType::F32 && len == Some(spec.byte_count()?) {
        let count = spec.sample_count()?;
        sample::check_decoded(count, spec.dtype, max_samples)?;
        let data = sample::read_f32_file(&file, count, spec.endian)
            .map_err(|f| sample::failure(name, f))?;
        return data.into_volume(spec.dims, spec.spacing);
    }
    read_raw_reserved(file, spec, name, max_samples, len)
}

fn read_raw_reserved<R: Read>(
    reader: R,
    spec: &RawSpec,
    name: &str,
    max_samples: u64,
    len: Option<u64>,
) -> Result<CubicVolume, VolumeError> {
    let count = spec.sample_count()?;
    sample::check_decoded(count, spec.dtype, max_samples)?;
    let exact = len == Some(spec.byte_count()?);
    let data = sample::read_samples_into(
        reader,
        count,
        spec.dtype,
        spec.endian,
        Scale::IDENTITY,
        exact,
    )
    .map_err(|f| sample::failure(name, f))?;
    data.into_volume(spec.dims, spec.spacing)
}
