//! NRRD files with attached data (.nrrd): the text header up to the first blank line, then
//! the samples, raw or gzip-compressed.
//!
//! Read fields: `type`, `dimension` (must be 3), `sizes`, `spacings` or `space
//! directions` (any three independent vectors: their lengths are the spacing, and with
//! `space` and `space origin` they place the samples in scanner space; without either the
//! spacing is 1), `encoding` (raw, gzip), `endian` (needed for multi-byte types), `byte
//! skip`/`line skip` (only 0). `# comments`, `key:=value` pairs and other fields are
//! skipped. Detached data (`data file`, .nhdr) is refused.

use std::io::{BufRead, Read};

use super::gzip::Gunzip;
use super::sample::{self, DType, Endian, Scale};
use super::scanner::{self, NrrdSpace, NRRD_SPACES};
use crate::geometry::Affine;
use crate::volume::{CubicVolume, VolumeError};

/// Every NRRD file starts with these bytes, then a version digit.
pub(crate) const MAGIC: &[u8; 4] = b"NRRD";
/// Headers longer than this are taken to be something else than a header.
const MAX_HEADER_BYTES: usize = 1 << 20;

const SUPPORTED_TYPES: &str = "uchar/uint8/unsigned char, signed char/int8, \
    short/int16, ushort/uint16/unsigned short, int/int32, uint/uint32/unsigned int, float, double";
const SUPPORTED_ENCODINGS: &str = "raw, gzip";

/// How the samples after the header are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NrrdEncoding {
    Raw,
    Gzip,
}

/// What a NRRD header says about its volume.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NrrdHeader {
    pub dtype: DType,
    pub dims: [usize; 3],
    pub spacing: [f64; 3],
    pub encoding: NrrdEncoding,
    /// Byte order of multi-byte samples (little for one-byte types, where it does not
    /// matter).
    pub endian: Endian,
    /// From the world to scanner RAS: the identity without `space directions`.
    pub to_scanner: Affine,
}

/// Parses the header at the start of `bytes` (up to and including the blank line that
/// ends it) and returns it with the offset of the data that follows.
pub fn parse_nrrd_header(bytes: &[u8]) -> Result<(NrrdHeader, usize), VolumeError> {
    let mut fields = Fields::default();
    let mut pos = 0;
    let mut line_no = 0;
    let mut ended = false;
    while pos < bytes.len() {
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |n| pos + n);
        let raw_line = &bytes[pos..end];
        pos = (end + 1).min(bytes.len());
        line_no += 1;
        let raw_line = raw_line.strip_suffix(b"\r").unwrap_or(raw_line);
        if line_no == 1 {
            check_magic(raw_line)?;
            continue;
        }
        if raw_line.is_empty() {
            ended = true;
            break;
        }
        let line = std::str::from_utf8(raw_line).map_err(|_| VolumeError::NrrdHeader {
            line: line_no,
            message: "the line is not text (UTF-8); the header must end with a blank line".into(),
        })?;
        fields.add(line, line_no)?;
    }
    if line_no == 0 {
        return Err(bad_line(
            1,
            "the input is empty, expected the magic NRRD0001…NRRD0005".into(),
        ));
    }
    let header = fields.finish()?;
    if !ended {
        return Err(bad_line(
            line_no,
            "the header does not end with a blank line, so no data follows it".into(),
        ));
    }
    Ok((header, pos))
}

/// A NRRD volume from a stream: header, blank line, then the data.
pub fn read_nrrd<R: BufRead>(reader: R) -> Result<CubicVolume, VolumeError> {
    read_nrrd_from(reader, "the NRRD input", sample::MAX_SAMPLES)
}

