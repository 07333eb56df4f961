//! A check of a DICOM file's declared value lengths before dicom-object reads it: that
//! reader reserves and zero-fills each value's declared length before reading it, so a
//! file of a few hundred bytes that declares a 4 GB value would take 4 GB. Every element,
//! item and sequence, at any depth, must fit in the bytes left after its header.

use std::cell::Cell;
use std::io::{Cursor, Read, Seek, SeekFrom};
use std::rc::Rc;

use dicom_encoding::TransferSyntaxIndex;
use dicom_object::FileMetaTable;
use dicom_parser::dataset::lazy_read::LazyDataSetReader;
use dicom_parser::dataset::LazyDataToken;
use dicom_transfer_syntax_registry::TransferSyntaxRegistry;

use crate::volume::VolumeError;

const DEFLATED: &str = "1.2.840.10008.1.2.1.99";
const EXPLICIT_VR_LE: &str = "1.2.840.10008.1.2.1";

/// A reader over bytes that shares how far it has come.
struct Counted<'a> {
    bytes: Cursor<&'a [u8]>,
    taken: Rc<Cell<u64>>,
}

impl Read for Counted<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.bytes.read(buf)?;
        self.taken.set(self.bytes.position());
        Ok(n)
    }
}

impl Seek for Counted<'_> {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        let at = self.bytes.seek(to)?;
        self.taken.set(at);
        Ok(at)
    }
}

fn too_long(name: &str, what: &str, len: u32, left: u64) -> VolumeError {
    VolumeError::Dicom(format!(
        "{name}: {what} declares {len} bytes, but only {left} bytes follow it"
    ))
}

/// Value representations with a two-byte length; every other (unknown ones included, read
/// as UN) has two reserved bytes and a four-byte length.
const SHORT_VRS: [&[u8; 2]; 21] = [
    b"AE", b"AS", b"AT", b"CS", b"DA", b"DS", b"DT", b"FL", b"FD", b"IS", b"LO", b"LT", b"PN",
    b"SH", b"SL", b"SS", b"ST", b"TM", b"UI", b"UL", b"US",
];

/// The file meta group (explicit VR little endian, group 0002, right after "DICM"), whose
/// reader also reserves each declared length: every long value must fit in the file.
fn check_meta_lengths(name: &str, file: &[u8]) -> Result<(), VolumeError> {
    let mut at = 4;
    while let Some(head) = file.get(at..at + 8) {
        if head[..2] != [2, 0] {
            return Ok(());
        }
        let tag = format!(
            "({:02X}{:02X},{:02X}{:02X})",
            head[1], head[0], head[3], head[2]
        );
        let vr = [head[4], head[5]];
        if SHORT_VRS.contains(&&vr) {
            at += 8 + usize::from(u16::from_le_bytes([head[6], head[7]]));
            continue;
        }
        let Some(len) = file.get(at + 8..at + 12) else {
            return Ok(());
        };
        let len = u32::from_le_bytes([len[0], len[1], len[2], len[3]]);
        let left = file.len().saturating_sub(at + 12) as u64;
        if u64::from(len) > left {
            return Err(too_long(name, &format!("meta element {tag}"), len, left));
        }
        at += 12 + len as usize;
    }
    Ok(())
}

/// Refuses `file` (from "DICM" on) when a value declares more bytes than follow it. A
/// file the check cannot walk is left to the reader, which reports what is wrong.
pub(crate) fn check_declared_lengths(
    name: &str,
    file: &[u8],
    max_bytes: u64,
) -> Result<(), VolumeError> {
    check_meta_lengths(name, file)?;
    let mut rest = file;
    let Ok(meta) = FileMetaTable::from_reader(&mut rest) else {
        return Ok(());
    };
    let uid = meta.transfer_syntax().trim_end_matches(['\0', ' ']);
    let inflated;
    let (data, uid) = if uid == DEFLATED {
        let mut out = Vec::new();
        // Past the series limit the reader refuses the file anyway.
        let _ = flate2::read::DeflateDecoder::new(rest)
            .take(max_bytes)
            .read_to_end(&mut out);
        inflated = out;
        (inflated.as_slice(), EXPLICIT_VR_LE)
    } else {
        (rest, uid)
    };
    let Some(ts) = TransferSyntaxRegistry.get(uid) else {
        return Ok(());
    };
    let taken = Rc::new(Cell::new(0u64));
    let source = Counted {
        bytes: Cursor::new(data),
        taken: taken.clone(),
    };
    let Ok(mut reader) = LazyDataSetReader::new_with_ts(source, ts) else {
        return Ok(());
    };
    let total = data.len() as u64;
    let left = |taken: &Rc<Cell<u64>>| total.saturating_sub(taken.get());
    let fits = |what: &str, len: u32| {
        let room = left(&taken);
        if len != u32::MAX && u64::from(len) > room {
            Err(too_long(name, what, len, room))
        } else {
            Ok(())
        }
    };
    while let Some(token) = reader.advance() {
        let Ok(token) = token else {
            return Ok(());
        };
        match token {
            LazyDataToken::ElementHeader(h) => fits(&format!("element {}", h.tag), h.len.0)?,
            LazyDataToken::SequenceStart { tag, len } => fits(&format!("sequence {tag}"), len.0)?,
            LazyDataToken::ItemStart { len } => fits("an item", len.0)?,
            LazyDataToken::LazyValue { header, decoder } => {
                fits(&format!("element {}", header.tag), header.len.0)?;
                let value = LazyDataToken::LazyValue { header, decoder };
                if value.skip().is_err() {
                    return Ok(());
                }
            }
            LazyDataToken::LazyItemValue { len, decoder } => {
                fits("a pixel data fragment", len)?;
                if (LazyDataToken::LazyItemValue { len, decoder })
                    .skip()
                    .is_err()
                {
                    return Ok(());
                }
            }
            _ => {}
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::volume::ingest::{read_dicom_series, MAX_SAMPLES};

    /// A fuzz input of the dicom_series target's odd mode: its slice, behind a preamble.
    fn refusal(input: &[u8]) -> String {
        let mut file = vec![0u8; 128];
        file.extend_from_slice(b"DICM");
        file.extend_from_slice(&input[1..]);
        read_dicom_series(vec![("IM0001".into(), file)], MAX_SAMPLES)
            .expect_err("refused")
            .to_string()
    }

    #[test]
    fn a_value_longer_than_the_file_is_refused_before_it_is_read() {
        // Found by the dicom_series fuzz target: 548 bytes whose OB element declares
        // 2.3 GB, which the reader would have zero-filled.
        let message = refusal(include_bytes!(
            "../../../tests/data/fuzz/dicom_declared_length.bin"
        ));
        assert!(
            message.contains("IM0001") && message.contains("declares"),
            "{message}"
        );
    }

    #[test]
    fn a_meta_value_longer_than_the_file_is_refused_before_it_is_read() {
        // Found next by the same target: a file meta element declaring 2.9 GB.
        let message = refusal(include_bytes!(
            "../../../tests/data/fuzz/dicom_meta_declared_length.bin"
        ));
        assert!(message.contains("meta element"), "{message}");
    }
}
