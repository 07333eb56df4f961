//! Any bytes to the DICOM series readers: the first byte picks the path. Even: the bytes
//! as an upload (`parse_bytes`, so a zip of slices is unpacked and read). Odd: the bytes
//! cut at every `SLICE_BREAK` into the files of a series, each behind a DICOM preamble,
//! because a mutated zip member fails its checksum before any slice is parsed.
#![no_main]

use latticeray::volume::ingest::{parse_bytes, read_dicom_series, MAX_SAMPLES};
use libfuzzer_sys::fuzz_target;

const SLICE_BREAK: &[u8] = b"#SLICE#";

fn slice_files(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    let mut files = Vec::new();
    let mut rest = bytes;
    loop {
        let cut = rest
            .windows(SLICE_BREAK.len())
            .position(|w| w == SLICE_BREAK);
        let (body, next) = match cut {
            Some(at) => (&rest[..at], Some(&rest[at + SLICE_BREAK.len()..])),
            None => (rest, None),
        };
        let mut file = vec![0u8; 128];
        file.extend_from_slice(b"DICM");
        file.extend_from_slice(body);
        files.push((format!("slice{}.dcm", files.len()), file));
        match next {
            Some(n) => rest = n,
            None => return files,
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    if pick % 2 == 0 {
        let _ = parse_bytes(rest, None);
    } else {
        let _ = read_dicom_series(slice_files(rest), MAX_SAMPLES);
    }
});
