//! MetaImage (.mha, .mhd + raw): round trips of every element type, byte order and
//! compression, the spacing fields, detached data on the command line and its refusal in
//! an upload, and every bad header.

use std::io::Write;

use crate::support::ingest::*;
use flate2::write::ZlibEncoder;
use flate2::Compression;
use latticeray::volume::ingest::{load_path, parse_bytes, read_stream, DType, Endian, MAX_SAMPLES};
use latticeray::volume::CubicVolume;

/// The file as the service reads an upload: one stream, no file beside it.
fn upload(path: &std::path::Path) -> Result<CubicVolume, VolumeError> {
    read_stream(
        std::fs::File::open(path).expect("open"),
        None,
        MAX_SAMPLES,
        "the upload",
    )
}
use latticeray::volume::VolumeError;

const DIMS: [usize; 3] = [3, 4, 2];

fn type_name(dtype: DType) -> &'static str {
    match dtype {
        DType::U8 => "MET_UCHAR",
        DType::I8 => "MET_CHAR",
        DType::U16 => "MET_USHORT",
        DType::I16 => "MET_SHORT",
        DType::U32 => "MET_UINT",
        DType::I32 => "MET_INT",
        DType::F32 => "MET_FLOAT",
        DType::F64 => "MET_DOUBLE",
    }
}

fn zlib(bytes: &[u8]) -> Vec<u8> {
    let mut enc = ZlibEncoder::new(Vec::new(), Compression::default());
    enc.write_all(bytes).unwrap();
    enc.finish().unwrap()
}

/// A header of the given lines (ElementDataFile last), then `data`.
fn file(lines: &[&str], data: &[u8]) -> Vec<u8> {
    let mut f: Vec<u8> = lines
        .iter()
        .flat_map(|l| format!("{l}\n").into_bytes())
        .collect();
    f.extend(data);
    f
}

/// The usual header of a 3×4×2 volume of `dtype`, with `extra` lines before the data line.
fn lines<'a>(dtype: DType, extra: &[&'a str], data_file: &'a str) -> Vec<String> {
    let mut l = vec![
        "ObjectType = Image".to_string(),
        "NDims = 3".into(),
        "DimSize = 3 4 2".into(),
        format!("ElementType = {}", type_name(dtype)),
    ];
    l.extend(extra.iter().map(|s| s.to_string()));
    l.push(format!("ElementDataFile = {data_file}"));
    l
}

fn mha(dtype: DType, extra: &[&str], data: &[u8]) -> Vec<u8> {
    let l = lines(dtype, extra, "LOCAL");
    let refs: Vec<&str> = l.iter().map(|s| s.as_str()).collect();
    file(&refs, data)
}

#[test]
fn every_element_type_byte_order_and_compression_round_trips() {
    for dtype in ALL_DTYPES {
        for endian in BOTH_ENDIANS {
            let values = sample_values(dtype, 24);
            let data = encode(&values, dtype, endian);
            let msb = if endian == Endian::Big {
                "True"
            } else {
                "False"
            };
            let order = format!("BinaryDataByteOrderMSB = {msb}");
            for (compressed, body) in [("False", data.clone()), ("True", zlib(&data))] {
                let c = format!("CompressedData = {compressed}");
                let extra = ["BinaryData = True", &order, &c, "ElementSpacing = 0.5 1 2"];
                let vol = parse_bytes(&mha(dtype, &extra, &body), None)
                    .unwrap_or_else(|e| panic!("{dtype:?} {endian:?} {compressed}: {e}"));
                assert_eq!(vol.dims, DIMS);
                assert_eq!(vol.spacing, [0.5, 1.0, 2.0]);
                assert_eq!(
                    vol.data,
                    as_f32(&values),
                    "{dtype:?} {endian:?} {compressed}"
                );
            }
        }
    }
}

#[test]
fn spacing_comes_from_element_spacing_else_element_size_else_one() {
    let data = vec![7u8; 24];
    let cases: [(&[&str], [f64; 3]); 3] = [
        (
            &["ElementSize = 2 2 3", "ElementSpacing = 1 1 1.5"],
            [1.0, 1.0, 1.5],
        ),
        (&["ElementSize = 2 2 3"], [2.0, 2.0, 3.0]),
        (&[], [1.0, 1.0, 1.0]),
    ];
    for (extra, spacing) in cases {
        let vol = parse_bytes(&mha(DType::U8, extra, &data), None).unwrap();
        assert_eq!(vol.spacing, spacing, "{extra:?}");
    }
    // An orientation and an origin are checked and accepted.
    let extra = [
        "TransformMatrix = 1 0 0 0 -1 0 0 0 1",
        "Offset = -10.5 3 0",
        "AnatomicalOrientation = RAI",
    ];
    assert!(parse_bytes(&mha(DType::U8, &extra, &data), None).is_ok());
}

