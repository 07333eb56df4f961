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

/// The header fields these tests vary; the rest are zero.
#[derive(Clone)]
pub struct Nii {
    pub dim: [i16; 8],
    pub datatype: i16,
    pub bitpix: i16,
    pub pixdim: [f32; 8],
    pub vox_offset: f32,
    pub slope: f32,
    pub inter: f32,
    pub magic: [u8; 4],
    pub endian: Endian,
    /// Bytes between the header and vox_offset (the extender and extensions).
    pub extension: Vec<u8>,
}

pub fn code(dtype: DType) -> (i16, i16) {
    match dtype {
        DType::U8 => (2, 8),
        DType::I8 => (256, 8),
        DType::U16 => (512, 16),
        DType::I16 => (4, 16),
        DType::U32 => (768, 32),
        DType::I32 => (8, 32),
        DType::F32 => (16, 32),
        DType::F64 => (64, 64),
    }
}

impl Nii {
    pub fn new(dims: [usize; 3], dtype: DType, endian: Endian) -> Nii {
        let (datatype, bitpix) = code(dtype);
        Nii {
            dim: [
                3,
                dims[0] as i16,
                dims[1] as i16,
                dims[2] as i16,
                1,
                1,
                1,
                1,
            ],
            datatype,
            bitpix,
            pixdim: [1.0, 0.5, 1.5, 2.0, 1.0, 0.0, 0.0, 0.0],
            vox_offset: 352.0,
            slope: 0.0,
            inter: 0.0,
            magic: *b"n+1\0",
            endian,
            extension: vec![0; 4],
        }
    }

    pub fn header(&self) -> Vec<u8> {
        let mut h = vec![0u8; 348];
        let big = self.endian == Endian::Big;
        let put = |h: &mut Vec<u8>, at: usize, le: &[u8]| {
            let mut b = le.to_vec();
            if big {
                b.reverse();
            }
            h[at..at + b.len()].copy_from_slice(&b);
        };
        put(&mut h, 0, &348i32.to_le_bytes());
        for (n, d) in self.dim.iter().enumerate() {
            put(&mut h, 40 + 2 * n, &d.to_le_bytes());
        }
        put(&mut h, 70, &self.datatype.to_le_bytes());
        put(&mut h, 72, &self.bitpix.to_le_bytes());
        for (n, p) in self.pixdim.iter().enumerate() {
            put(&mut h, 76 + 4 * n, &p.to_le_bytes());
        }
        put(&mut h, 108, &self.vox_offset.to_le_bytes());
        put(&mut h, 112, &self.slope.to_le_bytes());
        put(&mut h, 116, &self.inter.to_le_bytes());
        h[344..348].copy_from_slice(&self.magic);
        h
    }

    pub fn file(&self, data: &[u8]) -> Vec<u8> {
        let mut f = self.header();
        f.extend(&self.extension);
        f.extend(data);
        f
    }
}
