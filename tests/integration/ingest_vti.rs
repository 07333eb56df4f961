//! VTK image data (.vti) written by VTK's own vtkXMLImageDataWriter in each of its
//! encodings (tests/data/vti/make_vti.py): the samples, their spacing and their placement
//! in scanner space, read from a file and as an upload.

use latticeray::volume::ingest::{load_path, read_stream, MAX_SAMPLES};
use latticeray::volume::CubicVolume;

const FIXTURES: [&str; 6] = [
    "ascii_i16.vti",
    "binary_zlib_f32.vti",
    "binary_plain_u16_h64.vti",
    "appended_raw_f64.vti",
    "appended_raw_zlib_i32_h64.vti",
    "appended_base64_i16.vti",
];

fn fixture(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/vti")
        .join(name)
}

/// What make_vti.py wrote: sample (i, j, k) = i + 10 j + 100 k + 5 on a 6×5×4 grid,
/// spacing (0.5, 0.75, 2), origin (10, −20, 5), the x axis along +y and y along −x.
fn check(v: &CubicVolume, name: &str) {
    assert_eq!(v.dims, [6, 5, 4], "{name}");
    assert_eq!(v.spacing, [0.5, 0.75, 2.0], "{name}");
    for k in 0..4 {
        for j in 0..5 {
            for i in 0..6 {
                let want = (i + 10 * j + 100 * k) as f32 + 5.0;
                assert_eq!(v.data[i + 6 * (j + 5 * k)], want, "{name} ({i}, {j}, {k})");
            }
        }
    }
    let p = v.to_scanner.apply_point([2.0 * 0.5, 3.0 * 0.75, 1.0 * 2.0]);
    let want = [10.0 - 3.0 * 0.75, -20.0 + 2.0 * 0.5, 5.0 + 2.0];
    assert!(
        (0..3).all(|a| (p[a] - want[a]).abs() < 1e-9),
        "{name}: sample (2, 3, 1) at {p:?}, expected {want:?}"
    );
}

#[test]
fn every_encoding_vtk_writes_reads_the_same_volume() {
    for name in FIXTURES {
        check(&load_path(&fixture(name), None).expect(name), name);
        let upload = std::fs::File::open(fixture(name)).expect(name);
        check(
            &read_stream(upload, None, MAX_SAMPLES, "the upload").expect(name),
            name,
        );
    }
}

#[test]
fn a_vti_past_the_decoded_size_limit_is_refused_before_decoding() {
    let upload = std::fs::File::open(fixture("binary_zlib_f32.vti")).expect("fixture");
    let e = read_stream(upload, None, 100, "the upload").unwrap_err();
    assert!(e.to_string().contains("100"), "{e}");
}
