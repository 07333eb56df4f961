//! DICOM series, as scanners write them: one file per slice, in a directory or a zip.
//! Slices are sorted by Image Position (Patient) along the slice normal (the cross product
//! of Image Orientation (Patient)'s row and column directions), the slice step comes from
//! the positions, and Rescale Slope/Intercept are applied per slice (CT in HU). The
//! series' placement in the patient's LPS frame becomes `to_scanner` in RAS.
//!
//! Sample (i, j, k) (column, row, slice) lies at world (i·Δc, j·Δr, k·Δs), with Pixel
//! Spacing = (Δr, Δc) and Δs the distance between successive slices.

use dicom_dictionary_std::tags;
use dicom_object::file::ReadPreamble;
use dicom_object::{DefaultDicomObject, OpenFileOptions, Tag};
use dicom_pixeldata::PixelDecoder;

use super::sample::{self, DType};
use crate::geometry::{cross, dot, length, sub, Affine};
use crate::volume::{CubicVolume, VolumeError};

/// Relative difference of slice steps (or of orientations) still taken as one regular
/// series: the positions are written as decimal strings of a few digits.
const TOLERANCE: f64 = 1e-3;

/// The transfer syntaxes the built-in pixel codecs decode.
pub(crate) const SUPPORTED_SYNTAXES: &str = "implicit and explicit VR little endian, \
    explicit VR big endian, deflated explicit VR little endian, RLE lossless, JPEG baseline, \
    extended and lossless";

/// One slice: where it is, what it holds.
struct Slice {
    name: String,
    series: String,
    rows: usize,
    columns: usize,
    position: [f64; 3],
    /// Row direction (along increasing column index), then column direction.
    orientation: [[f64; 3]; 2],
    /// (between rows, between columns), mm.
    pixel_spacing: [f64; 2],
    object: DefaultDicomObject,
}

fn bad(message: String) -> VolumeError {
    VolumeError::Dicom(message)
}

/// A series from its files' bytes, each with the name used in messages, of at most
/// `max_samples` samples. Files that are not DICOM (no "DICM" after the 128-byte preamble)
/// and DICOMDIR indexes are skipped.
pub fn read_dicom_series(
    files: Vec<(String, Vec<u8>)>,
    max_samples: u64,
) -> Result<CubicVolume, VolumeError> {
    let mut slices = Vec::new();
    for (name, bytes) in files {
        if !is_dicom(&bytes) || name.rsplit('/').next() == Some("DICOMDIR") {
            continue;
        }
        slices.push(parse_slice(name, &bytes, max_series_bytes(max_samples))?);
    }
    assemble(slices, max_samples)
}

/// Whether `bytes` start like a DICOM file: a 128-byte preamble, then "DICM".
pub(crate) fn is_dicom(bytes: &[u8]) -> bool {
    bytes.get(128..132) == Some(b"DICM")
}

fn parse_slice(name: String, bytes: &[u8], max_bytes: u64) -> Result<Slice, VolumeError> {
    super::dicom_lengths::check_declared_lengths(&name, &bytes[128..], max_bytes)?;
    let object = OpenFileOptions::new()
        .read_preamble(ReadPreamble::Never)
        .from_reader(&bytes[128..])
        .map_err(|e| bad(format!("{name} is not a readable DICOM file: {e}")))?;
    let text = |tag: Tag, what: &str| -> Result<String, VolumeError> {
        object
            .element(tag)
            .ok()
            .and_then(|e| e.to_str().ok())
            .map(|s| s.trim().to_string())
            .ok_or_else(|| bad(format!("{name} lacks {what}")))
    };
    let floats = |tag: Tag, what: &str, n: usize| -> Result<Vec<f64>, VolumeError> {
        let v = object
            .element(tag)
            .ok()
            .and_then(|e| e.to_multi_float64().ok())
            .ok_or_else(|| bad(format!("{name} lacks {what}")))?;
        if v.len() == n && v.iter().all(|x| x.is_finite()) {
            Ok(v)
        } else {
            Err(bad(format!(
                "{name}: {what} must be {n} finite numbers, got {v:?}"
            )))
        }
    };
    let int = |tag: Tag, what: &str| -> Result<usize, VolumeError> {
        object
            .element(tag)
            .ok()
            .and_then(|e| e.to_int::<u32>().ok())
            .map(|v| v as usize)
            .ok_or_else(|| bad(format!("{name} lacks {what}")))
    };
    let frames = object
        .element(tags::NUMBER_OF_FRAMES)
        .ok()
        .and_then(|e| e.to_int::<u32>().ok())
        .unwrap_or(1);
    if frames != 1 {
        return Err(bad(format!(
            "{name} holds {frames} frames: only single-frame slices (one file per slice) are \
             supported"
        )));
    }
    let samples_per_pixel = object
        .element(tags::SAMPLES_PER_PIXEL)
        .ok()
        .and_then(|e| e.to_int::<u32>().ok())
        .unwrap_or(1);
    if samples_per_pixel != 1 {
        return Err(bad(format!(
            "{name} has {samples_per_pixel} samples per pixel: only greyscale images are \
             supported"
        )));
    }
    let position = floats(tags::IMAGE_POSITION_PATIENT, "Image Position (Patient)", 3)?;
    let orientation = floats(
        tags::IMAGE_ORIENTATION_PATIENT,
        "Image Orientation (Patient)",
        6,
    )?;
    let pixel_spacing = floats(tags::PIXEL_SPACING, "Pixel Spacing", 2)?;
    if pixel_spacing.iter().any(|&s| s <= 0.0) {
        return Err(bad(format!(
            "{name}: Pixel Spacing must be > 0, got {pixel_spacing:?}"
        )));
    }
    let unit = |v: &[f64]| {
        let d = [v[0], v[1], v[2]];
        let l = length(d);
        (l > 0.5 && l < 1.5).then(|| d.map(|c| c / l))
    };
    let (Some(row), Some(column)) = (unit(&orientation[..3]), unit(&orientation[3..])) else {
        return Err(bad(format!(
            "{name}: Image Orientation (Patient) must be two unit vectors, got {orientation:?}"
        )));
    };
    Ok(Slice {
        series: text(tags::SERIES_INSTANCE_UID, "a Series Instance UID")?,
        rows: int(tags::ROWS, "Rows")?,
        columns: int(tags::COLUMNS, "Columns")?,
        position: [position[0], position[1], position[2]],
        orientation: [row, column],
        pixel_spacing: [pixel_spacing[0], pixel_spacing[1]],
        object,
        name,
    })
}

