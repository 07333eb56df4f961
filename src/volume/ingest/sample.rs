//! Sample types, byte order, size checks and the streaming decoder shared by every
//! format: bytes of one scalar type → f32, checked for count and finiteness.

use std::io::{self, Read};

use serde::{Deserialize, Serialize};

use super::gzip;
use crate::volume::{all_finite, CubicVolume, VolumeError};

/// The most samples one volume may hold (1024³, 4 GiB as f32): beyond it a header is
/// taken to be wrong rather than the machine asked to allocate it.
pub const MAX_SAMPLES: u64 = 1 << 30;

/// Scalar type of the samples in a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DType {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    F32,
    F64,
}

impl DType {
    /// Bytes per sample.
    pub fn size(self) -> usize {
        match self {
            DType::U8 | DType::I8 => 1,
            DType::U16 | DType::I16 => 2,
            DType::U32 | DType::I32 | DType::F32 => 4,
            DType::F64 => 8,
        }
    }
}

/// Appends the samples in `bytes` (a whole number of them) to `out`, scaled. One loop per
/// type and byte order, chosen once per chunk, so the inner loop stays branch-free.
/// 32-bit integers beyond 2²⁴ lose their lowest bits in f32; f64 is rounded and
/// overflows to ±inf (refused later as not finite).
fn decode_into(bytes: &[u8], dtype: DType, endian: Endian, scale: Scale, out: &mut Vec<f32>) {
    macro_rules! run {
        ($t:ty, $n:expr, $from:ident) => {{
            let values = bytes.chunks_exact($n).map(|c| {
                let mut a = [0u8; $n];
                a.copy_from_slice(c);
                <$t>::$from(a)
            });
            if scale == Scale::IDENTITY {
                out.extend(values.map(|v| v as f32));
            } else {
                out.extend(values.map(|v| (v as f64 * scale.slope + scale.inter) as f32));
            }
        }};
    }
    match (dtype, endian) {
        (DType::U8, _) => run!(u8, 1, from_le_bytes),
        (DType::I8, _) => run!(i8, 1, from_le_bytes),
        (DType::U16, Endian::Little) => run!(u16, 2, from_le_bytes),
        (DType::U16, Endian::Big) => run!(u16, 2, from_be_bytes),
        (DType::I16, Endian::Little) => run!(i16, 2, from_le_bytes),
        (DType::I16, Endian::Big) => run!(i16, 2, from_be_bytes),
        (DType::U32, Endian::Little) => run!(u32, 4, from_le_bytes),
        (DType::U32, Endian::Big) => run!(u32, 4, from_be_bytes),
        (DType::I32, Endian::Little) => run!(i32, 4, from_le_bytes),
        (DType::I32, Endian::Big) => run!(i32, 4, from_be_bytes),
        (DType::F32, Endian::Little) => run!(f32, 4, from_le_bytes),
        (DType::F32, Endian::Big) => run!(f32, 4, from_be_bytes),
        (DType::F64, Endian::Little) => run!(f64, 8, from_le_bytes),
        (DType::F64, Endian::Big) => run!(f64, 8, from_be_bytes),
    }
}

/// Byte order of multi-byte samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Endian {
    Little,
    Big,
}

/// Number of samples in a grid of `dims`, after checking that none is zero and that the
/// count stays within `MAX_SAMPLES` (`copies` grids of that size, for lattice cosets).
pub(crate) fn sample_count(dims: [usize; 3], copies: usize) -> Result<usize, VolumeError> {
    let d = dims.map(|n| n as u64);
    if d.contains(&0) {
        return Err(VolumeError::ZeroDims { dims: d });
    }
    let samples = d[0]
        .checked_mul(d[1])
        .and_then(|n| n.checked_mul(d[2]))
        .and_then(|n| n.checked_mul(copies as u64))
        .ok_or(VolumeError::SizeOverflow { dims: d })?;
    if samples > MAX_SAMPLES {
        return Err(VolumeError::TooLarge {
            dims: d,
            samples,
            max: MAX_SAMPLES,
        });
    }
    // ≤ 2³⁰ samples always fits a usize on the 64-bit targets this crate builds for.
    usize::try_from(samples).map_err(|_| VolumeError::SizeOverflow { dims: d })
}

/// Refuses a decoded size past `max_samples`, once a header has told it and before any
/// sample is read or allocated for.
pub(crate) fn check_decoded(
    count: usize,
    dtype: DType,
    max_samples: u64,
) -> Result<(), VolumeError> {
    let samples = count as u64;
    if samples > max_samples {
        return Err(VolumeError::DecodedTooLarge {
            samples,
            file_bytes: samples * dtype.size() as u64,
            max_samples,
        });
    }
    Ok(())
}

