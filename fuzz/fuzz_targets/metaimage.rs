//! Any bytes to the MetaImage reader (an `.mha`: header, then its samples): a volume or an
//! error, never a panic.
#![no_main]

use latticeray::volume::ingest::read_metaimage;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = read_metaimage(data);
});