/// A NRRD volume of at most `max_samples` samples, refused from its header otherwise.
pub(crate) fn read_nrrd_from<R: BufRead>(
    mut reader: R,
    name: &str,
    max_samples: u64,
) -> Result<CubicVolume, VolumeError> {
    let text = read_header_bytes(&mut reader, name)?;
    let (header, _) = parse_nrrd_header(&text)?;
    let count = sample::sample_count(header.dims, 1)?;
    sample::check_decoded(count, header.dtype, max_samples)?;
    let data = match header.encoding {
        NrrdEncoding::Raw => {
            sample::read_samples(reader, count, header.dtype, header.endian, Scale::IDENTITY)
        }
        NrrdEncoding::Gzip => sample::read_samples(
            Gunzip::new(reader),
            count,
            header.dtype,
            header.endian,
            Scale::IDENTITY,
        ),
    }
    .map_err(|f| sample::failure(name, f))?;
    let volume = data.into_volume(header.dims, header.spacing)?;
    Ok(CubicVolume {
        to_scanner: header.to_scanner,
        ..volume
    })
}

/// The header lines up to and including the first empty one (or the end of the input).
fn read_header_bytes<R: BufRead>(reader: &mut R, name: &str) -> Result<Vec<u8>, VolumeError> {
    let mut text = Vec::new();
    loop {
        let start = text.len();
        let n = (&mut *reader)
            .take((MAX_HEADER_BYTES - start) as u64 + 1)
            .read_until(b'\n', &mut text)
            .map_err(|e| sample::io_error(name, e))?;
        if text.len() > MAX_HEADER_BYTES {
            return Err(bad_line(
                text.iter().filter(|&&b| b == b'\n').count() + 1,
                format!("no blank line ends the header within {MAX_HEADER_BYTES} bytes"),
            ));
        }
        let line = &text[start..];
        let is_blank = line == b"\n" || line == b"\r\n";
        // The first line is the magic; a file that is not NRRD stops being read there.
        if n == 0 || (is_blank && start > 0) || (start == 0 && !line.starts_with(MAGIC)) {
            return Ok(text);
        }
    }
}

fn check_magic(line: &[u8]) -> Result<(), VolumeError> {
    let ok = line.len() == 8 && line.starts_with(b"NRRD000") && (b'1'..=b'5').contains(&line[7]);
    if ok {
        Ok(())
    } else {
        Err(bad_line(
            1,
            format!("expected the magic NRRD0001…NRRD0005, got {}", shown(line)),
        ))
    }
}

/// A header line for an error message: lossy text, cut after 60 characters.
fn shown(line: &[u8]) -> String {
    let text = String::from_utf8_lossy(line);
    let cut: String = text.chars().take(60).collect();
    if cut.len() < text.len() {
        format!("'{cut}…'")
    } else {
        format!("'{cut}'")
    }
}

fn bad_line(line: usize, message: String) -> VolumeError {
    VolumeError::NrrdHeader { line, message }
}

/// The fields read so far, with the line each came from.
#[derive(Default)]
struct Fields {
    dtype: Option<DType>,
    dimension: Option<(usize, usize)>,
    sizes: Option<(Vec<usize>, usize)>,
    spacings: Option<([f64; 3], usize)>,
    directions: Option<([[f64; 3]; 3], usize)>,
    space: Option<NrrdSpace>,
    origin: Option<[f64; 3]>,
    encoding: Option<NrrdEncoding>,
    endian: Option<Endian>,
}