/// Linear scaling applied to every decoded sample: value · slope + inter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Scale {
    pub slope: f64,
    pub inter: f64,
}

impl Scale {
    pub const IDENTITY: Scale = Scale {
        slope: 1.0,
        inter: 0.0,
    };
}

/// How reading the sample bytes failed; the caller turns I/O failures into the error of
/// its source (a file, a gzip stream).
pub(crate) enum ReadFailure {
    Volume(VolumeError),
    Io(io::Error),
}

impl From<VolumeError> for ReadFailure {
    fn from(e: VolumeError) -> Self {
        ReadFailure::Volume(e)
    }
}

/// Trailing bytes are counted up to this many before the error says "more than".
const TRAILING_COUNT_CAP: u64 = 1 << 30;

/// Decoded bytes per read: a multiple of every sample size.
const CHUNK_BYTES: usize = 1 << 20;

/// Samples as decoded, with whether every one was seen to be finite while decoding (so
/// that the check costs no second pass over memory).
pub(crate) struct Decoded {
    pub data: Vec<f32>,
    pub all_finite: bool,
}

impl Decoded {
    /// A cubic volume of the samples, refusing NaN and infinite values.
    pub fn into_volume(
        self,
        dims: [usize; 3],
        spacing: [f64; 3],
    ) -> Result<CubicVolume, VolumeError> {
        if self.all_finite {
            return Ok(CubicVolume::new(dims, spacing, self.data));
        }
        finite_volume(dims, spacing, self.data)
    }
}

/// Reads exactly `count` samples of `dtype` from `reader`, scales them and converts them
/// to f32. Short or long input is a `ByteCount` error (trailing bytes are an error: they
/// mean the header or the raw spec does not describe the data).
pub(crate) fn read_samples<R: Read>(
    reader: R,
    count: usize,
    dtype: DType,
    endian: Endian,
    scale: Scale,
) -> Result<Decoded, ReadFailure> {
    // Grow with the data rather than trusting the header with one big allocation: a short
    // body claiming a huge volume then fails after reading what it has.
    read_samples_into(reader, count, dtype, endian, scale, false)
}

/// `read_samples`, into one allocation of `count` samples when `exact` (the caller knows
/// the bytes are there: a file of exactly that length), which spares the growing vector
/// its copies and its doubled peak.
pub(crate) fn read_samples_into<R: Read>(
    mut reader: R,
    count: usize,
    dtype: DType,
    endian: Endian,
    scale: Scale,
    exact: bool,
) -> Result<Decoded, ReadFailure> {
    let decoded = if dtype == DType::F32 && scale == Scale::IDENTITY {
        read_f32(&mut reader, count, endian, exact)?
    } else {
        decode_chunks(&mut reader, count, dtype, endian, scale, exact)?
    };
    let expected = (count as u64) * dtype.size() as u64;
    let trailing = io::copy(&mut (&mut reader).take(TRAILING_COUNT_CAP), &mut io::sink())
        .map_err(ReadFailure::Io)?;
    if trailing == TRAILING_COUNT_CAP {
        return Err(VolumeError::ExcessData {
            expected,
            at_least: expected + trailing,
        }
        .into());
    }
    if trailing > 0 {
        return Err(VolumeError::ByteCount {
            expected,
            got: expected + trailing,
        }
        .into());
    }
    Ok(decoded)
}

/// f32 samples read straight into their vector, a chunk at a time (each checked for
/// finiteness while it is in cache), byte-swapped in place when the order is not the
/// machine's. With `exact` the vector is one zeroed allocation of `count` samples (fresh
/// pages from the system, written once by the read).
fn read_f32<R: Read>(
    reader: &mut R,
    count: usize,
    endian: Endian,
    exact: bool,
) -> Result<Decoded, ReadFailure> {
    const CHUNK: usize = CHUNK_BYTES / 4;
    let expected = (count as u64) * 4;
    let mut out: Vec<f32> = if exact { vec![0.0; count] } else { Vec::new() };
    let swap = match endian {
        Endian::Little => cfg!(target_endian = "big"),
        Endian::Big => cfg!(target_endian = "little"),
    };
    let mut finite = true;
    let mut done = 0;
    while done < count {
        let n = (count - done).min(CHUNK);
        if out.len() < done + n {
            out.resize(done + n, 0.0);
        }
        let chunk = &mut out[done..done + n];
        let filled = fill(reader, bytemuck::cast_slice_mut(chunk)).map_err(ReadFailure::Io)?;
        if filled < 4 * n {
            let got = 4 * done as u64 + filled as u64;
            return Err(VolumeError::ByteCount { expected, got }.into());
        }
        if swap {
            chunk
                .iter_mut()
                .for_each(|v| *v = f32::from_bits(v.to_bits().swap_bytes()));
        }
        finite &= all_finite(chunk);
        done += n;
    }
    Ok(Decoded {
        data: out,
        all_finite: finite,
    })
}

