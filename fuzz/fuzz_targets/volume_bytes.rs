//! Any bytes to the format sniffer and its parsers (NIfTI, gzip, NRRD, raw), with and
//! without a raw description: a volume or an error, never a panic.
#![no_main]

use latticeray::volume::ingest::{parse_bytes, DType, Endian, RawSpec};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = parse_bytes(data, None);
    // The first byte picks a raw description, so raw parsing is fuzzed too.
    if let Some((&pick, rest)) = data.split_first() {
        let dtypes = [DType::U8, DType::U16, DType::I16, DType::F32];
        let spec = RawSpec {
            dims: [1 + (pick as usize & 7), 2, 1 + (pick as usize >> 5)],
            dtype: dtypes[(pick as usize >> 3) & 3],
            endian: if pick & 0x10 == 0 { Endian::Little } else { Endian::Big },
            spacing: [1.0; 3],
        };
        let _ = parse_bytes(rest, Some(&spec));
    }
});
