//! MetaImage (ITK's format): a text header of `Key = Value` lines ending with
//! `ElementDataFile`, then the samples: in the same file after that line (`.mha`,
//! `ElementDataFile = LOCAL`) or in a separate file named there, resolved relative to the
//! header (`.mhd`, command line only: an upload is one file).
//!
//! Read fields: `NDims` (must be 3), `DimSize`, `ElementType` (MET_UCHAR, MET_CHAR,
//! MET_USHORT, MET_SHORT, MET_UINT, MET_INT, MET_FLOAT, MET_DOUBLE), `ElementSpacing` (else
//! `ElementSize`, else 1), `BinaryDataByteOrderMSB`/`ElementByteOrderMSB`, `CompressedData`
//! (zlib), `BinaryData` (must be True), `ElementNumberOfChannels` (must be 1), `HeaderSize`
//! (only 0). `TransformMatrix` (the three axes' directions, one after the other, as ITK
//! writes them) and `Offset` place the samples in ITK's LPS space, hence `to_scanner` in
//! RAS. Other keys are skipped.

use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};

use super::gzip::Inflate;
use super::sample::{self, DType, Endian, Scale};
use super::scanner::{self, NrrdSpace};
use crate::geometry::Affine;
use crate::volume::{CubicVolume, VolumeError};

/// Headers longer than this are taken to be something else than a header.
const MAX_HEADER_BYTES: usize = 1 << 20;

const SUPPORTED_TYPES: &str =
    "MET_UCHAR, MET_CHAR, MET_USHORT, MET_SHORT, MET_UINT, MET_INT, MET_FLOAT, MET_DOUBLE";

/// Whether `prefix` (the first bytes of some data) starts like a MetaImage header: its
/// first key is one MetaIO writes first.
pub(crate) fn has_magic(prefix: &[u8]) -> bool {
    let text = String::from_utf8_lossy(&prefix[..prefix.len().min(64)]);
    let key = text.trim_start().split('=').next().unwrap_or("").trim();
    matches!(key, "ObjectType" | "NDims")
}

/// Where the samples are.
#[derive(Debug, Clone, PartialEq, Eq)]
enum DataFile {
    /// After the header, in the same stream.
    Local,
    /// In a separate file, named relative to the header.
    Detached(String),
}

/// What a MetaImage header says about its volume.
#[derive(Debug, Clone, PartialEq)]
struct MetaHeader {
    dtype: DType,
    dims: [usize; 3],
    spacing: [f64; 3],
    endian: Endian,
    compressed: bool,
    data_file: DataFile,
    to_scanner: Affine,
}

fn bad_line(line: usize, message: String) -> VolumeError {
    VolumeError::MetaImageHeader { line, message }
}

/// A MetaImage volume from a stream holding its header and its samples (`.mha`,
/// `ElementDataFile = LOCAL`).
pub fn read_metaimage<R: BufRead>(reader: R) -> Result<CubicVolume, VolumeError> {
    read_metaimage_from(reader, "the MetaImage input", None, sample::MAX_SAMPLES)
}

