//! NRRD (.nrrd): raw and gzip round trips of every type and byte order, the header
//! fields, and every bad header.

use crate::support::ingest::*;
use latticeray::volume::ingest::{
    load_path, parse_bytes, parse_nrrd_header, read_nrrd, DType, Endian, NrrdEncoding,
};
use latticeray::volume::VolumeError;
use proptest::prelude::*;

const DIMS: [usize; 3] = [3, 4, 2];

fn type_name(dtype: DType) -> &'static str {
    match dtype {
        DType::U8 => "uchar",
        DType::I8 => "signed char",
        DType::U16 => "unsigned short",
        DType::I16 => "short",
        DType::U32 => "uint",
        DType::I32 => "int32",
        DType::F32 => "float",
        DType::F64 => "double",
    }
}

fn endian_name(endian: Endian) -> &'static str {
    match endian {
        Endian::Little => "little",
        Endian::Big => "big",
    }
}

/// A header with the given field lines, then the blank line.
fn header(lines: &[&str]) -> Vec<u8> {
    let mut text = String::from("NRRD0004\n");
    for l in lines {
        text.push_str(l);
        text.push('\n');
    }
    text.push('\n');
    text.into_bytes()
}

fn file(lines: &[&str], data: &[u8]) -> Vec<u8> {
    let mut f = header(lines);
    f.extend(data);
    f
}

#[test]
fn every_dtype_endian_and_encoding_round_trips() {
    for dtype in ALL_DTYPES {
        for endian in BOTH_ENDIANS {
            let values = sample_values(dtype, 24);
            let data = encode(&values, dtype, endian);
            for (encoding, body) in [("raw", data.clone()), ("gzip", gzip(&data))] {
                let t = format!("type: {}", type_name(dtype));
                let e = format!("endian: {}", endian_name(endian));
                let enc = format!("encoding: {encoding}");
                let lines = [
                    t.as_str(),
                    "dimension: 3",
                    "sizes: 3 4 2",
                    "spacings: 0.5 1 2.5",
                    enc.as_str(),
                    e.as_str(),
                ];
                let bytes = file(&lines, &body);
                let vol = parse_bytes(&bytes, None).unwrap();
                assert_eq!(vol.dims, DIMS);
                assert_eq!(vol.spacing, [0.5, 1.0, 2.5]);
                assert_eq!(vol.data, as_f32(&values), "{dtype:?} {endian:?} {encoding}");
                assert_eq!(read_nrrd(bytes.as_slice()).unwrap(), vol);
            }
        }
    }
}

#[test]
fn type_aliases_are_understood() {
    for (name, dtype) in [
        ("uint8", DType::U8),
        ("unsigned char", DType::U8),
        ("int8", DType::I8),
        ("int16", DType::I16),
        ("short int", DType::I16),
        ("ushort", DType::U16),
        ("uint16", DType::U16),
        ("int", DType::I32),
        ("unsigned int", DType::U32),
    ] {
        let t = format!("type: {name}");
        let h = header(&[
            &t,
            "dimension: 3",
            "sizes: 1 1 1",
            "encoding: raw",
            "endian: little",
        ]);
        assert_eq!(parse_nrrd_header(&h).unwrap().0.dtype, dtype, "{name}");
    }
}

#[test]
fn comments_pairs_crlf_and_other_fields_are_skipped() {
    let text = "NRRD0005\r\n# a comment: with a colon\r\ntype: uint8\r\ncontent: head\r\n\
                dimension: 3\r\nspace: left-posterior-superior\r\nsizes: 3 4 2\r\n\
                space directions: (-0.5, 0,0) (0,1.5,0) (0,0,2)\r\n\
                space origin: (1,2,3)\r\nkinds: domain domain domain\r\nmodality:=CT\r\n\
                encoding: raw\r\nbyte skip: 0\r\n\r\n";
    let mut bytes = text.as_bytes().to_vec();
    let (h, offset) = parse_nrrd_header(&bytes).unwrap();
    assert_eq!(offset, bytes.len());
    assert_eq!(h.dims, DIMS);
    assert_eq!(h.spacing, [0.5, 1.5, 2.0]);
    // World (0.5, 0, 0) is index (1, 0, 0): LPS (0.5, 2, 3), so RAS (−0.5, −2, 3).
    assert_eq!(h.to_scanner.apply_point([0.5, 0.0, 0.0]), [-0.5, -2.0, 3.0]);
    assert_eq!(h.encoding, NrrdEncoding::Raw);
    bytes.extend([9u8; 24]);
    assert_eq!(parse_bytes(&bytes, None).unwrap().data, vec![9.0; 24]);
}

