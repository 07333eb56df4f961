//! NIfTI-1 single files (.nii, and .nii.gz through gzip). The `nifti` crate parses the
//! 348-byte header (and detects its byte order); the samples are decoded here like every
//! other format, so sizes, limits and errors are the same everywhere.
//!
//! Mapping: sample (i, j, k) goes to world (i·|pixdim₁|, j·|pixdim₂|, k·|pixdim₃|), and
//! the sform (else the qform) places that world in scanner space (`to_scanner`).
//! scl_slope/scl_inter are applied (a slope of 0 or NaN means "no scaling", as in other
//! readers; a NaN intercept counts as 0).

use std::io::{self, Cursor, Read};

use ::nifti::{NiftiError, NiftiHeader, NiftiType};

use super::gzip::{self, Gunzip};
use super::sample::{self, DType, Endian, Scale};
use super::scanner;
use crate::volume::{CubicVolume, VolumeError};

/// Length of a NIfTI-1 header.
const HEADER_LEN: usize = 348;
/// Where the magic sits in the header.
const MAGIC_OFFSET: usize = 344;
/// Magic of a single-file NIfTI-1 (.nii).
const MAGIC_SINGLE: &[u8; 4] = b"n+1\0";
/// Magic of a header/image pair (.hdr + .img).
const MAGIC_PAIR: &[u8; 4] = b"ni1\0";
/// Header extensions larger than this are taken to be a broken vox_offset.
const MAX_VOX_OFFSET: f32 = (1u32 << 30) as f32;

const SUPPORTED: &str = "uint8, int8, int16, uint16, int32, uint32, float32, float64";

/// Whether `prefix` (the first bytes of a file, uncompressed) is a NIfTI-1 header (a
/// pair's header is recognised too, to be refused by name).
pub(crate) fn has_magic(prefix: &[u8]) -> bool {
    prefix
        .get(MAGIC_OFFSET..HEADER_LEN)
        .is_some_and(|m| m == MAGIC_SINGLE || m == MAGIC_PAIR)
}

/// A NIfTI-1 volume from a stream, gzip-compressed or not (told by its first bytes).
pub fn read_nifti<R: Read>(reader: R) -> Result<CubicVolume, VolumeError> {
    read_nifti_from(reader, "the NIfTI input", sample::MAX_SAMPLES)
}

/// A NIfTI-1 volume of at most `max_samples` samples, refused from its header otherwise.
pub(crate) fn read_nifti_from<R: Read>(
    mut reader: R,
    name: &str,
    max_samples: u64,
) -> Result<CubicVolume, VolumeError> {
    let mut first = [0u8; 2];
    let n = sample::fill(&mut reader, &mut first).map_err(|e| sample::io_error(name, e))?;
    let whole = Cursor::new(first[..n].to_vec()).chain(reader);
    if first[..n] == gzip::MAGIC {
        decode(Gunzip::new(whole), name, max_samples)
    } else {
        decode(whole, name, max_samples)
    }
}

/// Checks the fields the byte order is told from (sizeof_hdr, then dim[0]) before the
/// `nifti` crate guesses the order from dim[0] alone, so each gets its own message.
fn check_order_fields(head: &[u8; HEADER_LEN]) -> Result<(), VolumeError> {
    let size = |b: [u8; 4]| (i32::from_le_bytes(b), i32::from_be_bytes(b));
    let (le, be) = size([head[0], head[1], head[2], head[3]]);
    let little = if le == HEADER_LEN as i32 {
        true
    } else if be == HEADER_LEN as i32 {
        false
    } else {
        return Err(VolumeError::NiftiHeader(format!(
            "sizeof_hdr is {le}, expected 348 (NIfTI-1)"
        )));
    };
    let dim0 = [head[40], head[41]];
    let rank = if little {
        i16::from_le_bytes(dim0)
    } else {
        i16::from_be_bytes(dim0)
    };
    if !(1..=7).contains(&rank) {
        return Err(VolumeError::NiftiHeader(format!(
            "dim[0] (the number of dimensions) is {rank}, expected 1 to 7"
        )));
    }
    Ok(())
}

fn decode<R: Read>(
    mut reader: R,
    name: &str,
    max_samples: u64,
) -> Result<CubicVolume, VolumeError> {
    let mut head = [0u8; HEADER_LEN];
    let got = sample::fill(&mut reader, &mut head).map_err(|e| sample::io_error(name, e))?;
    if got < HEADER_LEN {
        return Err(VolumeError::NiftiHeader(
            "the data ends inside the 348-byte header".into(),
        ));
    }
    if !has_magic(&head) {
        return Err(header_error(NiftiError::InvalidFormat, name));
    }
    check_order_fields(&head)?;
    let header =
        NiftiHeader::from_reader(Cursor::new(&head[..])).map_err(|e| header_error(e, name))?;
    if &header.magic == MAGIC_PAIR {
        return Err(VolumeError::NiftiHeader(
            "this is the header of a .hdr/.img pair (magic \"ni1\"), which is not \
             supported: use a single-file .nii or .nii.gz"
                .into(),
        ));
    }
    let dims = dims_3d(&header.dim)?;
    let dtype = dtype(&header)?;
    let spacing = [1, 2, 3].map(|a| (header.pixdim[a] as f64).abs());
    sample::check_spacing(spacing)?;
    let scale = scale(&header)?;
    let count = sample::sample_count(dims, 1)?;
    sample::check_decoded(count, dtype, max_samples)?;
    skip_extensions(&mut reader, header.vox_offset, name)?;
    let endian = match header.endianness {
        ::nifti::Endianness::Little => Endian::Little,
        ::nifti::Endianness::Big => Endian::Big,
    };
    let to_scanner = scanner::nifti_to_scanner(&header, spacing)?;
    let data = sample::read_samples(reader, count, dtype, endian, scale)
        .map_err(|f| sample::failure(name, f))?;
    let volume = data.into_volume(dims, spacing)?;
    Ok(CubicVolume {
        to_scanner,
        ..volume
    })
}

