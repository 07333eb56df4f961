//! NumPy `.npy` (format version 1.0) encoding of float32 arrays: the magic string, the
//! version, a little-endian u16 header length, a Python-dict header padded with spaces and
//! ended by '\n' so the data starts at a multiple of 64 bytes, then the values as
//! little-endian float32 in C (row-major) order.

const MAGIC: &[u8] = b"\x93NUMPY";
/// Magic (6) + version (2) + header length (2).
const PREAMBLE_LEN: usize = 10;
const ALIGN: usize = 64;

/// The `.npy` bytes of a float32 array of `shape` holding `data` in C order. The caller
/// guarantees `data.len()` is the product of `shape`.
pub fn encode_f32(shape: &[usize], data: &[f32]) -> Vec<u8> {
    debug_assert_eq!(shape.iter().product::<usize>(), data.len());
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    // A 1-tuple needs its trailing comma in Python syntax.
    let shape_text = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape_text}, }}");
    let unpadded = PREAMBLE_LEN + header.len() + 1;
    let padding = (ALIGN - unpadded % ALIGN) % ALIGN;
    header.extend(std::iter::repeat_n(' ', padding));
    header.push('\n');

    let mut out = Vec::with_capacity(PREAMBLE_LEN + header.len() + 4 * data.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    // Headers here are under 200 bytes, far below the u16 limit of format 1.0.
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_matches_numpy_byte_for_byte() {
        // What numpy 1.x/2.x writes for np.save(f, np.zeros((2, 3), '<f4')).
        let bytes = encode_f32(&[2, 3], &[0.0; 6]);
        let header = "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }";
        let mut expected = b"\x93NUMPY\x01\x00\x76\x00".to_vec();
        expected.extend_from_slice(header.as_bytes());
        expected.extend(std::iter::repeat_n(b' ', 118 - header.len() - 1));
        expected.push(b'\n');
        expected.extend_from_slice(&[0; 24]);
        assert_eq!(bytes, expected);
    }

    #[test]
    fn data_is_aligned_and_little_endian() {
        for shape in [vec![5], vec![3, 4], vec![2, 3, 3], vec![1000, 1000, 3]] {
            let n = shape.iter().product();
            let data: Vec<f32> = (0..n).map(|k| k as f32 * 0.5 - 1.0).collect();
            let bytes = encode_f32(&shape, &data);
            let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
            let start = PREAMBLE_LEN + header_len;
            assert_eq!(start % ALIGN, 0, "{shape:?}");
            assert_eq!(bytes[start - 1], b'\n');
            assert_eq!(bytes.len(), start + 4 * n);
            assert_eq!(&bytes[start + 4..start + 8], &(-0.5f32).to_le_bytes());
        }
        let one = encode_f32(&[5], &[0.0; 5]);
        assert!(String::from_utf8_lossy(&one).contains("'shape': (5,), }"));
    }
}
