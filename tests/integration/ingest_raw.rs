//! Raw volumes: round trips of every type and byte order, and every bad input.

use std::io::Read;

use crate::support::ingest::*;
use latticeray::volume::ingest::{
    load_path, parse_bytes, parse_raw, read_raw, DType, Endian, RawSpec,
};
use latticeray::volume::VolumeError;

const DIMS: [usize; 3] = [5, 4, 3];

fn spec(dtype: DType, endian: Endian) -> RawSpec {
    RawSpec {
        dims: DIMS,
        dtype,
        endian,
        spacing: [0.5, 1.0, 2.0],
    }
}

#[test]
fn every_dtype_and_endian_round_trips() {
    for dtype in ALL_DTYPES {
        for endian in BOTH_ENDIANS {
            let values = sample_values(dtype, 60);
            let bytes = encode(&values, dtype, endian);
            let s = spec(dtype, endian);
            let vol = parse_raw(&bytes, &s).unwrap();
            assert_eq!(vol.dims, DIMS);
            assert_eq!(vol.spacing, [0.5, 1.0, 2.0]);
            assert_eq!(vol.data, as_f32(&values), "{dtype:?} {endian:?}");
            // x fastest: sample (i, j, k) is value (k·4 + j)·5 + i.
            assert_eq!(vol.at(1, 2, 2), values[(2 * 4 + 2) * 5 + 1] as f32);
            assert_eq!(read_raw(bytes.as_slice(), &s).unwrap(), vol);
            assert_eq!(parse_bytes(&bytes, Some(&s)).unwrap(), vol);
        }
    }
}

/// A reader that hands out at most 3 bytes per call, like a slow socket.
struct Trickle<'a>(&'a [u8]);

impl Read for Trickle<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = buf.len().min(3).min(self.0.len());
        buf[..n].copy_from_slice(&self.0[..n]);
        self.0 = &self.0[n..];
        Ok(n)
    }
}

#[test]
fn streaming_reader_handles_short_reads() {
    let values = sample_values(DType::F64, 60);
    let bytes = encode(&values, DType::F64, Endian::Big);
    let vol = read_raw(Trickle(&bytes), &spec(DType::F64, Endian::Big)).unwrap();
    assert_eq!(vol.data, as_f32(&values));
}

#[test]
fn load_path_reads_a_raw_file_with_its_spec() {
    let values = sample_values(DType::U16, 60);
    let path = scratch_path("volume.raw");
    std::fs::write(&path, encode(&values, DType::U16, Endian::Little)).unwrap();
    let vol = load_path(&path, Some(&spec(DType::U16, Endian::Little))).unwrap();
    assert_eq!(vol.data, as_f32(&values));
    let err = load_path(&path, None).unwrap_err().to_string();
    assert!(
        err.contains("cannot tell the format") && err.contains("volume.raw"),
        "{err}"
    );
    assert!(err.contains("dims, dtype, endian and spacing"), "{err}");
}

#[test]
fn load_path_names_a_missing_file() {
    let path = scratch_path("no-such-file.raw");
    let err = load_path(&path, Some(&spec(DType::U8, Endian::Little))).unwrap_err();
    assert!(matches!(err, VolumeError::Io { .. }), "{err}");
    assert!(err.to_string().contains("no-such-file.raw"), "{err}");
}

#[test]
fn spec_uses_the_contract_serde_names() {
    let s: RawSpec = serde_json::from_str(
        r#"{"dims": [2, 3, 4], "dtype": "i16", "endian": "big", "spacing": [1, 1, 2]}"#,
    )
    .unwrap();
    assert_eq!(
        s,
        RawSpec {
            dims: [2, 3, 4],
            dtype: DType::I16,
            endian: Endian::Big,
            spacing: [1.0, 1.0, 2.0]
        }
    );
    for (name, dtype) in [
        ("u8", DType::U8),
        ("u16", DType::U16),
        ("i16", DType::I16),
        ("f32", DType::F32),
    ] {
        assert_eq!(
            serde_json::to_string(&dtype).unwrap(),
            format!("\"{name}\"")
        );
    }
    assert_eq!(
        serde_json::to_string(&Endian::Little).unwrap(),
        "\"little\""
    );
    let err = serde_json::from_str::<RawSpec>(
        r#"{"dims": [2, 3, 4], "dtype": "i16", "endian": "big", "spacing": [1, 1, 2], "x": 1}"#,
    )
    .unwrap_err();
    assert!(err.to_string().contains("unknown field `x`"), "{err}");
}