/// The f32 samples of a file that holds exactly `count` of them: read straight into their
/// vector in parallel, a chunk a task (so the first touch of the fresh pages, which costs
/// more than the copy, is shared among the threads), each chunk checked for finiteness and
/// byte-swapped while it is in cache. A file that shrinks meanwhile is short; one that
/// grows has trailing bytes.
#[cfg(unix)]
pub(crate) fn read_f32_file(
    file: &std::fs::File,
    count: usize,
    endian: Endian,
) -> Result<Decoded, ReadFailure> {
    use rayon::prelude::*;
    use std::os::unix::fs::FileExt;
    const CHUNK: usize = CHUNK_BYTES / 4;
    let expected = (count as u64) * 4;
    let swap = match endian {
        Endian::Little => cfg!(target_endian = "big"),
        Endian::Big => cfg!(target_endian = "little"),
    };
    let mut out = vec![0.0f32; count];
    let finite = out
        .par_chunks_mut(CHUNK)
        .enumerate()
        .try_fold(
            || true,
            |finite, (c, chunk)| {
                let offset = (c * CHUNK * 4) as u64;
                file.read_exact_at(bytemuck::cast_slice_mut(chunk), offset)
                    .map_err(|e| match e.kind() {
                        // Where the short file ends is not known here: at most this chunk.
                        io::ErrorKind::UnexpectedEof => {
                            ReadFailure::Volume(VolumeError::ByteCount {
                                expected,
                                got: offset,
                            })
                        }
                        _ => ReadFailure::Io(e),
                    })?;
                if swap {
                    chunk
                        .iter_mut()
                        .for_each(|v| *v = f32::from_bits(v.to_bits().swap_bytes()));
                }
                Ok::<bool, ReadFailure>(finite & all_finite(chunk))
            },
        )
        .try_reduce(|| true, |a, b| Ok(a & b))?;
    let mut probe = [0u8; 1];
    let trailing = file
        .read_at(&mut probe, expected)
        .map_err(ReadFailure::Io)?;
    if trailing > 0 {
        let len = file.metadata().map_or(expected + 1, |m| m.len());
        return Err(VolumeError::ByteCount { expected, got: len }.into());
    }
    Ok(Decoded {
        data: out,
        all_finite: finite,
    })
}

/// Samples of any type decoded chunk by chunk through one read buffer.
fn decode_chunks<R: Read>(
    reader: &mut R,
    count: usize,
    dtype: DType,
    endian: Endian,
    scale: Scale,
    exact: bool,
) -> Result<Decoded, ReadFailure> {
    let size = dtype.size();
    let expected = (count as u64) * size as u64;
    let reserve = if exact { count } else { count.min(CHUNK_BYTES) };
    let mut out: Vec<f32> = Vec::with_capacity(reserve);
    let mut buf = vec![0u8; CHUNK_BYTES];
    let mut got: u64 = 0;
    let mut finite = true;
    while got < expected {
        let want = ((expected - got) as usize).min(CHUNK_BYTES);
        let filled = fill(reader, &mut buf[..want]).map_err(ReadFailure::Io)?;
        got += filled as u64;
        if filled < want {
            return Err(VolumeError::ByteCount { expected, got }.into());
        }
        let before = out.len();
        decode_into(&buf[..filled], dtype, endian, scale, &mut out);
        finite &= all_finite(&out[before..]);
    }
    Ok(Decoded {
        data: out,
        all_finite: finite,
    })
}

/// A whole stream in memory, or None when it holds more than `cap` bytes (read no further).
pub(crate) fn read_at_most<R: Read>(
    reader: R,
    cap: u64,
    name: &str,
) -> Result<Option<Vec<u8>>, VolumeError> {
    let mut bytes = Vec::new();
    reader
        .take(cap.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| io_error(name, e))?;
    Ok((bytes.len() as u64 <= cap).then_some(bytes))
}

/// Reads until `buf` is full or the input ends; returns the bytes read.
pub(crate) fn fill<R: Read>(reader: &mut R, buf: &mut [u8]) -> io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match reader.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

