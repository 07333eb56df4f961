//! Any bytes to the NRRD reader: a volume or an error, never a panic.
#![no_main]

use latticeray::volume::ingest::read_nrrd;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = read_nrrd(data);
});