#[test]
fn mha_and_mhd_files_load_by_name_and_upload_only_mha() {
    let values = sample_values(DType::I16, 24);
    let data = encode(&values, DType::I16, Endian::Little);
    let path = scratch_path("volume.mha");
    std::fs::write(&path, mha(DType::I16, &[], &data)).unwrap();
    assert_eq!(load_path(&path, None).unwrap().data, as_f32(&values));
    assert_eq!(upload(&path).unwrap().data, as_f32(&values));
    // By its first key when the name says nothing.
    let unnamed = scratch_path("volume-mha.bin");
    std::fs::write(&unnamed, mha(DType::I16, &[], &data)).unwrap();
    assert_eq!(upload(&unnamed).unwrap().data, as_f32(&values));

    // A header beside its raw data, named relative to the header.
    let raw = scratch_path("volume.raw");
    std::fs::write(&raw, &data).unwrap();
    let header = scratch_path("volume.mhd");
    let l = lines(DType::I16, &["ElementSpacing = 1 1 2"], "volume.raw");
    let refs: Vec<&str> = l.iter().map(|s| s.as_str()).collect();
    std::fs::write(&header, file(&refs, b"")).unwrap();
    let vol = load_path(&header, None).unwrap();
    assert_eq!(vol.data, as_f32(&values));
    assert_eq!(vol.spacing, [1.0, 1.0, 2.0]);
    // An upload is one file: it never reads another file of the server.
    match upload(&header) {
        Err(VolumeError::MetaImageDetached(name)) => assert_eq!(name, "volume.raw"),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        parse_bytes(&file(&refs, b""), None),
        Err(VolumeError::MetaImageDetached(_))
    ));
    // A missing data file names it.
    let lost = scratch_path("lost.mhd");
    let l = lines(DType::I16, &[], "nowhere.raw");
    let refs: Vec<&str> = l.iter().map(|s| s.as_str()).collect();
    std::fs::write(&lost, file(&refs, b"")).unwrap();
    let e = load_path(&lost, None).unwrap_err();
    assert!(e.to_string().contains("nowhere.raw"), "{e}");
}

fn header_error(lines: &[&str], data: &[u8]) -> String {
    match parse_bytes(&file(lines, data), None) {
        Err(e) => e.to_string(),
        Ok(v) => panic!("{lines:?} was accepted: {:?}", v.dims),
    }
}

#[test]
fn bad_headers_and_data_say_what_is_wrong() {
    let ok = |l: &str| {
        let mut v = vec!["NDims = 3", "DimSize = 3 4 2", "ElementType = MET_UCHAR"];
        v.push(l);
        v.push("ElementDataFile = LOCAL");
        v.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    let data = vec![1u8; 24];
    let with = |l: &str| {
        let v = ok(l);
        let refs: Vec<&str> = v.iter().map(|s| s.as_str()).collect();
        header_error(&refs, &data)
    };
    let cases = [
        ("NDims = 2", "only 3-D"),
        ("ElementSpacing = 1 1", "3 finite numbers"),
        ("ElementSpacing = 1 0 1", "spacing"),
        ("ElementSpacing = 1 nan 1", "finite numbers"),
        ("TransformMatrix = 1 0 0 0 1 0 0 0", "9 finite numbers"),
        ("Offset = 0 0 inf", "3 finite numbers"),
        ("BinaryData = False", "ASCII"),
        ("BinaryDataByteOrderMSB = maybe", "True or False"),
        ("ElementNumberOfChannels = 3", "scalar"),
        ("HeaderSize = 16", "HeaderSize"),
        ("no equals sign", "Key = Value"),
    ];
    for (line, says) in cases {
        let e = with(line);
        assert!(e.contains(says), "{line}: {e}");
    }
    let e = header_error(
        &[
            "NDims = 3",
            "DimSize = 3 4 2",
            "ElementType = MET_LONG",
            "ElementDataFile = LOCAL",
        ],
        &data,
    );
    assert!(e.contains("MET_LONG") && e.contains("MET_FLOAT"), "{e}");
    let e = header_error(
        &[
            "NDims = 3",
            "DimSize = 3 4",
            "ElementType = MET_UCHAR",
            "ElementDataFile = LOCAL",
        ],
        &data,
    );
    assert!(e.contains("expected 3"), "{e}");
    let e = header_error(
        &[
            "NDims = 3",
            "ElementType = MET_UCHAR",
            "ElementDataFile = LOCAL",
        ],
        &data,
    );
    assert!(e.contains("DimSize"), "{e}");
    let e = header_error(
        &["NDims = 3", "DimSize = 3 4 2", "ElementType = MET_UCHAR"],
        b"",
    );
    assert!(e.contains("ElementDataFile"), "{e}");
    let e = header_error(
        &[
            "NDims = 3",
            "DimSize = 3 4 2",
            "ElementType = MET_UCHAR",
            "ElementDataFile = LIST",
        ],
        &data,
    );
    assert!(e.contains("several files"), "{e}");
    // Data that does not match the header, plain or compressed.
    let short = ok("CompressedData = False");
    let refs: Vec<&str> = short.iter().map(|s| s.as_str()).collect();
    assert!(matches!(
        parse_bytes(&file(&refs, &data[..20]), None),
        Err(VolumeError::ByteCount {
            expected: 24,
            got: 20
        })
    ));
    assert!(matches!(
        parse_bytes(&file(&refs, &[data.clone(), vec![0; 3]].concat()), None),
        Err(VolumeError::ByteCount {
            expected: 24,
            got: 27
        })
    ));
    let packed = ok("CompressedData = True");
    let refs: Vec<&str> = packed.iter().map(|s| s.as_str()).collect();
    let mut corrupt = zlib(&data);
    let n = corrupt.len();
    corrupt[n / 2] ^= 0xff;
    corrupt.truncate(n - 3);
    assert!(matches!(
        parse_bytes(&file(&refs, &corrupt), None),
        Err(VolumeError::Gzip(_) | VolumeError::ByteCount { .. })
    ));
    // A header claiming a huge volume fails on its size, before anything is allocated.
    let huge = [
        "NDims = 3",
        "DimSize = 4096 4096 4096",
        "ElementType = MET_FLOAT",
        "ElementDataFile = LOCAL",
    ];
    assert!(matches!(
        parse_bytes(&file(&huge, &data), None),
        Err(VolumeError::TooLarge { .. })
    ));
}
