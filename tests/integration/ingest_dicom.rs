//! DICOM series: slices written here with dicom-rs (CT, signed 16-bit, rescaled to HU),
//! shuffled, zipped or in a directory; sorted by position, placed in scanner space, and
//! every broken series refused with a message that names what is wrong. RLE and JPEG
//! slices come from pydicom (tests/data/dicom/make_dicom.py), whose encoders dicom-rs
//! lacks.

use std::io::Write;

use crate::support::ingest::scratch_path;
use crate::support::server::*;
use dicom_core::value::PixelFragmentSequence;
use dicom_core::{DataElement, DicomValue, PrimitiveValue, VR};
use dicom_dictionary_std::{tags, uids};
use dicom_object::{FileMetaTableBuilder, InMemDicomObject};
use latticeray::volume::ingest::{load_path, parse_bytes, read_stream};

const ROWS: usize = 6;
const COLUMNS: usize = 5;
const SLICES: usize = 4;

/// One slice's header fields and samples.
#[derive(Clone)]
struct Slice {
    series: &'static str,
    position: [f64; 3],
    /// Row direction, then column direction.
    orientation: [f64; 6],
    pixel_spacing: [f64; 2],
    slope: f64,
    intercept: f64,
    stored: Vec<i16>,
    syntax: &'static str,
}

fn ds(values: &[f64]) -> PrimitiveValue {
    PrimitiveValue::Strs(values.iter().map(|v| format!("{v}")).collect())
}

impl Slice {
    /// Slice k of a regular axial series: stored value 10·k + column, rescaled by 2, −1000.
    fn axial(k: usize) -> Slice {
        Slice {
            series: "1.2.3.4",
            position: [-10.0, 20.0, 5.0 + 2.5 * k as f64],
            orientation: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            pixel_spacing: [0.8, 0.6],
            slope: 2.0,
            intercept: -1000.0,
            stored: (0..ROWS * COLUMNS)
                .map(|p| (10 * k + p % COLUMNS) as i16)
                .collect(),
            syntax: uids::EXPLICIT_VR_LITTLE_ENDIAN,
        }
    }

    fn file(&self, instance: usize) -> Vec<u8> {
        let el = |tag, vr, value: PrimitiveValue| DataElement::new(tag, vr, value);
        let native = [
            uids::EXPLICIT_VR_LITTLE_ENDIAN,
            uids::DEFLATED_EXPLICIT_VR_LITTLE_ENDIAN,
        ];
        let pixel_data = if native.contains(&self.syntax) {
            let bytes: Vec<u8> = self.stored.iter().flat_map(|v| v.to_le_bytes()).collect();
            DataElement::new(tags::PIXEL_DATA, VR::OW, PrimitiveValue::U8(bytes.into()))
        } else {
            // An encapsulated syntax: one fragment of bytes no codec here reads.
            let fragments =
                PixelFragmentSequence::new(vec![], vec![vec![0xFFu8, 0x4F, 0xFF, 0x51]]);
            DataElement::new(tags::PIXEL_DATA, VR::OB, DicomValue::from(fragments))
        };
        let obj = InMemDicomObject::from_element_iter([
            el(tags::SOP_CLASS_UID, VR::UI, uids::CT_IMAGE_STORAGE.into()),
            el(
                tags::SOP_INSTANCE_UID,
                VR::UI,
                format!("1.2.3.4.{instance}").into(),
            ),
            el(tags::MODALITY, VR::CS, "CT".into()),
            el(tags::SERIES_INSTANCE_UID, VR::UI, self.series.into()),
            el(tags::IMAGE_POSITION_PATIENT, VR::DS, ds(&self.position)),
            el(
                tags::IMAGE_ORIENTATION_PATIENT,
                VR::DS,
                ds(&self.orientation),
            ),
            el(tags::SAMPLES_PER_PIXEL, VR::US, PrimitiveValue::from(1u16)),
            el(
                tags::PHOTOMETRIC_INTERPRETATION,
                VR::CS,
                "MONOCHROME2".into(),
            ),
            el(tags::ROWS, VR::US, PrimitiveValue::from(ROWS as u16)),
            el(tags::COLUMNS, VR::US, PrimitiveValue::from(COLUMNS as u16)),
            el(tags::PIXEL_SPACING, VR::DS, ds(&self.pixel_spacing)),
            el(tags::BITS_ALLOCATED, VR::US, PrimitiveValue::from(16u16)),
            el(tags::BITS_STORED, VR::US, PrimitiveValue::from(16u16)),
            el(tags::HIGH_BIT, VR::US, PrimitiveValue::from(15u16)),
            el(
                tags::PIXEL_REPRESENTATION,
                VR::US,
                PrimitiveValue::from(1u16),
            ),
            el(tags::RESCALE_INTERCEPT, VR::DS, ds(&[self.intercept])),
            el(tags::RESCALE_SLOPE, VR::DS, ds(&[self.slope])),
            pixel_data,
        ]);
        let file = obj
            .with_meta(FileMetaTableBuilder::new().transfer_syntax(self.syntax))
            .expect("meta");
        let mut bytes = Vec::new();
        file.write_all(&mut bytes).expect("write the slice");
        bytes
    }
}