#[test]
fn short_data_says_expected_and_received_counts() {
    let s = spec(DType::U16, Endian::Little);
    let err = parse_raw(&[0u8; 119], &s).unwrap_err();
    assert!(
        matches!(
            err,
            VolumeError::ByteCount {
                expected: 120,
                got: 119
            }
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("expected 120 bytes"), "{err}");
    assert!(err.to_string().contains("got 119"), "{err}");
    let err = read_raw(&[0u8; 7][..], &s).unwrap_err();
    assert!(
        matches!(
            err,
            VolumeError::ByteCount {
                expected: 120,
                got: 7
            }
        ),
        "{err:?}"
    );
}

#[test]
fn long_data_says_expected_and_received_counts() {
    let s = spec(DType::U8, Endian::Little);
    let err = parse_raw(&[0u8; 61], &s).unwrap_err();
    assert!(
        matches!(
            err,
            VolumeError::ByteCount {
                expected: 60,
                got: 61
            }
        ),
        "{err:?}"
    );
    let err = read_raw(&[0u8; 1000][..], &s).unwrap_err();
    assert!(
        matches!(
            err,
            VolumeError::ByteCount {
                expected: 60,
                got: 1000
            }
        ),
        "{err:?}"
    );
}

#[test]
fn zero_dims_are_refused() {
    let s = RawSpec {
        dims: [4, 0, 4],
        ..spec(DType::U8, Endian::Little)
    };
    let err = parse_raw(&[], &s).unwrap_err();
    assert!(matches!(err, VolumeError::ZeroDims { .. }), "{err:?}");
    assert!(
        err.to_string().contains("at least 1, got [4, 0, 4]"),
        "{err}"
    );
}

#[test]
fn overflowing_dims_are_refused() {
    let s = RawSpec {
        dims: [usize::MAX, 2, 3],
        ..spec(DType::F32, Endian::Little)
    };
    let err = parse_raw(&[0; 16], &s).unwrap_err();
    assert!(matches!(err, VolumeError::SizeOverflow { .. }), "{err:?}");
    assert!(err.to_string().contains("overflows"), "{err}");
}

#[test]
fn dims_beyond_the_limit_are_refused_before_reading() {
    let s = RawSpec {
        dims: [2048, 2048, 2048],
        ..spec(DType::U8, Endian::Little)
    };
    let err = read_raw(&[0; 16][..], &s).unwrap_err();
    assert!(
        matches!(
            err,
            VolumeError::TooLarge {
                samples: 8_589_934_592,
                ..
            }
        ),
        "{err:?}"
    );
    assert!(
        err.to_string()
            .contains("more than the limit of 1073741824"),
        "{err}"
    );
}

#[test]
fn nan_and_infinite_samples_name_their_index() {
    for (bad, word) in [
        (f64::NAN, "NaN"),
        (f64::INFINITY, "inf"),
        (f64::NEG_INFINITY, "-inf"),
    ] {
        let mut values = vec![1.0; 60];
        values[linear(DIMS, [3, 1, 2])] = bad;
        values[59] = f64::NAN; // a later one is not the one reported
        for dtype in [DType::F32, DType::F64] {
            let bytes = encode(&values, dtype, Endian::Little);
            let err = parse_raw(&bytes, &spec(dtype, Endian::Little)).unwrap_err();
            assert!(
                matches!(
                    err,
                    VolumeError::NotFinite {
                        index: [3, 1, 2],
                        ..
                    }
                ),
                "{err:?}"
            );
            let msg = err.to_string();
            assert!(msg.contains("[3, 1, 2]") && msg.contains(word), "{msg}");
        }
    }
}

#[test]
fn f64_beyond_f32_range_is_not_finite() {
    let mut values = vec![0.0; 60];
    values[1] = 1e300;
    let bytes = encode(&values, DType::F64, Endian::Big);
    let err = parse_raw(&bytes, &spec(DType::F64, Endian::Big)).unwrap_err();
    assert!(
        matches!(
            err,
            VolumeError::NotFinite {
                index: [1, 0, 0],
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn bad_spacing_is_refused() {
    for spacing in [
        [1.0, 0.0, 1.0],
        [1.0, -1.0, 1.0],
        [f64::NAN, 1.0, 1.0],
        [1.0, 1.0, f64::INFINITY],
    ] {
        let s = RawSpec {
            spacing,
            ..spec(DType::U8, Endian::Little)
        };
        let err = parse_raw(&[0; 60], &s).unwrap_err();
        assert!(matches!(err, VolumeError::BadSpacing(_)), "{err:?}");
        assert!(err.to_string().contains("finite numbers > 0"), "{err}");
    }
}

#[test]
fn unknown_bytes_without_a_spec_are_refused() {
    let err = parse_bytes(&[1, 2, 3, 4], None).unwrap_err();
    assert!(matches!(err, VolumeError::UnknownFormat { .. }), "{err:?}");
    assert!(err.to_string().contains("neither NIfTI-1"), "{err}");
}

#[test]
fn an_f32_file_of_several_chunks_reads_as_the_same_bytes_in_memory() {
    // 327,680 samples: more than one 1 MiB chunk of the file reader, the last one partial.
    let dims = [64, 64, 80];
    let n = dims.iter().product::<usize>();
    let values: Vec<f64> = (0..n)
        .map(|i| ((i * 7919) % 1000) as f64 * 0.25 - 80.0)
        .collect();
    for endian in BOTH_ENDIANS {
        let s = RawSpec {
            dims,
            dtype: DType::F32,
            endian,
            spacing: [1.0; 3],
        };
        let mut bytes = encode(&values, DType::F32, endian);
        let path = scratch_path(&format!("chunks-{endian:?}.raw"));
        std::fs::write(&path, &bytes).unwrap();
        let vol = load_path(&path, Some(&s)).unwrap();
        assert_eq!(vol, parse_raw(&bytes, &s).unwrap(), "{endian:?}");
        assert_eq!(vol.data, as_f32(&values), "{endian:?}");
        // A NaN in the second chunk is found with its index.
        let at = [3, 2, 70];
        let bad = match endian {
            Endian::Little => f32::NAN.to_le_bytes(),
            Endian::Big => f32::NAN.to_be_bytes(),
        };
        let i = linear(dims, at);
        bytes[4 * i..4 * i + 4].copy_from_slice(&bad);
        std::fs::write(&path, &bytes).unwrap();
        let err = load_path(&path, Some(&s)).unwrap_err();
        assert!(
            matches!(err, VolumeError::NotFinite { index, .. } if index == at),
            "{err:?}"
        );
        // A file one sample longer than its spec is refused with both counts.
        bytes.extend_from_slice(&[0; 4]);
        std::fs::write(&path, &bytes).unwrap();
        let err = load_path(&path, Some(&s)).unwrap_err();
        assert!(matches!(err, VolumeError::ByteCount { .. }), "{err:?}");
    }
}