/// Checks that the slices are one regular series, sorts them and decodes their samples.
fn assemble(mut slices: Vec<Slice>, max_samples: u64) -> Result<CubicVolume, VolumeError> {
    if slices.len() < 2 {
        return Err(bad(format!(
            "found {} DICOM slice(s): a volume needs at least 2 slices of one series",
            slices.len()
        )));
    }
    let first = &slices[0];
    let normal = cross(first.orientation[0], first.orientation[1]);
    for s in &slices[1..] {
        let same_grid = s.rows == first.rows
            && s.columns == first.columns
            && (0..2).all(|a| {
                (s.pixel_spacing[a] - first.pixel_spacing[a]).abs()
                    <= TOLERANCE * first.pixel_spacing[a]
            })
            && (0..2).all(|a| length(sub(s.orientation[a], first.orientation[a])) <= TOLERANCE);
        if s.series != first.series || !same_grid {
            return Err(bad(format!(
                "{} and {} are not one series (Series Instance UID, size, pixel spacing or \
                 orientation differ): upload one series at a time",
                first.name, s.name
            )));
        }
    }
    slices.sort_by(|a, b| dot(a.position, normal).total_cmp(&dot(b.position, normal)));
    let depth: Vec<f64> = slices.iter().map(|s| dot(s.position, normal)).collect();
    let n = slices.len();
    let step = (depth[n - 1] - depth[0]) / (n - 1) as f64;
    for k in 1..n {
        if depth[k] - depth[k - 1] <= TOLERANCE * step.abs().max(1e-6) {
            return Err(bad(format!(
                "{} and {} lie at the same position: a series holds each slice once",
                slices[k - 1].name,
                slices[k].name
            )));
        }
    }
    for k in 1..n {
        let gap = depth[k] - depth[k - 1];
        if (gap - step).abs() > 0.01 * step {
            return Err(bad(format!(
                "uneven slice spacing: {:.4} mm between {} and {}, against {:.4} mm on \
                 average: slices are missing, or the series is not regular",
                gap,
                slices[k - 1].name,
                slices[k].name,
                step
            )));
        }
    }
    let (rows, columns) = (slices[0].rows, slices[0].columns);
    let dims = [columns, rows, n];
    // Refused from the headers, before any pixel data is decoded.
    let count = sample::sample_count(dims, 1)?;
    sample::check_decoded(count, DType::I16, max_samples)?;
    let mut data = Vec::with_capacity(columns * rows * n);
    for s in &slices {
        data.extend(decode(s)?);
    }
    // The step between slices as a vector: a gantry tilt makes it leave the normal.
    let slice_step = sub(slices[n - 1].position, slices[0].position).map(|c| c / (n - 1) as f64);
    let spacing = [
        slices[0].pixel_spacing[1],
        slices[0].pixel_spacing[0],
        length(slice_step),
    ];
    let [row, column] = slices[0].orientation;
    // LPS → RAS negates x and y.
    let ras = |v: [f64; 3]| [-v[0], -v[1], v[2]];
    let to_scanner = Affine::from_columns(
        [
            ras(row),
            ras(column),
            ras(slice_step.map(|c| c / spacing[2])),
        ],
        ras(slices[0].position),
    );
    let volume = sample::finite_volume(dims, spacing, data)?;
    Ok(CubicVolume {
        to_scanner,
        ..volume
    })
}

/// A slice's samples, rescaled (Rescale Slope/Intercept), columns fastest.
fn decode(s: &Slice) -> Result<Vec<f32>, VolumeError> {
    let syntax = s.object.meta().transfer_syntax().trim_end_matches('\0');
    let pixels = s.object.decode_pixel_data().map_err(|e| {
        bad(format!(
            "cannot decode the pixel data of {} (transfer syntax {syntax}): {e}; supported \
             are {SUPPORTED_SYNTAXES}",
            s.name
        ))
    })?;
    let values: Vec<f32> = pixels
        .to_vec()
        .map_err(|e| bad(format!("cannot convert the pixel data of {}: {e}", s.name)))?;
    if values.len() != s.rows * s.columns {
        return Err(bad(format!(
            "{} holds {} samples, expected Rows × Columns = {}",
            s.name,
            values.len(),
            s.rows * s.columns
        )));
    }
    Ok(values)
}

/// The largest number of bytes the files of a series of at most `max_samples` samples may
/// hold together: every sample as f64, plus headers.
pub(crate) fn max_series_bytes(max_samples: u64) -> u64 {
    max_samples * 8 + (64 << 20)
}