#[test]
fn missing_spacing_means_one() {
    let h = header(&[
        "type: uchar",
        "dimension: 3",
        "sizes: 3 4 2",
        "encoding: raw",
    ]);
    assert_eq!(parse_nrrd_header(&h).unwrap().0.spacing, [1.0; 3]);
}

#[test]
fn load_path_reads_nrrd_by_name_and_by_magic() {
    let values = sample_values(DType::F32, 24);
    let data = gzip(&encode(&values, DType::F32, Endian::Big));
    let lines = [
        "type: float",
        "dimension: 3",
        "sizes: 3 4 2",
        "encoding: gzip",
        "endian: big",
    ];
    let named = scratch_path("ct.nrrd");
    let unnamed = scratch_path("ct.data");
    std::fs::write(&named, file(&lines, &data)).unwrap();
    std::fs::write(&unnamed, file(&lines, &data)).unwrap();
    for path in [named, unnamed] {
        assert_eq!(load_path(&path, None).unwrap().data, as_f32(&values));
    }
}

#[test]
fn missing_required_fields_are_named() {
    let all = [
        "type: short",
        "dimension: 3",
        "sizes: 3 4 2",
        "encoding: raw",
        "endian: little",
    ];
    for (skip, field) in [
        (0, "type"),
        (1, "dimension"),
        (2, "sizes"),
        (3, "encoding"),
        (4, "endian"),
    ] {
        let lines: Vec<&str> = all
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != skip)
            .map(|(_, l)| *l)
            .collect();
        let err = parse_nrrd_header(&header(&lines)).unwrap_err();
        assert!(
            matches!(err, VolumeError::MissingField(f) if f == field),
            "{err:?}"
        );
        assert!(
            err.to_string()
                .contains(&format!("required field '{field}'")),
            "{err}"
        );
    }
}

#[test]
fn unsupported_encodings_and_types_are_named_with_the_supported_ones() {
    let h = header(&[
        "type: uchar",
        "dimension: 3",
        "sizes: 1 1 1",
        "encoding: bzip2",
    ]);
    let err = parse_nrrd_header(&h).unwrap_err();
    assert!(
        matches!(err, VolumeError::UnsupportedEncoding { .. }),
        "{err:?}"
    );
    assert!(
        err.to_string().contains("'bzip2': supported are raw, gzip"),
        "{err}"
    );
    let h = header(&[
        "type: block",
        "dimension: 3",
        "sizes: 1 1 1",
        "encoding: raw",
    ]);
    let err = parse_nrrd_header(&h).unwrap_err();
    assert!(
        matches!(err, VolumeError::UnsupportedType { .. }),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("'block'") && msg.contains("uchar/uint8") && msg.contains("float"),
        "{msg}"
    );
}

#[test]
fn non_3d_files_are_refused() {
    let h = header(&["type: uchar", "dimension: 2", "sizes: 4 4", "encoding: raw"]);
    let err = parse_nrrd_header(&h).unwrap_err();
    assert!(matches!(err, VolumeError::NotThreeD { .. }), "{err:?}");
    assert!(err.to_string().contains("2-D"), "{err}");
    let h = header(&["type: uchar", "dimension: 3", "sizes: 4 4", "encoding: raw"]);
    let err = parse_nrrd_header(&h).unwrap_err().to_string();
    assert!(err.contains("line 4") && err.contains("3 numbers"), "{err}");
}