/// The volume's three dims: dim[0] must be 3 or more with every dim past the third 1
/// (a 4-D file with one time point is a 3-D volume).
fn dims_3d(dim: &[u16; 8]) -> Result<[usize; 3], VolumeError> {
    let rank = dim[0] as usize;
    if !(1..=7).contains(&rank) {
        return Err(VolumeError::NiftiHeader(format!(
            "dim[0] (the number of dimensions) is {}, expected 1 to 7",
            dim[0] as i16
        )));
    }
    // The file stores dims as signed 16-bit numbers.
    let dims: Vec<i64> = dim[1..=rank].iter().map(|&d| d as i16 as i64).collect();
    if let Some(a) = dims.iter().position(|&d| d < 0) {
        return Err(VolumeError::NiftiHeader(format!(
            "dim[{}] is {}, expected a size ≥ 1",
            a + 1,
            dims[a]
        )));
    }
    if rank < 3 || dims[3..].iter().any(|&d| d != 1) {
        return Err(VolumeError::NotThreeD {
            format: "NIfTI",
            found: format!("{rank}-D with dims {dims:?}"),
        });
    }
    Ok([dims[0] as usize, dims[1] as usize, dims[2] as usize])
}

fn dtype(header: &NiftiHeader) -> Result<DType, VolumeError> {
    let unsupported = |found: String| VolumeError::UnsupportedType {
        format: "NIfTI",
        found,
        supported: SUPPORTED,
    };
    let t = header
        .data_type()
        .map_err(|_| unsupported(format!("code {}", header.datatype)))?;
    Ok(match t {
        NiftiType::Uint8 => DType::U8,
        NiftiType::Int8 => DType::I8,
        NiftiType::Int16 => DType::I16,
        NiftiType::Uint16 => DType::U16,
        NiftiType::Int32 => DType::I32,
        NiftiType::Uint32 => DType::U32,
        NiftiType::Float32 => DType::F32,
        NiftiType::Float64 => DType::F64,
        other => return Err(unsupported(format!("{other:?} (code {})", header.datatype))),
    })
}

fn scale(header: &NiftiHeader) -> Result<Scale, VolumeError> {
    let slope = header.scl_slope as f64;
    if slope == 0.0 || slope.is_nan() {
        return Ok(Scale::IDENTITY);
    }
    let inter = if header.scl_inter.is_nan() {
        0.0
    } else {
        header.scl_inter as f64
    };
    if !(slope.is_finite() && inter.is_finite()) {
        return Err(VolumeError::NiftiHeader(format!(
            "scl_slope {slope} and scl_inter {inter} must be finite"
        )));
    }
    Ok(Scale { slope, inter })
}

/// Skips the header extensions between byte 348 and vox_offset.
fn skip_extensions<R: Read>(
    reader: &mut R,
    vox_offset: f32,
    name: &str,
) -> Result<(), VolumeError> {
    if !(vox_offset >= HEADER_LEN as f32 && vox_offset <= MAX_VOX_OFFSET)
        || vox_offset.fract() != 0.0
    {
        return Err(VolumeError::NiftiHeader(format!(
            "vox_offset is {vox_offset}, expected a whole number of bytes from 348 to {MAX_VOX_OFFSET}"
        )));
    }
    let skip = vox_offset as u64 - HEADER_LEN as u64;
    let skipped =
        io::copy(&mut reader.take(skip), &mut io::sink()).map_err(|e| sample::io_error(name, e))?;
    if skipped < skip {
        return Err(VolumeError::NiftiHeader(format!(
            "the file ends {skipped} bytes after the header, before the data at vox_offset \
             {vox_offset}"
        )));
    }
    Ok(())
}

fn header_error(e: NiftiError, name: &str) -> VolumeError {
    match e {
        NiftiError::InvalidFormat => VolumeError::NiftiHeader(
            "not a NIfTI-1 file: the magic at byte 344 is neither \"n+1\" nor \"ni1\"".into(),
        ),
        NiftiError::Io(e) if gzip::is_gzip_fault(&e) => sample::io_error(name, e),
        NiftiError::Io(e) if e.kind() == io::ErrorKind::UnexpectedEof => {
            VolumeError::NiftiHeader("the data ends inside the 348-byte header".into())
        }
        NiftiError::Io(e) => sample::io_error(name, e),
        other => VolumeError::NiftiHeader(other.to_string()),
    }
}
