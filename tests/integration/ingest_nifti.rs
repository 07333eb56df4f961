//! NIfTI-1 (.nii, .nii.gz): files written here by hand, byte by byte, from the NIfTI-1
//! header layout; round trips of every supported type and byte order, and bad headers.

use crate::support::ingest::*;
use latticeray::volume::ingest::{load_path, parse_bytes, read_nifti, DType, Endian};
use latticeray::volume::VolumeError;
use proptest::prelude::*;

const DIMS: [usize; 3] = [4, 3, 2];

#[test]
fn every_dtype_and_endian_round_trips_plain_and_gzip() {
    for dtype in ALL_DTYPES {
        for endian in BOTH_ENDIANS {
            let values = sample_values(dtype, 24);
            let file = Nii::new(DIMS, dtype, endian).file(&encode(&values, dtype, endian));
            for bytes in [file.clone(), gzip(&file)] {
                let vol = parse_bytes(&bytes, None).unwrap();
                assert_eq!(vol.dims, DIMS);
                assert_eq!(vol.spacing, [0.5, 1.5, 2.0]);
                assert_eq!(vol.data, as_f32(&values), "{dtype:?} {endian:?}");
                assert_eq!(read_nifti(bytes.as_slice()).unwrap(), vol);
            }
        }
    }
}

#[test]
fn load_path_reads_nii_and_nii_gz() {
    let values = sample_values(DType::I16, 24);
    let file =
        Nii::new(DIMS, DType::I16, Endian::Big).file(&encode(&values, DType::I16, Endian::Big));
    let plain = scratch_path("head.nii");
    let packed = scratch_path("head.nii.gz");
    let unnamed = scratch_path("head.bin");
    std::fs::write(&plain, &file).unwrap();
    std::fs::write(&packed, gzip(&file)).unwrap();
    std::fs::write(&unnamed, gzip(&file)).unwrap();
    for path in [&plain, &packed, &unnamed] {
        let vol = load_path(path, None).unwrap();
        assert_eq!(vol.data, as_f32(&values), "{}", path.display());
    }
}

#[test]
fn extensions_before_vox_offset_are_skipped() {
    let mut nii = Nii::new(DIMS, DType::U8, Endian::Little);
    nii.extension = vec![1, 0, 0, 0];
    nii.extension.extend(32i32.to_le_bytes()); // esize
    nii.extension.extend(4i32.to_le_bytes()); // ecode
    nii.extension.extend([7u8; 24]);
    nii.vox_offset = 384.0;
    let values = sample_values(DType::U8, 24);
    let vol = parse_bytes(&nii.file(&encode(&values, DType::U8, Endian::Little)), None).unwrap();
    assert_eq!(vol.data, as_f32(&values));
}

#[test]
fn scl_slope_and_inter_are_applied() {
    let mut nii = Nii::new(DIMS, DType::I16, Endian::Little);
    nii.slope = 0.5;
    nii.inter = -10.0;
    let values = sample_values(DType::I16, 24);
    let vol = parse_bytes(
        &nii.file(&encode(&values, DType::I16, Endian::Little)),
        None,
    )
    .unwrap();
    let want: Vec<f32> = values.iter().map(|v| (v * 0.5 - 10.0) as f32).collect();
    assert_eq!(vol.data, want);
    // A slope of 0 means no scaling.
    nii.slope = 0.0;
    let vol = parse_bytes(
        &nii.file(&encode(&values, DType::I16, Endian::Little)),
        None,
    )
    .unwrap();
    assert_eq!(vol.data, as_f32(&values));
}

#[test]
fn a_4d_file_with_one_time_point_is_a_volume() {
    let mut nii = Nii::new(DIMS, DType::U8, Endian::Little);
    nii.dim[0] = 4;
    let vol = parse_bytes(&nii.file(&[3; 24]), None).unwrap();
    assert_eq!(vol.dims, DIMS);
}

#[test]
fn non_3d_files_are_refused() {
    let mut nii = Nii::new(DIMS, DType::U8, Endian::Little);
    nii.dim[0] = 4;
    nii.dim[4] = 2;
    let err = parse_bytes(&nii.file(&[3; 48]), None).unwrap_err();
    assert!(matches!(err, VolumeError::NotThreeD { .. }), "{err:?}");
    assert!(
        err.to_string().contains("4-D with dims [4, 3, 2, 2]"),
        "{err}"
    );
    assert!(err.to_string().contains("only 3-D volumes"), "{err}");
    let mut nii = Nii::new(DIMS, DType::U8, Endian::Little);
    nii.dim[0] = 2;
    let err = parse_bytes(&nii.file(&[3; 12]), None).unwrap_err();
    assert!(err.to_string().contains("2-D"), "{err}");
}