impl Fields {
    fn add(&mut self, line: &str, no: usize) -> Result<(), VolumeError> {
        if line.starts_with('#') {
            return Ok(());
        }
        let field_at = line.find(": ");
        let pair_at = line.find(":=");
        if let Some(p) = pair_at {
            if field_at.is_none_or(|f| p < f) {
                return Ok(()); // key:=value pairs carry no geometry
            }
        }
        let Some(at) = field_at else {
            return Err(bad_line(
                no,
                format!(
                    "expected 'field: value', '# comment' or 'key:=value', got {}",
                    shown(line.as_bytes())
                ),
            ));
        };
        let (name, value) = (
            line[..at].trim().to_ascii_lowercase(),
            line[at + 2..].trim(),
        );
        let dup = |set: bool| {
            if set {
                Err(bad_line(no, format!("the field '{name}' is given twice")))
            } else {
                Ok(())
            }
        };
        match name.as_str() {
            "type" => {
                dup(self.dtype.is_some())?;
                self.dtype = Some(parse_type(value)?);
            }
            "dimension" => {
                dup(self.dimension.is_some())?;
                let d = value.parse::<usize>().map_err(|_| {
                    bad_line(
                        no,
                        format!("dimension must be a whole number, got '{value}'"),
                    )
                })?;
                self.dimension = Some((d, no));
            }
            "sizes" => {
                dup(self.sizes.is_some())?;
                let sizes = value
                    .split_whitespace()
                    .map(|s| s.parse::<usize>())
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|_| {
                        bad_line(no, format!("sizes must be whole numbers, got '{value}'"))
                    })?;
                self.sizes = Some((sizes, no));
            }
            "spacings" => {
                dup(self.spacings.is_some())?;
                self.spacings = Some((parse_spacings(value, no)?, no));
            }
            "space directions" => {
                dup(self.directions.is_some())?;
                self.directions = Some((parse_directions(value, no)?, no));
            }
            "space" => {
                dup(self.space.is_some())?;
                self.space = Some(NrrdSpace::parse(value).ok_or_else(|| {
                    bad_line(
                        no,
                        format!("space '{value}' is not supported: supported are {NRRD_SPACES}"),
                    )
                })?);
            }
            "space origin" => {
                dup(self.origin.is_some())?;
                self.origin = Some(parse_vector(value).ok_or_else(|| {
                    bad_line(
                        no,
                        format!("space origin must be a vector '(x,y,z)', got '{value}'"),
                    )
                })?);
            }
            "encoding" => {
                dup(self.encoding.is_some())?;
                self.encoding = Some(match value.to_ascii_lowercase().as_str() {
                    "raw" => NrrdEncoding::Raw,
                    "gzip" | "gz" => NrrdEncoding::Gzip,
                    _ => {
                        return Err(VolumeError::UnsupportedEncoding {
                            found: value.to_string(),
                            supported: SUPPORTED_ENCODINGS,
                        })
                    }
                });
            }
            "endian" => {
                dup(self.endian.is_some())?;
                self.endian = Some(match value.to_ascii_lowercase().as_str() {
                    "little" => Endian::Little,
                    "big" => Endian::Big,
                    _ => {
                        return Err(bad_line(
                            no,
                            format!("endian must be 'little' or 'big', got '{value}'"),
                        ))
                    }
                });
            }
            "data file" | "datafile" => {
                return Err(bad_line(
                    no,
                    format!(
                        "detached data ('{name}: {value}') is not supported: use a .nrrd file \
                         with the data attached after the header"
                    ),
                ))
            }
            "byte skip" | "byteskip" | "line skip" | "lineskip" if value != "0" => {
                return Err(bad_line(
                    no,
                    format!("'{name}: {value}' is not supported: only 0 is"),
                ));
            }
            _ => {} // content, kinds, centers, units, …: no effect here
        }
        Ok(())
    }

    fn finish(self) -> Result<NrrdHeader, VolumeError> {
        let dtype = self.dtype.ok_or(VolumeError::MissingField("type"))?;
        let (dimension, _) = self
            .dimension
            .ok_or(VolumeError::MissingField("dimension"))?;
        let (sizes, sizes_line) = self.sizes.ok_or(VolumeError::MissingField("sizes"))?;
        let encoding = self.encoding.ok_or(VolumeError::MissingField("encoding"))?;
        if dimension != 3 {
            return Err(VolumeError::NotThreeD {
                format: "NRRD",
                found: format!("{dimension}-D (dimension: {dimension})"),
            });
        }
        let dims: [usize; 3] = sizes.as_slice().try_into().map_err(|_| {
            bad_line(
                sizes_line,
                format!(
                    "sizes must list 3 numbers for dimension 3, got {}",
                    sizes.len()
                ),
            )
        })?;
        let (spacing, to_scanner) = match (self.spacings, self.directions) {
            (Some(_), Some((_, line))) => {
                return Err(bad_line(
                    line,
                    "the header has both 'spacings' and 'space directions': give one".into(),
                ))
            }
            (Some((s, _)), None) => (s, Affine::IDENTITY),
            (None, Some((d, _))) => (
                scanner::direction_spacing(&d),
                scanner::index_steps_to_scanner(
                    self.space.unwrap_or(NrrdSpace::Ras),
                    &d,
                    self.origin.unwrap_or([0.0; 3]),
                )?,
            ),
            (None, None) => ([1.0; 3], Affine::IDENTITY),
        };
        let endian = match self.endian {
            Some(e) => e,
            None if dtype.size() == 1 => Endian::Little,
            None => return Err(VolumeError::MissingField("endian")),
        };
        Ok(NrrdHeader {
            dtype,
            dims,
            spacing,
            encoding,
            endian,
            to_scanner,
        })
    }
}

