//! Limits a hostile client meets: decompression bombs stop at the decoded-size limit
//! before the samples are allocated.

use std::io::Write;
use std::time::Instant;

use flate2::write::GzEncoder;
use flate2::Compression;

use crate::support::nifti::Nii;
use crate::support::server::*;
use latticeray::volume::ingest::{DType, Endian};

/// A .nii.gz whose header says `dims` of u8 and whose data is `zeros` zero bytes: a few
/// hundred kilobytes that decompress to hundreds of megabytes.
fn gzip_bomb(dims: [usize; 3], zeros: usize) -> Vec<u8> {
    let mut gz = GzEncoder::new(Vec::new(), Compression::fast());
    gz.write_all(&Nii::new(dims, DType::U8, Endian::Little).file(&[]))
        .expect("header");
    let chunk = vec![0u8; 1 << 20];
    let mut left = zeros;
    while left > 0 {
        let n = left.min(chunk.len());
        gz.write_all(&chunk[..n]).expect("zeros");
        left -= n;
    }
    gz.finish().expect("gzip")
}

#[test]
fn server_gzip_bombs_stop_at_the_decoded_size_limit() {
    const LIMIT: u64 = 1 << 20;
    let limit = LIMIT.to_string();
    let server = ServeProcess::start(
        "bomb",
        None,
        &["--max-volume-samples", &limit, "--concurrent-decodes", "2"],
    );
    let addr = server.addr;
    let before = server.peak_rss_kib();
    // 600³ zeros, as its header says: refused from the header, 413 naming the size.
    let bomb = gzip_bomb([600, 600, 600], 600 * 600 * 600);
    println!("bomb: {} bytes compressed", bomb.len());
    let t = Instant::now();
    let answers: Vec<Response> = std::thread::scope(|s| {
        let sent: Vec<_> = (0..4)
            .map(|_| s.spawn(|| request(addr, "POST", "/v1/volumes", &[], &bomb)))
            .collect();
        sent.into_iter()
            .map(|h| h.join().expect("client"))
            .collect()
    });
    for r in &answers {
        assert_eq!(r.status, 413, "{}", String::from_utf8_lossy(&r.body));
        assert_eq!(r.error_code(), "decoded_too_large");
        assert!(r.message().contains("216000000 samples"), "{}", r.message());
    }
    println!("four 600³ bombs refused in {} ms", t.elapsed().as_millis());
    // A header within the limit (64³) over 216 MB of zeros: the data is read as it
    // streams and refused for its length, never held.
    let liar = gzip_bomb([64, 64, 64], 600 * 600 * 600);
    let r = request(addr, "POST", "/v1/volumes", &[], &liar);
    assert_eq!(r.status, 400, "{}", String::from_utf8_lossy(&r.body));
    assert!(r.message().contains("262144"), "{}", r.message());
    let peak = server.peak_rss_kib();
    println!("peak RSS: {before} KiB at start, {peak} KiB after the bombs");
    // The limit's f32 samples (4 MiB) twice over, plus a small constant.
    let bound = before + 2 * (LIMIT * 4 / 1024) + 64 * 1024;
    assert!(peak < bound, "peak RSS {peak} KiB, bound {bound} KiB");
}

/// The most uploads decoded at once since the server started, from /metrics.
fn decodes_peak(addr: std::net::SocketAddr) -> u64 {
    let text = String::from_utf8(get(addr, "/metrics").body).expect("utf-8");
    text.lines()
        .find_map(|l| l.strip_prefix("latticeray_decodes_peak "))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("no latticeray_decodes_peak in {text}"))
}

#[test]
fn server_concurrent_decodes_are_capped() {
    // Two valid .nii.gz of 13·10⁶ zero samples each (different, so neither is a replay of
    // the other): small bodies that take a while to decode and store.
    let uploads: Vec<Vec<u8>> = [200, 201]
        .map(|nz| gzip_bomb([256, 256, nz], 256 * 256 * nz))
        .into();
    // At a cap of 2 the gauge sees both at once, so at 1 it would see it too.
    for cap in [1, 2] {
        let server =
            TestServer::start(&format!("decode-cap-{cap}"), |c| c.concurrent_decodes = cap);
        let addr = server.addr;
        let t = Instant::now();
        std::thread::scope(|s| {
            let sent: Vec<_> = uploads
                .iter()
                .map(|body| s.spawn(move || request(addr, "POST", "/v1/volumes", &[], body)))
                .collect();
            for r in sent {
                let r = r.join().expect("upload");
                assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
            }
        });
        let peak = decodes_peak(addr);
        println!(
            "--concurrent-decodes {cap}: two uploads in {} ms, at most {peak} decoding at once",
            t.elapsed().as_millis()
        );
        assert_eq!(peak, cap as u64);
    }
}
