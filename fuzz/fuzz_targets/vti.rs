//! Bytes behind a VTK XML declaration to the format sniffer, so that the .vti reader (its
//! tag scanner, base64 and zlib framing) gets them: a volume or an error, never a panic.
#![no_main]

use latticeray::volume::ingest::parse_bytes;
use libfuzzer_sys::fuzz_target;

const PREFIX: &[u8] = b"<?xml version=\"1.0\"?>\n<VTKFile ";

fuzz_target!(|data: &[u8]| {
    let mut bytes = PREFIX.to_vec();
    bytes.extend_from_slice(data);
    let _ = parse_bytes(&bytes, None);
});