#[test]
fn oblique_directions_place_the_samples_and_broken_ones_are_refused() {
    let with = |dirs: &str| {
        header(&[
            "type: uchar",
            "dimension: 3",
            "sizes: 1 1 1",
            "space: RAS",
            dirs,
            "encoding: raw",
        ])
    };
    // Index axes rotated 90° about z and scaled: i goes along +y (2 mm), j along −x (1 mm).
    let (h, _) = parse_nrrd_header(&with("space directions: (0,2,0) (-1,0,0) (0,0,3)")).unwrap();
    assert_eq!(h.spacing, [2.0, 1.0, 3.0]);
    assert_eq!(h.to_scanner.apply_point([2.0, 1.0, 3.0]), [-1.0, 2.0, 3.0]);
    for (dirs, want) in [
        (
            "space directions: none (0,1,0) (0,0,1)",
            "line 6: space direction 1 must be a non-zero vector",
        ),
        (
            "space directions: (0,0,0) (0,1,0) (0,0,1)",
            "line 6: space direction 1 must be a non-zero vector",
        ),
        (
            "space directions: (1,0,0) (0,1,0)",
            "line 6: space directions must be three",
        ),
        (
            "space directions: (1,0,0) (2,0,0) (0,0,1)",
            "not an invertible finite map",
        ),
    ] {
        let err = parse_nrrd_header(&with(dirs)).unwrap_err().to_string();
        assert!(err.contains(want), "{dirs}: {err}");
    }
    let err = parse_nrrd_header(&header(&[
        "type: uchar",
        "space: posterior-left",
        "encoding: raw",
    ]))
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("line 3") && err.contains("left-posterior-superior"),
        "{err}"
    );
}

#[test]
fn bad_field_values_are_named_with_their_line() {
    let base = [
        "type: uchar",
        "dimension: 3",
        "sizes: 3 4 2",
        "encoding: raw",
    ];
    for (extra, want) in [
        (
            "spacings: 1 nan 1",
            "spacings must be three finite numbers > 0",
        ),
        ("spacings: 1 1", "spacings must be three"),
        ("endian: middle", "endian must be 'little' or 'big'"),
        ("data file: ct.raw", "detached data"),
        ("line skip: 2", "only 0"),
        ("type: float", "given twice"),
        ("no separator here", "expected 'field: value'"),
    ] {
        let mut lines = base.to_vec();
        lines.push(extra);
        let err = parse_nrrd_header(&header(&lines)).unwrap_err().to_string();
        assert!(
            err.contains("line 6") && err.contains(want),
            "{extra}: {err}"
        );
    }
    let err = parse_nrrd_header(&header(&["type: uchar", "sizes: 3 x 2"])).unwrap_err();
    assert!(
        err.to_string().contains("sizes must be whole numbers"),
        "{err}"
    );
}

