//! The files of a DICOM series from a zip (an upload) or a directory (the command line),
//! read whole, each with the name it goes by in messages (its path inside the zip or the
//! directory), never more bytes in all than a series may hold.

use std::fs;
use std::io::{Read, Seek};
use std::path::Path;

use super::dicom::max_series_bytes;
use crate::volume::VolumeError;

/// Every zip starts with a local file header.
pub(crate) const ZIP_MAGIC: &[u8; 4] = b"PK\x03\x04";
/// More files than this are not one series.
const MAX_FILES: usize = 100_000;

fn too_big(what: &str, max_samples: u64) -> VolumeError {
    VolumeError::Dicom(format!(
        "{what} holds more than {} bytes, more than a series of the largest volume \
         ({max_samples} samples)",
        max_series_bytes(max_samples)
    ))
}

/// A whole stream (an uploaded zip) in memory, refused past what a series may hold.
pub(crate) fn read_capped<R: Read>(
    reader: R,
    max_samples: u64,
    name: &str,
) -> Result<Vec<u8>, VolumeError> {
    super::sample::read_at_most(reader, max_series_bytes(max_samples), name)?
        .ok_or_else(|| too_big(name, max_samples))
}

/// The members of a zip (directories left out).
pub(crate) fn zip_members<R: Read + Seek>(
    reader: R,
    max_samples: u64,
) -> Result<Vec<(String, Vec<u8>)>, VolumeError> {
    let mut zip = zip::ZipArchive::new(reader)
        .map_err(|e| VolumeError::Dicom(format!("the zip cannot be read: {e}")))?;
    if zip.len() > MAX_FILES {
        return Err(VolumeError::Dicom(format!(
            "the zip holds {} files, more than the {MAX_FILES} a series may have",
            zip.len()
        )));
    }
    let mut left = max_series_bytes(max_samples);
    let mut files = Vec::new();
    for i in 0..zip.len() {
        let mut member = zip
            .by_index(i)
            .map_err(|e| VolumeError::Dicom(format!("zip member {i} cannot be read: {e}")))?;
        if member.is_dir() {
            continue;
        }
        let name = member
            .name()
            .map_err(|e| VolumeError::Dicom(format!("zip member {i} has no readable name: {e}")))?
            .to_string();
        let mut bytes = Vec::new();
        // The declared size may lie: the read itself stops at what is left.
        (&mut member)
            .take(left + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| VolumeError::Dicom(format!("zip member {name} cannot be read: {e}")))?;
        left = left
            .checked_sub(bytes.len() as u64)
            .ok_or_else(|| too_big("the zip", max_samples))?;
        files.push((name, bytes));
    }
    Ok(files)
}

/// The files of a directory and its subdirectories, names relative to it.
pub(crate) fn directory_files(
    dir: &Path,
    max_samples: u64,
) -> Result<Vec<(String, Vec<u8>)>, VolumeError> {
    let io = |e: std::io::Error| VolumeError::Io {
        path: dir.display().to_string(),
        message: e.to_string(),
    };
    let mut left = max_series_bytes(max_samples);
    let mut files = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(d) = pending.pop() {
        let mut entries: Vec<_> = fs::read_dir(&d)
            .map_err(io)?
            .collect::<Result<_, _>>()
            .map_err(io)?;
        // Sorted, so messages name files in a stable order.
        entries.sort_by_key(|e| e.file_name());
        for entry in entries {
            let path = entry.path();
            if path.is_dir() {
                pending.push(path);
                continue;
            }
            if files.len() == MAX_FILES {
                return Err(VolumeError::Dicom(format!(
                    "the directory holds more than the {MAX_FILES} files a series may have"
                )));
            }
            let bytes = fs::read(&path).map_err(io)?;
            left = left
                .checked_sub(bytes.len() as u64)
                .ok_or_else(|| too_big("the directory", max_samples))?;
            let name = path
                .strip_prefix(dir)
                .unwrap_or(&path)
                .display()
                .to_string();
            files.push((name, bytes));
        }
    }
    Ok(files)
}
