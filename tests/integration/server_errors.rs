//! Errors as a hostile or careless client meets them: always JSON, never a server path,
//! ids cut short, raw uploads taken as raw whatever their first bytes.

use crate::support::nifti::Nii;
use crate::support::server::*;
use latticeray::volume::ingest::{DType, Endian};

/// A message must not show where the server keeps its files.
fn assert_no_path(r: &Response, dir: &std::path::Path) {
    let message = r.message();
    let dir = dir.display().to_string();
    assert!(!message.contains(&dir), "{message}");
    assert!(!message.contains("/spool/"), "{message}");
    assert!(!message.contains(".upload"), "{message}");
}

#[test]
fn server_errors_show_no_path_and_cut_long_ids() {
    let server = TestServer::start("errors", |_| {});
    let addr = server.addr;
    let unknown = request(addr, "POST", "/v1/volumes", &[], &[9u8; 4096]);
    assert_eq!(
        unknown.status,
        400,
        "{}",
        String::from_utf8_lossy(&unknown.body)
    );
    assert_eq!(unknown.error_code(), "invalid_volume");
    assert!(
        unknown.message().contains("the upload"),
        "{}",
        unknown.message()
    );
    assert_no_path(&unknown, &server.dir);

    let long = format!("job_{}", "a".repeat(10_000));
    let r = get(addr, &format!("/v1/jobs/{long}"));
    assert_eq!(r.status, 404);
    assert!(r.message().len() < 400, "{} characters", r.message().len());
    assert!(r.message().contains("10004 characters"), "{}", r.message());
    let r = get(addr, &format!("/nowhere/{long}"));
    assert_eq!(r.status, 404);
    assert!(r.message().len() < 400, "{} characters", r.message().len());
    for id in [format!("vol_{}", "Z".repeat(5000)), "x".repeat(5000)] {
        let scene = serde_json::json!({"volume": id,
            "camera": {"eye": [1, 2, 3], "target": [0, 0, 0]}, "image": {"width": 8, "height": 8}});
        let r = post_json(addr, "/v1/jobs", &scene);
        assert_eq!(r.status, 400);
        assert!(r.message().len() < 400, "{} characters", r.message().len());
        assert!(
            r.message().contains("5004 characters") || r.message().contains("5000 characters"),
            "{}",
            r.message()
        );
    }

    // A NIfTI header with dim[0] = 9 is refused for dim[0], not for a misread sizeof_hdr.
    let mut nii = Nii::new([4, 3, 2], DType::U8, Endian::Little);
    nii.dim[0] = 9;
    let r = request(addr, "POST", "/v1/volumes", &[], &nii.file(&[0; 24]));
    assert_eq!(r.status, 400);
    assert!(r.message().contains("dim[0]"), "{}", r.message());
    assert!(r.message().contains("is 9"), "{}", r.message());
    assert!(!r.message().contains("sizeof_hdr"), "{}", r.message());
}

#[test]
fn server_raw_uploads_are_not_sniffed() {
    let server = TestServer::start("raw-sniff", |_| {});
    let addr = server.addr;
    // 348 + 4 bytes of u8 samples that start like NRRD, then that look like NIfTI-1.
    let mut nrrd_like = b"NRRD0004\n".to_vec();
    nrrd_like.resize(352, 7);
    let mut nifti_like = vec![5u8; 352];
    nifti_like[344..348].copy_from_slice(b"n+1\0");
    let gzip_like = [&[0x1f, 0x8b][..], &[3u8; 350]].concat();
    for (what, bytes) in [
        ("NRRD", nrrd_like),
        ("NIfTI", nifti_like),
        ("gzip", gzip_like),
    ] {
        let r = request(
            addr,
            "POST",
            "/v1/volumes?dims=8,11,4&dtype=u8",
            &[],
            &bytes,
        );
        assert_eq!(
            r.status,
            201,
            "{what}-like raw bytes: {}",
            String::from_utf8_lossy(&r.body)
        );
        assert_eq!(r.json()["dims"], serde_json::json!([8, 11, 4]));
    }
}
