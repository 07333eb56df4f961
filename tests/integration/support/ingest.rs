//! Helpers shared by the ingest tests: sample values of every type, their bytes, gzip,
//! scratch files and NIfTI-1 files written byte by byte.

use std::io::Write;
use std::path::PathBuf;

use flate2::write::GzEncoder;
use flate2::Compression;
use latticeray::volume::ingest::{DType, Endian};

pub const ALL_DTYPES: [DType; 8] = [
    DType::U8,
    DType::I8,
    DType::U16,
    DType::I16,
    DType::U32,
    DType::I32,
    DType::F32,
    DType::F64,
];

pub const BOTH_ENDIANS: [Endian; 2] = [Endian::Little, Endian::Big];

/// `n` distinct-ish values that `dtype` holds exactly and f32 represents exactly, using
/// the type's extremes (and negatives where it has them).
pub fn sample_values(dtype: DType, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let i = i as f64;
            match dtype {
                DType::U8 => (i * 37.0) % 256.0,
                DType::I8 => (i * 37.0) % 256.0 - 128.0,
                DType::U16 => (i * 4099.0) % 65536.0,
                DType::I16 => (i * 4099.0) % 65536.0 - 32768.0,
                DType::U32 => (i * 65537.0) % 16_777_216.0,
                DType::I32 => (i * 65537.0) % 16_777_216.0 - 8_388_608.0,
                DType::F32 | DType::F64 => (i - n as f64 / 2.0) * 0.25,
            }
        })
        .collect()
}

/// The bytes of `values` as samples of `dtype` in `endian` order.
pub fn encode(values: &[f64], dtype: DType, endian: Endian) -> Vec<u8> {
    let mut out = Vec::with_capacity(values.len() * dtype.size());
    for &v in values {
        let mut le: Vec<u8> = match dtype {
            DType::U8 => vec![v as u8],
            DType::I8 => vec![v as i8 as u8],
            DType::U16 => (v as u16).to_le_bytes().to_vec(),
            DType::I16 => (v as i16).to_le_bytes().to_vec(),
            DType::U32 => (v as u32).to_le_bytes().to_vec(),
            DType::I32 => (v as i32).to_le_bytes().to_vec(),
            DType::F32 => (v as f32).to_le_bytes().to_vec(),
            DType::F64 => v.to_le_bytes().to_vec(),
        };
        if endian == Endian::Big {
            le.reverse();
        }
        out.extend(le);
    }
    out
}

pub fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut enc = GzEncoder::new(Vec::new(), Compression::default());
    enc.write_all(bytes).unwrap();
    enc.finish().unwrap()
}

/// A fresh path in the temp dir, unique to this process and `name`.
pub fn scratch_path(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("latticeray-ingest-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

pub fn as_f32(values: &[f64]) -> Vec<f32> {
    values.iter().map(|&v| v as f32).collect()
}

/// Position of sample (i, j, k) in an x-fastest grid of `dims`.
pub fn linear(dims: [usize; 3], [i, j, k]: [usize; 3]) -> usize {
    (k * dims[1] + j) * dims[0] + i
}