/// The slices as a zip, in the given order, each under its own name.
fn zip_of(slices: &[Slice], order: &[usize]) -> Vec<u8> {
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for &k in order {
        zip.start_file(format!("series/IM{k:04}"), options).unwrap();
        zip.write_all(&slices[k].file(k)).unwrap();
    }
    zip.finish().unwrap().into_inner()
}

fn series() -> Vec<Slice> {
    (0..SLICES).map(Slice::axial).collect()
}

#[test]
fn a_zip_with_traversal_names_or_a_bomb_is_read_in_memory_and_capped() {
    let deflated = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    // Members named out of the spool are read in memory like any other, never written.
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (k, slice) in series().iter().enumerate() {
        zip.start_file(format!("../../escaped/IM{k:04}"), deflated)
            .unwrap();
        zip.write_all(&slice.file(k)).unwrap();
    }
    let traversal = zip.finish().unwrap().into_inner();
    let v = parse_bytes(&traversal, None).expect("the series");
    assert_eq!(v.dims, [COLUMNS, ROWS, SLICES]);
    assert!(!std::path::Path::new("../../escaped").exists());
    // 96 MiB of zeros deflate to about 96 KiB; a series of 1,000 samples may hold 64 MiB
    // of headers and 8 bytes a sample.
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    zip.start_file("bomb.dcm", deflated).unwrap();
    let zeros = vec![0u8; 1 << 20];
    for _ in 0..96 {
        zip.write_all(&zeros).unwrap();
    }
    let bomb = zip.finish().unwrap().into_inner();
    assert!(bomb.len() < 1 << 18, "{}", bomb.len());
    let e = read_stream(std::io::Cursor::new(bomb), None, 1000, "the upload").unwrap_err();
    assert!(e.to_string().contains("holds more than"), "{e}");
}

#[test]
fn a_shuffled_zip_is_sorted_by_position_and_rescaled_to_hu() {
    let v = parse_bytes(&zip_of(&series(), &[2, 0, 3, 1]), None).expect("a series");
    assert_eq!(v.dims, [COLUMNS, ROWS, SLICES]);
    assert_eq!(v.spacing, [0.6, 0.8, 2.5]);
    for k in 0..SLICES {
        for p in 0..ROWS * COLUMNS {
            let want = 2.0 * (10 * k + p % COLUMNS) as f32 - 1000.0;
            assert_eq!(v.data[k * ROWS * COLUMNS + p], want, "slice {k} sample {p}");
        }
    }
    // LPS → RAS: sample (1, 0, 1) at world (0.6, 0, 2.5) is LPS (−9.4, 20, 7.5).
    let ras = v.to_scanner.apply_point([0.6, 0.0, 2.5]);
    let want = [9.4, -20.0, 7.5];
    assert!((0..3).all(|a| (ras[a] - want[a]).abs() < 1e-9), "{ras:?}");
}

#[test]
fn deflated_slices_read_like_plain_ones() {
    let mut deflated = series();
    for s in deflated.iter_mut().step_by(2) {
        s.syntax = uids::DEFLATED_EXPLICIT_VR_LITTLE_ENDIAN;
    }
    let plain = parse_bytes(&zip_of(&series(), &[0, 1, 2, 3]), None).unwrap();
    assert_eq!(
        parse_bytes(&zip_of(&deflated, &[0, 1, 2, 3]), None).unwrap(),
        plain
    );
}

/// The largest difference between a series pydicom wrote (tests/data/dicom/make_dicom.py:
/// 16×12×6, stored 40 + 3i + 5j + 20k, slope 2, intercept −1024) and its values in HU.
fn pydicom_series_error(name: &str) -> f32 {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/dicom")
        .join(name);
    let v = load_path(&path, None).expect(name);
    assert_eq!(v.dims, [16, 12, 6], "{name}");
    assert_eq!(v.spacing, [0.5, 0.75, 2.5], "{name}");
    let mut worst = 0.0f32;
    for k in 0..6 {
        for j in 0..12 {
            for i in 0..16 {
                let want = 2.0 * (40 + 3 * i + 5 * j + 20 * k) as f32 - 1024.0;
                worst = worst.max((v.data[i + 16 * (j + 12 * k)] - want).abs());
            }
        }
    }
    worst
}

