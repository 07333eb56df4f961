//! Ingest of real volumes: raw sample files, NIfTI-1 (.nii, .nii.gz), NRRD (.nrrd) and
//! MetaImage (.mha, .mhd) into a `CubicVolume` (f32 samples, x fastest), and lattice files
//! (already on BCC/FCC) into a `LatticeVolume`.
//!
//! Every format is decoded by the same streaming reader (`sample`), so all share the
//! checks: dims ≥ 1, at most `MAX_SAMPLES` samples, exactly dims × sample size bytes of
//! data (trailing bytes are an error too), finite samples, finite positive spacing.
//! Formats are told apart by extension (`load_path`) or by magic bytes (`parse_bytes`):
//! NRRD starts with "NRRD", NIfTI-1 has "n+1\0" at byte 344, gzip-compressed NIfTI starts
//! with the gzip magic 1f 8b, MetaImage with its `ObjectType` or `NDims` key. A MetaImage
//! header whose samples are in a separate file (.mhd) is read by `load_path` only, which
//! resolves that file beside the header. Anything else is raw and needs a `RawSpec` (gzip is
//! understood inside NIfTI and NRRD only, and zlib inside MetaImage, not around raw data).
//! A raw spec given with a NIfTI, NRRD or MetaImage file is ignored: the file's own header
//! describes it.

mod gzip;
mod lattice_raw;
mod metaimage;
mod nii;
mod nrrd;
mod raw;
mod sample;

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

pub use lattice_raw::{layout_for, read_lattice_raw};
pub use nii::read_nifti;
pub use nrrd::{parse_nrrd_header, read_nrrd, NrrdEncoding, NrrdHeader};
pub use raw::{parse_raw, read_raw, RawSpec};
pub(crate) use sample::first_non_finite;
pub use sample::{DType, Endian, MAX_SAMPLES};

use super::{CubicVolume, VolumeError};

/// Bytes read from the start of a file to recognise its format.
const SNIFF_BYTES: u64 = 64 * 1024;
/// Read buffer for files.
const FILE_BUFFER: usize = 1 << 20;

/// What the first bytes of some data say it is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sniffed {
    Nifti,
    Nrrd,
    MetaImage,
    /// Gzip data that does not (visibly) hold a NIfTI-1 file.
    OtherGzip,
    Unknown,
}

fn sniff(prefix: &[u8]) -> Sniffed {
    if prefix.starts_with(nrrd::MAGIC) {
        return Sniffed::Nrrd;
    }
    if nii::has_magic(prefix) {
        return Sniffed::Nifti;
    }
    if metaimage::has_magic(prefix) {
        return Sniffed::MetaImage;
    }
    if prefix.starts_with(&gzip::MAGIC) {
        let mut inner = Vec::new();
        // A prefix cut mid-stream fails to decompress at its end; what came before counts.
        let _ = gzip::Gunzip::new(prefix).take(348).read_to_end(&mut inner);
        return if nii::has_magic(&inner) {
            Sniffed::Nifti
        } else {
            Sniffed::OtherGzip
        };
    }
    Sniffed::Unknown
}

/// A volume from bytes in memory (an HTTP body): NIfTI-1 (plain or gzip), NRRD and
/// MetaImage (data after the header only) are recognised by their magic bytes; anything
/// else is raw and needs `raw`.
pub fn parse_bytes(bytes: &[u8], raw: Option<&RawSpec>) -> Result<CubicVolume, VolumeError> {
    match (sniff(bytes), raw) {
        (Sniffed::Nifti, _) | (Sniffed::OtherGzip, None) => {
            nii::read_nifti_from(bytes, "the NIfTI data")
        }
        (Sniffed::Nrrd, _) => nrrd::read_nrrd_from(bytes, "the NRRD data"),
        (Sniffed::MetaImage, _) => {
            metaimage::read_metaimage_from(bytes, "the MetaImage data", None)
        }
        (Sniffed::OtherGzip | Sniffed::Unknown, Some(spec)) => parse_raw(bytes, spec),
        (Sniffed::Unknown, None) => Err(VolumeError::UnknownFormat {
            what: "the data".into(),
        }),
    }
}

/// A volume from a file on the local machine (the command line). .nii and .nii.gz are
/// NIfTI-1, .nrrd and .nhdr NRRD, .mha and .mhd MetaImage (a detached data file is read
/// from beside the header); other names are recognised by their magic bytes like
/// `parse_bytes`, and are otherwise raw, which needs `raw`. The file is streamed, never
/// held whole in memory.
pub fn load_path(path: &Path, raw: Option<&RawSpec>) -> Result<CubicVolume, VolumeError> {
    load(path, raw, path.parent())
}

/// A volume from an uploaded file (the server): as `load_path`, but the upload is the
/// whole volume, so a MetaImage header naming a separate data file is refused.
pub fn load_upload(path: &Path, raw: Option<&RawSpec>) -> Result<CubicVolume, VolumeError> {
    load(path, raw, None)
}

fn load(
    path: &Path,
    raw: Option<&RawSpec>,
    header_dir: Option<&Path>,
) -> Result<CubicVolume, VolumeError> {
    let name = path.display().to_string();
    let lower = name.to_ascii_lowercase();
    let by_name = if lower.ends_with(".nii") || lower.ends_with(".nii.gz") {
        Sniffed::Nifti
    } else if lower.ends_with(".nrrd") || lower.ends_with(".nhdr") {
        Sniffed::Nrrd
    } else if lower.ends_with(".mha") || lower.ends_with(".mhd") {
        Sniffed::MetaImage
    } else {
        let mut prefix = Vec::new();
        open(path)?
            .take(SNIFF_BYTES)
            .read_to_end(&mut prefix)
            .map_err(|e| sample::io_error(&name, e))?;
        sniff(&prefix)
    };
    let file = BufReader::with_capacity(FILE_BUFFER, open(path)?);
    match (by_name, raw) {
        (Sniffed::Nifti, _) | (Sniffed::OtherGzip, None) => nii::read_nifti_from(file, &name),
        (Sniffed::Nrrd, _) => nrrd::read_nrrd_from(file, &name),
        (Sniffed::MetaImage, _) => metaimage::read_metaimage_from(file, &name, header_dir),
        (Sniffed::OtherGzip | Sniffed::Unknown, Some(spec)) => {
            raw::read_raw_from(file, spec, &name)
        }
        (Sniffed::Unknown, None) => Err(VolumeError::UnknownFormat { what: name }),
    }
}

fn open(path: &Path) -> Result<File, VolumeError> {
    File::open(path).map_err(|e| VolumeError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}