fn parse_type(value: &str) -> Result<DType, VolumeError> {
    let words: Vec<&str> = value.split_whitespace().collect();
    Ok(match words.join(" ").to_ascii_lowercase().as_str() {
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => DType::U8,
        "signed char" | "int8" | "int8_t" => DType::I8,
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => {
            DType::I16
        }
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => DType::U16,
        "int" | "signed int" | "int32" | "int32_t" => DType::I32,
        "uint" | "unsigned int" | "uint32" | "uint32_t" => DType::U32,
        "float" => DType::F32,
        "double" => DType::F64,
        _ => {
            return Err(VolumeError::UnsupportedType {
                format: "NRRD",
                found: value.to_string(),
                supported: SUPPORTED_TYPES,
            })
        }
    })
}

fn parse_spacings(value: &str, no: usize) -> Result<[f64; 3], VolumeError> {
    let bad = || {
        bad_line(
            no,
            format!("spacings must be three finite numbers > 0, got '{value}'"),
        )
    };
    let parts: Vec<f64> = value
        .split_whitespace()
        .map(|s| s.parse::<f64>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    let s: [f64; 3] = parts.as_slice().try_into().map_err(|_| bad())?;
    if s.iter().all(|v| v.is_finite() && *v > 0.0) {
        Ok(s)
    } else {
        Err(bad())
    }
}

/// Three direction vectors "(x,y,z) (x,y,z) (x,y,z)": where one index step along each
/// axis goes in space. Each must be non-zero (its length is the spacing).
fn parse_directions(value: &str, no: usize) -> Result<[[f64; 3]; 3], VolumeError> {
    let vectors = split_vectors(value)
        .filter(|v| v.len() == 3)
        .ok_or_else(|| {
            bad_line(
                no,
                format!("space directions must be three vectors '(x,y,z)', got '{value}'"),
            )
        })?;
    let mut directions = [[0.0; 3]; 3];
    for (axis, v) in vectors.iter().enumerate() {
        let c = parse_vector(v)
            .filter(|c| c.iter().any(|&x| x != 0.0))
            .ok_or_else(|| {
                bad_line(
                    no,
                    format!(
                        "space direction {} must be a non-zero vector '(x,y,z)' of three \
                         finite numbers, got '{v}'",
                        axis + 1
                    ),
                )
            })?;
        directions[axis] = c;
    }
    Ok(directions)
}

/// The entries of a vector list: each "(…)" (inner spaces allowed) or "none".
fn split_vectors(value: &str) -> Option<Vec<&str>> {
    let mut out = Vec::new();
    let mut rest = value.trim_start();
    while !rest.is_empty() {
        let len = if rest.starts_with('(') {
            rest.find(')')? + 1
        } else {
            rest.find(char::is_whitespace).unwrap_or(rest.len())
        };
        out.push(&rest[..len]);
        rest = rest[len..].trim_start();
    }
    Some(out)
}

fn parse_vector(v: &str) -> Option<[f64; 3]> {
    let inner = v.strip_prefix('(')?.strip_suffix(')')?;
    let parts: Vec<f64> = inner
        .split(',')
        .map(|s| s.trim().parse::<f64>().ok())
        .collect::<Option<_>>()?;
    let c: [f64; 3] = parts.as_slice().try_into().ok()?;
    c.iter().all(|x| x.is_finite()).then_some(c)
}