/// A MetaImage volume from a stream. `header_dir` is the directory a detached data file is
/// resolved in; without it only `ElementDataFile = LOCAL` is accepted.
pub(crate) fn read_metaimage_from<R: BufRead>(
    mut reader: R,
    name: &str,
    header_dir: Option<&Path>,
    max_samples: u64,
) -> Result<CubicVolume, VolumeError> {
    let header = read_header(&mut reader, name)?;
    let count = sample::sample_count(header.dims, 1)?;
    sample::check_decoded(count, header.dtype, max_samples)?;
    match (&header.data_file, header_dir) {
        (DataFile::Local, _) => decode(reader, &header, count, name),
        (DataFile::Detached(file), Some(dir)) => {
            let path: PathBuf = dir.join(file);
            let data = std::fs::File::open(&path).map_err(|e| VolumeError::Io {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
            let shown = path.display().to_string();
            decode(std::io::BufReader::new(data), &header, count, &shown)
        }
        (DataFile::Detached(file), None) => Err(VolumeError::MetaImageDetached(file.clone())),
    }
}

fn decode<R: Read>(
    reader: R,
    header: &MetaHeader,
    count: usize,
    name: &str,
) -> Result<CubicVolume, VolumeError> {
    let (dtype, endian) = (header.dtype, header.endian);
    let data = if header.compressed {
        sample::read_samples(Inflate::new(reader), count, dtype, endian, Scale::IDENTITY)
    } else {
        sample::read_samples(reader, count, dtype, endian, Scale::IDENTITY)
    }
    .map_err(|f| sample::failure(name, f))?;
    let volume = data.into_volume(header.dims, header.spacing)?;
    Ok(CubicVolume {
        to_scanner: header.to_scanner,
        ..volume
    })
}

/// Reads the header lines up to and including `ElementDataFile`, leaving the reader at
/// the first byte of the data.
fn read_header<R: BufRead>(reader: &mut R, name: &str) -> Result<MetaHeader, VolumeError> {
    let mut fields = Fields::default();
    let mut total = 0;
    let mut line = Vec::new();
    let mut no = 0;
    loop {
        no += 1;
        line.clear();
        let n = (&mut *reader)
            .take((MAX_HEADER_BYTES - total) as u64 + 1)
            .read_until(b'\n', &mut line)
            .map_err(|e| sample::io_error(name, e))?;
        total += n;
        if total > MAX_HEADER_BYTES {
            return Err(bad_line(
                no,
                format!("no ElementDataFile line ends the header within {MAX_HEADER_BYTES} bytes"),
            ));
        }
        if n == 0 {
            return Err(bad_line(
                no,
                "the header ends without an ElementDataFile line, which must be its last".into(),
            ));
        }
        let text = std::str::from_utf8(&line).map_err(|_| {
            bad_line(
                no,
                "the line is not text (UTF-8): the header must end with ElementDataFile".into(),
            )
        })?;
        let text = text.trim();
        if text.is_empty() {
            continue;
        }
        if fields.add(text, no)? {
            return fields.finish(no);
        }
    }
}

/// The fields read so far.
#[derive(Default)]
struct Fields {
    ndims: Option<usize>,
    dims: Option<Vec<usize>>,
    dtype: Option<DType>,
    spacing: Option<[f64; 3]>,
    size: Option<[f64; 3]>,
    msb: Option<bool>,
    compressed: bool,
    data_file: Option<DataFile>,
    directions: Option<Vec<f64>>,
    offset: Option<Vec<f64>>,
}

impl Fields {
    /// Adds one `Key = Value` line; true for `ElementDataFile`, the header's last.
    fn add(&mut self, line: &str, no: usize) -> Result<bool, VolumeError> {
        let Some((key, value)) = line.split_once('=') else {
            return Err(bad_line(
                no,
                format!("expected 'Key = Value', got '{}'", shown(line)),
            ));
        };
        let (key, value) = (key.trim(), value.trim());
        match key {
            "NDims" => {
                let n = whole(value, key, no)?;
                if n != 3 {
                    return Err(VolumeError::NotThreeD {
                        format: "MetaImage",
                        found: format!("{n}-D (NDims = {n})"),
                    });
                }
                self.ndims = Some(n);
            }
            "DimSize" => {
                let dims = value
                    .split_whitespace()
                    .map(|v| whole(v, key, no))
                    .collect::<Result<Vec<_>, _>>()?;
                self.dims = Some(dims);
            }
            "ElementType" => self.dtype = Some(element_type(value)?),
            "ElementSpacing" => self.spacing = Some(three_numbers(value, key, no)?),
            "ElementSize" => self.size = Some(three_numbers(value, key, no)?),
            "BinaryDataByteOrderMSB" | "ElementByteOrderMSB" => {
                self.msb = Some(boolean(value, key, no)?)
            }
            "CompressedData" => self.compressed = boolean(value, key, no)?,
            "BinaryData" if !boolean(value, key, no)? => {
                return Err(bad_line(
                    no,
                    "BinaryData = False (ASCII samples) is not supported: expected True".into(),
                ));
            }
            "ElementNumberOfChannels" => {
                let n = whole(value, key, no)?;
                if n != 1 {
                    return Err(bad_line(
                        no,
                        format!(
                            "ElementNumberOfChannels is {n}: only scalar volumes (1) are supported"
                        ),
                    ));
                }
            }
            "HeaderSize" if whole(value, key, no)? != 0 => {
                return Err(bad_line(
                    no,
                    format!("HeaderSize is {value}: only 0 (no bytes to skip) is supported"),
                ));
            }
            "TransformMatrix" | "Rotation" | "Orientation" => {
                self.directions = Some(numbers(value, 9, key, no)?);
            }
            "Offset" | "Position" | "Origin" => {
                self.offset = Some(numbers(value, 3, key, no)?);
            }
            "ElementDataFile" => {
                self.data_file = Some(match value {
                    "LOCAL" | "Local" | "local" => DataFile::Local,
                    "" => {
                        return Err(bad_line(
                            no,
                            "ElementDataFile is empty: expected LOCAL or a file name".into(),
                        ))
                    }
                    v if v.starts_with("LIST") || v.contains('%') => {
                        return Err(bad_line(
                            no,
                            format!(
                                "ElementDataFile '{}' lists several files: expected LOCAL or \
                                 one file name",
                                shown(v)
                            ),
                        ))
                    }
                    v => DataFile::Detached(v.to_string()),
                });
                return Ok(true);
            }
            _ => {}
        }
        Ok(false)
    }

    fn finish(self, no: usize) -> Result<MetaHeader, VolumeError> {
        let missing = |field: &str| bad_line(no, format!("the header lacks the field {field}"));
        if self.ndims.is_none() {
            return Err(missing("NDims"));
        }
        let dims = self.dims.ok_or_else(|| missing("DimSize"))?;
        let dims: [usize; 3] = dims.as_slice().try_into().map_err(|_| {
            bad_line(
                no,
                format!("DimSize has {} sizes, expected 3 (NDims = 3)", dims.len()),
            )
        })?;
        let dtype = self.dtype.ok_or_else(|| missing("ElementType"))?;
        let spacing = self.spacing.or(self.size).unwrap_or([1.0; 3]);
        sample::check_spacing(spacing)?;
        let to_scanner = match (&self.directions, &self.offset) {
            (None, None) => Affine::IDENTITY,
            (d, o) => {
                let d = d
                    .clone()
                    .unwrap_or_else(|| vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
                let o = o.clone().unwrap_or_else(|| vec![0.0; 3]);
                let axes = [0, 1, 2]
                    .map(|a| [d[3 * a], d[3 * a + 1], d[3 * a + 2]].map(|c| c * spacing[a]));
                // ITK's physical space is LPS.
                scanner::index_steps_to_scanner(NrrdSpace::Lps, &axes, [o[0], o[1], o[2]])?
            }
        };
        Ok(MetaHeader {
            dtype,
            dims,
            spacing,
            endian: if self.msb == Some(true) {
                Endian::Big
            } else {
                Endian::Little
            },
            compressed: self.compressed,
            data_file: self.data_file.ok_or_else(|| missing("ElementDataFile"))?,
            to_scanner,
        })
    }
}

fn element_type(value: &str) -> Result<DType, VolumeError> {
    Ok(match value {
        "MET_UCHAR" => DType::U8,
        "MET_CHAR" => DType::I8,
        "MET_USHORT" => DType::U16,
        "MET_SHORT" => DType::I16,
        "MET_UINT" => DType::U32,
        "MET_INT" => DType::I32,
        "MET_FLOAT" => DType::F32,
        "MET_DOUBLE" => DType::F64,
        _ => {
            return Err(VolumeError::UnsupportedType {
                format: "MetaImage",
                found: shown(value),
                supported: SUPPORTED_TYPES,
            })
        }
    })
}

fn whole(value: &str, key: &str, no: usize) -> Result<usize, VolumeError> {
    value.parse::<usize>().map_err(|_| {
        bad_line(
            no,
            format!("{key} must be whole numbers, got '{}'", shown(value)),
        )
    })
}

fn boolean(value: &str, key: &str, no: usize) -> Result<bool, VolumeError> {
    match value {
        "True" | "true" | "TRUE" | "1" => Ok(true),
        "False" | "false" | "FALSE" | "0" => Ok(false),
        _ => Err(bad_line(
            no,
            format!("{key} must be True or False, got '{}'", shown(value)),
        )),
    }
}

/// `count` finite numbers.
fn numbers(value: &str, count: usize, key: &str, no: usize) -> Result<Vec<f64>, VolumeError> {
    let values: Vec<f64> = value
        .split_whitespace()
        .map(|v| v.parse::<f64>())
        .collect::<Result<_, _>>()
        .ok()
        .filter(|v: &Vec<f64>| v.len() == count && v.iter().all(|x| x.is_finite()))
        .ok_or_else(|| {
            bad_line(
                no,
                format!(
                    "{key} must be {count} finite numbers, got '{}'",
                    shown(value)
                ),
            )
        })?;
    Ok(values)
}

fn three_numbers(value: &str, key: &str, no: usize) -> Result<[f64; 3], VolumeError> {
    let v = numbers(value, 3, key, no)?;
    Ok([v[0], v[1], v[2]])
}

/// A value for an error message, cut after 60 characters.
fn shown(text: &str) -> String {
    let cut: String = text.chars().take(60).collect();
    if cut.len() < text.len() {
        format!("{cut}…")
    } else {
        cut
    }
}