#[test]
fn bad_magic_and_a_missing_blank_line_are_refused() {
    let err = parse_nrrd_header(b"NRRD0009\n").unwrap_err().to_string();
    assert!(
        err.contains("NRRD0001") && err.contains("'NRRD0009'"),
        "{err}"
    );
    let err =
        parse_nrrd_header(b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 1 1 1\nencoding: raw\n")
            .unwrap_err()
            .to_string();
    assert!(err.contains("does not end with a blank line"), "{err}");
    let err = parse_nrrd_header(b"").unwrap_err().to_string();
    assert!(err.contains("empty"), "{err}");
}

#[test]
fn wrong_data_size_says_expected_and_received() {
    let lines = [
        "type: short",
        "dimension: 3",
        "sizes: 3 4 2",
        "encoding: raw",
        "endian: big",
    ];
    let err = parse_bytes(&file(&lines, &[0; 47]), None).unwrap_err();
    assert!(
        matches!(
            err,
            VolumeError::ByteCount {
                expected: 48,
                got: 47
            }
        ),
        "{err:?}"
    );
    let lines = [
        "type: short",
        "dimension: 3",
        "sizes: 3 4 2",
        "encoding: gzip",
        "endian: big",
    ];
    let err = parse_bytes(&file(&lines, &gzip(&[0; 50])), None).unwrap_err();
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
    let values = sample_values(DType::U16, 24);
    let data = gzip(&encode(&values, DType::U16, Endian::Little));
    let lines = [
        "type: ushort",
        "dimension: 3",
        "sizes: 3 4 2",
        "encoding: gzip",
        "endian: little",
    ];
    for cut in [4, data.len() / 2, data.len() - 8] {
        let err = parse_bytes(&file(&lines, &data[..cut]), None).unwrap_err();
        assert!(matches!(err, VolumeError::Gzip(_)), "cut at {cut}: {err:?}");
        assert!(err.to_string().contains("truncated or corrupt"), "{err}");
    }
}

#[test]
fn huge_and_zero_sizes_are_refused_before_reading() {
    let h = file(
        &[
            "type: float",
            "dimension: 3",
            "sizes: 4096 4096 4096",
            "encoding: raw",
            "endian: little",
        ],
        &[0; 8],
    );
    assert!(matches!(
        parse_bytes(&h, None),
        Err(VolumeError::TooLarge { .. })
    ));
    let h = file(
        &[
            "type: uchar",
            "dimension: 3",
            "sizes: 4 0 4",
            "encoding: raw",
        ],
        &[],
    );
    assert!(matches!(
        parse_bytes(&h, None),
        Err(VolumeError::ZeroDims { .. })
    ));
    let h = file(
        &[
            "type: uchar",
            "dimension: 3",
            "sizes: 18446744073709551615 2 2",
            "encoding: raw",
        ],
        &[],
    );
    assert!(matches!(
        parse_bytes(&h, None),
        Err(VolumeError::SizeOverflow { .. })
    ));
}

#[test]
fn nan_samples_name_their_index() {
    let mut values = vec![0.0; 24];
    values[linear(DIMS, [2, 3, 1])] = f64::INFINITY;
    let lines = [
        "type: double",
        "dimension: 3",
        "sizes: 3 4 2",
        "encoding: raw",
        "endian: little",
    ];
    let err = parse_bytes(
        &file(&lines, &encode(&values, DType::F64, Endian::Little)),
        None,
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            VolumeError::NotFinite {
                index: [2, 3, 1],
                ..
            }
        ),
        "{err:?}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Header-like text made of field names, values and separators never panics the parser.
    #[test]
    fn header_parser_never_panics(
        lines in prop::collection::vec(
            (
                prop::sample::select(vec![
                    "type", "dimension", "sizes", "spacings", "space directions", "encoding",
                    "endian", "byte skip", "data file", "#", "k:", "",
                ]),
                prop::sample::select(vec![": ", ":=", ":", " "]),
                "[-0-9a-z ,().\u{e9}]{0,24}",
            ),
            0..10,
        ),
        tail in prop::collection::vec(any::<u8>(), 0..64),
    ) {
        let mut bytes = b"NRRD0004\n".to_vec();
        for (name, sep, value) in lines {
            bytes.extend(format!("{name}{sep}{value}\n").into_bytes());
        }
        bytes.extend(tail);
        let _ = parse_nrrd_header(&bytes);
        let _ = parse_bytes(&bytes, None);
    }

    /// Random damage to a valid gzip NRRD never panics.
    #[test]
    fn damaged_files_never_panic(
        edits in prop::collection::vec((0usize..300, any::<u8>()), 1..8),
        cut in 0usize..300,
    ) {
        let lines = ["type: short", "dimension: 3", "sizes: 3 4 2", "encoding: gzip", "endian: big"];
        let mut f = file(&lines, &gzip(&[7; 48]));
        for (at, b) in edits {
            let at = at % f.len();
            f[at] = b;
        }
        f.truncate(f.len() - cut.min(f.len()));
        let _ = parse_bytes(&f, None);
    }
}