/// The (i, j, k) and value of the first sample of an x-fastest grid of `dims` that is NaN
/// or infinite, if any.
pub(crate) fn first_non_finite(data: &[f32], dims: [usize; 3]) -> Option<([usize; 3], f32)> {
    // Branch-free over blocks (it vectorises); the position only inside a bad block.
    const BLOCK: usize = 4096;
    let block = data.chunks(BLOCK).position(|b| !all_finite(b))?;
    let start = block * BLOCK;
    let at = start + data[start..].iter().position(|v| !v.is_finite())?;
    let (i, rest) = (at % dims[0], at / dims[0]);
    Some(([i, rest % dims[1], rest / dims[1]], data[at]))
}

/// The error for an I/O failure while reading from `name`: gzip faults say the compressed
/// data is truncated or corrupt, anything else names the source.
pub(crate) fn io_error(name: &str, e: io::Error) -> VolumeError {
    if gzip::is_gzip_fault(&e) {
        VolumeError::Gzip(e.to_string())
    } else {
        VolumeError::Io {
            path: name.to_string(),
            message: e.to_string(),
        }
    }
}

pub(crate) fn failure(name: &str, f: ReadFailure) -> VolumeError {
    match f {
        ReadFailure::Volume(e) => e,
        ReadFailure::Io(e) => io_error(name, e),
    }
}

/// A cubic volume from decoded samples, refusing NaN and infinite values.
pub(crate) fn finite_volume(
    dims: [usize; 3],
    spacing: [f64; 3],
    data: Vec<f32>,
) -> Result<CubicVolume, VolumeError> {
    if let Some((index, value)) = first_non_finite(&data, dims) {
        return Err(VolumeError::NotFinite { index, value });
    }
    Ok(CubicVolume::new(dims, spacing, data))
}

/// Spacing must be finite and positive on every axis.
pub(crate) fn check_spacing(spacing: [f64; 3]) -> Result<(), VolumeError> {
    if spacing.iter().all(|s| s.is_finite() && *s > 0.0) {
        Ok(())
    } else {
        Err(VolumeError::BadSpacing(spacing))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_dtype_decodes_both_byte_orders() {
        let cases: [(DType, Vec<u8>, f64); 8] = [
            (DType::U8, vec![200], 200.0),
            (DType::I8, vec![0xfe], -2.0),
            (DType::U16, 40000u16.to_le_bytes().to_vec(), 40000.0),
            (DType::I16, (-1234i16).to_le_bytes().to_vec(), -1234.0),
            (DType::U32, 3_000_000u32.to_le_bytes().to_vec(), 3.0e6),
            (DType::I32, (-70000i32).to_le_bytes().to_vec(), -70000.0),
            (DType::F32, 1.5f32.to_le_bytes().to_vec(), 1.5),
            (DType::F64, (-2.25f64).to_le_bytes().to_vec(), -2.25),
        ];
        for (dtype, le, want) in cases {
            assert_eq!(le.len(), dtype.size());
            let be: Vec<u8> = le.iter().rev().copied().collect();
            for (bytes, endian) in [(le, Endian::Little), (be, Endian::Big)] {
                let mut out = Vec::new();
                decode_into(&bytes, dtype, endian, Scale::IDENTITY, &mut out);
                assert_eq!(out, vec![want as f32], "{dtype:?} {endian:?}");
                out.clear();
                decode_into(
                    &bytes,
                    dtype,
                    endian,
                    Scale {
                        slope: 2.0,
                        inter: 1.0,
                    },
                    &mut out,
                );
                assert_eq!(
                    out,
                    vec![(want * 2.0 + 1.0) as f32],
                    "{dtype:?} {endian:?} scaled"
                );
            }
        }
    }

    #[test]
    fn first_non_finite_reports_i_j_k() {
        let mut data = vec![0.0f32; 2 * 3 * 4];
        data[(3 * 3 + 2) * 2 + 1] = f32::NAN; // (1, 2, 3)
        let (index, value) = first_non_finite(&data, [2, 3, 4]).unwrap();
        assert_eq!(index, [1, 2, 3]);
        assert!(value.is_nan());
    }

    #[test]
    fn sample_count_refuses_overflow_and_huge_volumes() {
        assert_eq!(sample_count([2, 3, 4], 1).unwrap(), 24);
        assert_eq!(sample_count([2, 3, 4], 4).unwrap(), 96);
        assert!(matches!(
            sample_count([usize::MAX, 2, 2], 1),
            Err(VolumeError::SizeOverflow { .. })
        ));
        assert!(matches!(
            sample_count([1025, 1024, 1024], 1),
            Err(VolumeError::TooLarge { .. })
        ));
        assert!(matches!(
            sample_count([1, 0, 1], 1),
            Err(VolumeError::ZeroDims { .. })
        ));
    }
}
