//! Ingest of real volumes: raw sample files, NIfTI-1 (.nii, .nii.gz), NRRD (.nrrd),
//! MetaImage (.mha, .mhd), VTK image data (.vti) and DICOM series (a directory or a zip of slices) into a `CubicVolume` (f32 samples, x
//! fastest), and lattice files (already on BCC/FCC) into a `LatticeVolume`.
//!
//! Every format is decoded by the same streaming reader (`sample`), so all share the
//! checks: dims ≥ 1, at most `MAX_SAMPLES` samples, exactly dims × sample size bytes of
//! data (trailing bytes are an error too), finite samples, finite positive spacing.
//! Formats are told apart by extension (`load_path`) or by magic bytes (`parse_bytes`):
//! NRRD starts with "NRRD", NIfTI-1 has "n+1\0" at byte 344, gzip-compressed NIfTI starts
//! with the gzip magic 1f 8b, a zip (of DICOM slices) with "PK\3\4", VTK XML with
//! "<?xml" or "<VTKFile". A directory is a
//! DICOM series. Anything else is raw and needs a `RawSpec` (gzip is
//! understood inside NIfTI and NRRD only, not around raw data). Data given with a raw
//! spec is raw whatever its first bytes look like; a file named .nii, .nii.gz, .nrrd or
//! .nhdr is read by its own header.

mod archive;
mod dicom;
mod dicom_lengths;
mod gzip;
mod lattice_raw;
mod metaimage;
mod nii;
mod nrrd;
mod raw;
mod sample;
mod scanner;
mod vti;

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

pub use dicom::read_dicom_series;
pub use lattice_raw::{layout_for, read_lattice_raw};
pub use metaimage::read_metaimage;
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
    Vti,
    /// Gzip data that does not (visibly) hold a NIfTI-1 file.
    OtherGzip,
    /// A zip: the slices of a DICOM series.
    Zip,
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
    if prefix.starts_with(archive::ZIP_MAGIC) {
        return Sniffed::Zip;
    }
    if vti::has_magic(prefix) {
        return Sniffed::Vti;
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

/// A volume from bytes in memory (an HTTP body): NIfTI-1 (plain or gzip) and NRRD are
/// recognised by their magic bytes; anything else is raw and needs `raw`.
pub fn parse_bytes(bytes: &[u8], raw: Option<&RawSpec>) -> Result<CubicVolume, VolumeError> {
    if let Some(spec) = raw {
        return parse_raw(bytes, spec);
    }
    match sniff(bytes) {
        Sniffed::Nifti | Sniffed::OtherGzip => {
            nii::read_nifti_from(bytes, "the NIfTI data", MAX_SAMPLES)
        }
        Sniffed::Nrrd => nrrd::read_nrrd_from(bytes, "the NRRD data", MAX_SAMPLES),
        Sniffed::MetaImage => {
            metaimage::read_metaimage_from(bytes, "the MetaImage data", None, MAX_SAMPLES)
        }
        Sniffed::Vti => vti::read_vti_from(bytes, "the VTK data", MAX_SAMPLES),
        Sniffed::Zip => read_dicom_series(
            archive::zip_members(std::io::Cursor::new(bytes), MAX_SAMPLES)?,
            MAX_SAMPLES,
        ),
        Sniffed::Unknown => Err(VolumeError::UnknownFormat {
            what: "the data".into(),
        }),
    }
}

/// A volume from a stream named `name` in messages (an upload: never a server path), of
/// at most `max_samples` samples, refused from its header or raw spec before any sample
/// is decoded. With `raw` the data is raw; without, NIfTI-1 (plain or gzip) or NRRD by
/// its magic bytes.
pub fn read_stream<R: Read>(
    mut reader: R,
    raw: Option<&RawSpec>,
    max_samples: u64,
    name: &str,
) -> Result<CubicVolume, VolumeError> {
    if let Some(spec) = raw {
        return raw::read_raw_from(reader, spec, name, max_samples);
    }
    let mut prefix = Vec::new();
    (&mut reader)
        .take(SNIFF_BYTES)
        .read_to_end(&mut prefix)
        .map_err(|e| sample::io_error(name, e))?;
    let kind = sniff(&prefix);
    let whole = BufReader::with_capacity(FILE_BUFFER, std::io::Cursor::new(prefix).chain(reader));
    match kind {
        Sniffed::Nifti | Sniffed::OtherGzip => nii::read_nifti_from(whole, name, max_samples),
        Sniffed::Nrrd => nrrd::read_nrrd_from(whole, name, max_samples),
        // An upload is one file: a header naming another is refused, never read.
        Sniffed::MetaImage => metaimage::read_metaimage_from(whole, name, None, max_samples),
        Sniffed::Vti => vti::read_vti_from(whole, name, max_samples),
        Sniffed::Zip => {
            let bytes = archive::read_capped(whole, max_samples, name)?;
            read_dicom_series(
                archive::zip_members(std::io::Cursor::new(bytes), max_samples)?,
                max_samples,
            )
        }
        Sniffed::Unknown => Err(VolumeError::UnknownFormat { what: name.into() }),
    }
}

/// A volume from a file. .nii and .nii.gz are NIfTI-1, .nrrd and .nhdr NRRD, .mha and .mhd
/// MetaImage, .vti VTK image data; other names
/// are recognised by their magic bytes like `parse_bytes`, and are otherwise raw, which
/// needs `raw`. The file is streamed, never held whole in memory.
pub fn load_path(path: &Path, raw: Option<&RawSpec>) -> Result<CubicVolume, VolumeError> {
    if path.is_dir() {
        return read_dicom_series(archive::directory_files(path, MAX_SAMPLES)?, MAX_SAMPLES);
    }
    let name = path.display().to_string();
    let lower = name.to_ascii_lowercase();
    if lower.ends_with(".nii") || lower.ends_with(".nii.gz") {
        let file = BufReader::with_capacity(FILE_BUFFER, open(path)?);
        return nii::read_nifti_from(file, &name, MAX_SAMPLES);
    }
    if lower.ends_with(".nrrd") || lower.ends_with(".nhdr") {
        let file = BufReader::with_capacity(FILE_BUFFER, open(path)?);
        return nrrd::read_nrrd_from(file, &name, MAX_SAMPLES);
    }
    if lower.ends_with(".mha") || lower.ends_with(".mhd") {
        // A .mhd names its data file relative to itself.
        let file = BufReader::with_capacity(FILE_BUFFER, open(path)?);
        return metaimage::read_metaimage_from(file, &name, path.parent(), MAX_SAMPLES);
    }
    if lower.ends_with(".vti") {
        return vti::read_vti_from(open(path)?, &name, MAX_SAMPLES);
    }
    match raw {
        Some(spec) => raw::read_raw_file(open(path)?, spec, &name, MAX_SAMPLES),
        None => read_stream(open(path)?, raw, MAX_SAMPLES, &name),
    }
}

fn open(path: &Path) -> Result<File, VolumeError> {
    File::open(path).map_err(|e| VolumeError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}
