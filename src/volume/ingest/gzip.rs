//! Gzip and zlib decompression whose failures can be told apart from a clean end of data:
//! a truncated or corrupt stream must not read as "the file is too short".

use std::fmt;
use std::io::{self, Read};

use flate2::read::{MultiGzDecoder, ZlibDecoder};

/// The two magic bytes every gzip member starts with.
pub(crate) const MAGIC: [u8; 2] = [0x1f, 0x8b];

/// An error raised by the decompressor (as opposed to the reader under it ending).
#[derive(Debug)]
struct GzipFault(String);

impl fmt::Display for GzipFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for GzipFault {}

/// Decompresses gzip data (one or more members), tagging every decoder error.
pub(crate) struct Gunzip<R: Read>(MultiGzDecoder<R>);

impl<R: Read> Gunzip<R> {
    pub fn new(reader: R) -> Self {
        Gunzip(MultiGzDecoder::new(reader))
    }
}

impl<R: Read> Read for Gunzip<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.0.read(buf).map_err(tagged)
    }
}

/// Decompresses a zlib stream (MetaImage's `CompressedData`), tagging every decoder error.
pub(crate) struct Inflate<R: Read>(ZlibDecoder<R>);

impl<R: Read> Inflate<R> {
    pub fn new(reader: R) -> Self {
        Inflate(ZlibDecoder::new(reader))
    }
}

impl<R: Read> Read for Inflate<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.0.read(buf).map_err(tagged)
    }
}

fn tagged(e: io::Error) -> io::Error {
    if e.kind() == io::ErrorKind::Interrupted {
        e
    } else {
        io::Error::new(e.kind(), GzipFault(e.to_string()))
    }
}

/// Whether an I/O error came from the gzip decoder.
pub(crate) fn is_gzip_fault(e: &io::Error) -> bool {
    e.get_ref().is_some_and(|inner| inner.is::<GzipFault>())
}
