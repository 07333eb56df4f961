//! NIfTI-1 files written byte by byte from the NIfTI-1 header layout.

use latticeray::volume::ingest::{DType, Endian};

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
    /// sform_code, and the sform's rows (index → scanner) when it is > 0.
    pub sform_code: i16,
    pub srow: [[f32; 4]; 3],
    /// qform_code, and the quaternion b, c, d and offset x, y, z when it is > 0.
    pub qform_code: i16,
    pub quatern: [f32; 6],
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
            sform_code: 0,
            srow: [[0.0; 4]; 3],
            qform_code: 0,
            quatern: [0.0; 6],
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
        put(&mut h, 252, &self.qform_code.to_le_bytes());
        put(&mut h, 254, &self.sform_code.to_le_bytes());
        for (n, q) in self.quatern.iter().enumerate() {
            put(&mut h, 256 + 4 * n, &q.to_le_bytes());
        }
        for (r, row) in self.srow.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                put(&mut h, 280 + 16 * r + 4 * c, &v.to_le_bytes());
            }
        }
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
