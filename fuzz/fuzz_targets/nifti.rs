//! Any bytes to the NIfTI reader: a volume or an error, never a panic.
#![no_main]

use latticeray::volume::ingest::read_nifti;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = read_nifti(data);
});