#[test]
fn rle_and_jpeg_slices_written_by_pydicom_decode() {
    assert_eq!(pydicom_series_error("rle_lossless.zip"), 0.0);
    // JPEG Baseline is lossy: at quality 95 the ramp comes back within one stored level
    // (2 HU); the bound allows three.
    let jpeg = pydicom_series_error("jpeg_baseline.zip");
    println!("JPEG Baseline series: worst sample {jpeg} HU off");
    assert!(jpeg <= 6.0, "JPEG series off by {jpeg} HU");
}

#[test]
fn a_directory_of_slices_reads_like_its_zip_and_other_files_are_skipped() {
    let dir = scratch_path("dicom_dir");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    for (k, s) in series().iter().enumerate() {
        let at = if k % 2 == 0 {
            dir.join(format!("s{k}.dcm"))
        } else {
            dir.join(format!("sub/s{k}"))
        };
        std::fs::write(at, s.file(k)).unwrap();
    }
    std::fs::write(dir.join("README.txt"), b"not a slice").unwrap();
    let from_dir = load_path(&dir, None).expect("the directory");
    let zip = scratch_path("dicom.zip");
    std::fs::write(&zip, zip_of(&series(), &[0, 1, 2, 3])).unwrap();
    assert_eq!(from_dir, load_path(&zip, None).expect("the zip"));
}

#[test]
fn oblique_series_keep_their_orientation_and_tilt() {
    // Rows along (cos 30°, sin 30°, 0), columns along z: a sagittal-oblique stack whose
    // slices step along the normal.
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let normal = [s, -c, 0.0]; // row × column
    let slices: Vec<Slice> = (0..SLICES)
        .map(|k| Slice {
            orientation: [c, s, 0.0, 0.0, 0.0, 1.0],
            position: [
                1.0 + 3.0 * k as f64 * normal[0],
                2.0 + 3.0 * k as f64 * normal[1],
                3.0,
            ],
            ..Slice::axial(k)
        })
        .collect();
    let v = parse_bytes(&zip_of(&slices, &[3, 1, 0, 2]), None).unwrap();
    assert!((v.spacing[2] - 3.0).abs() < 1e-9, "{:?}", v.spacing);
    let step = v.to_scanner.apply_vector([0.0, 0.0, 1.0]);
    let want = [-normal[0], -normal[1], 0.0];
    assert!((0..3).all(|a| (step[a] - want[a]).abs() < 1e-9), "{step:?}");
    assert!((v.to_scanner.determinant().abs() - 1.0).abs() < 1e-9);
}

#[test]
fn broken_series_are_refused_with_what_is_wrong() {
    let base = series();
    let mut mixed = base.clone();
    mixed[2].series = "9.9.9";
    let mut resized = base.clone();
    resized[1].pixel_spacing = [0.9, 0.6];
    let mut twice = base.clone();
    twice[3].position = base[2].position;
    let mut jpeg2000 = base.clone();
    jpeg2000[1].syntax = uids::JPEG2000;
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("mixed", zip_of(&mixed, &[0, 1, 2, 3]), "not one series"),
        (
            "pixel spacing",
            zip_of(&resized, &[0, 1, 2, 3]),
            "not one series",
        ),
        (
            "a slice missing",
            zip_of(&base, &[0, 1, 3]),
            "uneven slice spacing",
        ),
        (
            "a slice twice",
            zip_of(&twice, &[0, 1, 2, 3]),
            "same position",
        ),
        ("one slice", zip_of(&base, &[2]), "at least 2 slices"),
        (
            "JPEG 2000",
            zip_of(&jpeg2000, &[0, 1, 2, 3]),
            "1.2.840.10008.1.2.4.91",
        ),
        (
            "not a zip",
            b"PK\x03\x04 broken".to_vec(),
            "the zip cannot be read",
        ),
    ];
    for (what, bytes, want) in cases {
        let err = parse_bytes(&bytes, None).expect_err(what).to_string();
        println!("{what}: {err}");
        assert!(
            err.starts_with("DICOM: ") && err.contains(want),
            "{what}: {err}"
        );
    }
}

#[test]
fn the_service_takes_a_zipped_series_and_refuses_a_broken_one_with_400() {
    let server = TestServer::start("dicom", |_| {});
    let addr = server.addr;
    let r = request(
        addr,
        "POST",
        "/v1/volumes",
        &[],
        &zip_of(&series(), &[1, 3, 0, 2]),
    );
    assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
    let v = r.json();
    assert_eq!(v["dims"], serde_json::json!([COLUMNS, ROWS, SLICES]));
    assert_eq!(v["to_scanner"][0][0], serde_json::json!(-1.0));
    let r = request(
        addr,
        "POST",
        "/v1/volumes",
        &[],
        &zip_of(&series(), &[0, 1, 3]),
    );
    assert_eq!(r.status, 400);
    assert!(
        r.message().contains("uneven slice spacing"),
        "{}",
        r.message()
    );
}