#[test]
fn unsupported_datatypes_are_named_with_the_supported_list() {
    let mut nii = Nii::new(DIMS, DType::U8, Endian::Little);
    nii.datatype = 128; // RGB24
    let err = parse_bytes(&nii.file(&[0; 72]), None).unwrap_err();
    assert!(
        matches!(err, VolumeError::UnsupportedType { .. }),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("Rgb24 (code 128)") && msg.contains("uint8, int8, int16"),
        "{msg}"
    );
    nii.datatype = 9999;
    let err = parse_bytes(&nii.file(&[0; 24]), None).unwrap_err();
    assert!(err.to_string().contains("code 9999"), "{err}");
}

#[test]
fn wrong_data_size_says_expected_and_received() {
    let nii = Nii::new(DIMS, DType::U16, Endian::Little);
    let err = parse_bytes(&nii.file(&[0; 40]), None).unwrap_err();
    assert!(
        matches!(
            err,
            VolumeError::ByteCount {
                expected: 48,
                got: 40
            }
        ),
        "{err:?}"
    );
    let err = parse_bytes(&nii.file(&[0; 50]), None).unwrap_err();
    assert!(
        matches!(
            err,
            VolumeError::ByteCount {
                expected: 48,
                got: 50
            }
        ),
        "{err:?}"
    );
}

#[test]
fn truncated_gzip_is_reported_as_such() {
    let values = sample_values(DType::F32, 24);
    let file = Nii::new(DIMS, DType::F32, Endian::Little).file(&encode(
        &values,
        DType::F32,
        Endian::Little,
    ));
    let packed = gzip(&file);
    let cut = &packed[..packed.len() - 12];
    let err = parse_bytes(cut, None).unwrap_err();
    assert!(matches!(err, VolumeError::Gzip(_)), "{err:?}");
    assert!(err.to_string().contains("truncated or corrupt"), "{err}");
    let path = scratch_path("cut.nii.gz");
    std::fs::write(&path, cut).unwrap();
    assert!(matches!(load_path(&path, None), Err(VolumeError::Gzip(_))));
}

#[test]
fn nan_samples_name_their_index() {
    let mut values = vec![0.0; 24];
    values[linear(DIMS, [3, 2, 1])] = f64::NAN;
    let file =
        Nii::new(DIMS, DType::F32, Endian::Big).file(&encode(&values, DType::F32, Endian::Big));
    let err = parse_bytes(&file, None).unwrap_err();
    assert!(
        matches!(
            err,
            VolumeError::NotFinite {
                index: [3, 2, 1],
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn bad_header_fields_are_named() {
    let base = Nii::new(DIMS, DType::U8, Endian::Little);
    let cases: Vec<(Nii, &str)> = vec![
        (
            Nii {
                dim: [3, 4, 0, 2, 1, 1, 1, 1],
                ..base.clone()
            },
            "at least 1, got [4, 0, 2]",
        ),
        (
            Nii {
                dim: [3, 4, -3, 2, 1, 1, 1, 1],
                ..base.clone()
            },
            "dim[2] is -3",
        ),
        (
            Nii {
                pixdim: [1.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
                ..base.clone()
            },
            "spacing must be",
        ),
        (
            Nii {
                vox_offset: 100.0,
                ..base.clone()
            },
            "vox_offset is 100",
        ),
        (
            Nii {
                vox_offset: 352.5,
                ..base.clone()
            },
            "vox_offset is 352.5",
        ),
        (
            Nii {
                vox_offset: 100_000.0,
                ..base.clone()
            },
            "before the data at vox_offset",
        ),
        (
            Nii {
                magic: *b"ni1\0",
                ..base.clone()
            },
            ".hdr/.img pair",
        ),
        (
            Nii {
                slope: f32::INFINITY,
                ..base.clone()
            },
            "scl_slope inf",
        ),
    ];
    for (nii, want) in cases {
        let err = parse_bytes(&nii.file(&[1; 24]), None)
            .unwrap_err()
            .to_string();
        assert!(err.contains(want), "expected '{want}' in: {err}");
    }
}

#[test]
fn a_cut_header_is_reported() {
    let file = Nii::new(DIMS, DType::U8, Endian::Little).file(&[1; 24]);
    let err = read_nifti(&file[..200]).unwrap_err();
    assert!(
        err.to_string().contains("ends inside the 348-byte header"),
        "{err}"
    );
    let err = read_nifti(&gzip(&file[..200])[..]).unwrap_err();
    assert!(
        err.to_string().contains("ends inside the 348-byte header"),
        "{err}"
    );
    let err = read_nifti(&[0u8; 400][..]).unwrap_err();
    assert!(err.to_string().contains("not a NIfTI-1 file"), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Random damage to a valid file (plain or gzip) gives an error or a volume, never a
    /// panic.
    #[test]
    fn damaged_files_never_panic(
        edits in prop::collection::vec((0usize..400, any::<u8>()), 1..8),
        cut in 0usize..400,
        packed in any::<bool>(),
    ) {
        let mut file = Nii::new(DIMS, DType::I16, Endian::Big).file(&[5; 48]);
        if packed {
            file = gzip(&file);
        }
        for (at, b) in edits {
            let at = at % file.len();
            file[at] = b;
        }
        file.truncate(file.len() - cut.min(file.len()));
        let _ = parse_bytes(&file, None);
    }
}
