//! Blobs as files under DIR/blobs, written through a temporary file in the same directory,
//! synced, then renamed (atomic on one file system).

use std::fs::{self, File};
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::BlobStore;
use crate::server::error::StoreError;

pub struct FileBlobs {
    root: PathBuf,
    /// Unique to this process, in its temporaries' names: nodes on other hosts sharing
    /// the directory may have the same process id.
    writer: String,
}

/// How old a temporary must be before a node sharing the directory removes it: older
/// than any write takes, so it was left by a node that died.
const SHARED_ORPHAN_AGE: std::time::Duration = std::time::Duration::from_secs(3600);

static NEXT_TEMP: AtomicU64 = AtomicU64::new(0);

/// The error of an I/O failure on blob `key`, named by its key, never by its path.
fn io(key: &str) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io {
        what: format!("blob {key}"),
        source,
    }
}

/// Removes the temporaries (`.….tmp`) under `dir` that a process killed mid-write left,
/// those at least `min_age` old; returns how many.
fn remove_orphans(dir: &Path, min_age: std::time::Duration) -> std::io::Result<usize> {
    let mut removed = 0;
    for entry in fs::read_dir(dir)? {
        let entry = entry?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if entry.file_type()?.is_dir() {
            removed += remove_orphans(&entry.path(), min_age)?;
        } else if name.starts_with('.') && name.ends_with(".tmp") {
            let age = entry.metadata()?.modified()?.elapsed().unwrap_or_default();
            if age >= min_age {
                fs::remove_file(entry.path())?;
                removed += 1;
            }
        }
    }
    Ok(removed)
}

impl FileBlobs {
    /// Opens the blob directory of one machine (created if missing) and removes the
    /// temporaries a previous process left: nothing refers to them.
    pub fn open(root: PathBuf) -> Result<FileBlobs, StoreError> {
        FileBlobs::open_leaving(root, std::time::Duration::ZERO)
    }

    /// Opens a blob directory shared by several nodes: only temporaries too old to be
    /// another node's write in progress are removed.
    pub fn open_shared(root: PathBuf) -> Result<FileBlobs, StoreError> {
        FileBlobs::open_leaving(root, SHARED_ORPHAN_AGE)
    }

    fn open_leaving(root: PathBuf, min_age: std::time::Duration) -> Result<FileBlobs, StoreError> {
        let what = |source| StoreError::Io {
            what: "the blob directory".into(),
            source,
        };
        fs::create_dir_all(&root).map_err(what)?;
        let removed = remove_orphans(&root, min_age).map_err(what)?;
        if removed > 0 {
            tracing::info!(
                removed,
                "temporary blob files of an interrupted write removed"
            );
        }
        Ok(FileBlobs {
            root,
            writer: crate::server::ids::unique(""),
        })
    }

    /// Keys come from the server's own ids ([a-z0-9_]) and fixed names; `..` and absolute
    /// parts are refused all the same.
    fn path(&self, key: &str) -> Result<PathBuf, StoreError> {
        let safe = !key.is_empty()
            && key.split('/').all(|part| {
                !part.is_empty()
                    && part != "."
                    && part != ".."
                    && part
                        .bytes()
                        .all(|b| b.is_ascii_alphanumeric() || b"_.-".contains(&b))
            });
        if safe {
            Ok(self.root.join(key))
        } else {
            Err(StoreError::Corrupt {
                id: key.to_string(),
                problem: "not a valid blob key".into(),
            })
        }
    }
}

impl BlobStore for FileBlobs {
    fn put(&self, key: &str, bytes: &[u8]) -> Result<(), StoreError> {
        self.put_with(key, &mut |w| w.write_all(bytes))
    }

    fn put_with(
        &self,
        key: &str,
        write: &mut dyn FnMut(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<(), StoreError> {
        let path = self.path(key)?;
        let dir = path.parent().unwrap_or(&self.root).to_path_buf();
        fs::create_dir_all(&dir).map_err(io(key))?;
        let temp = dir.join(format!(
            ".{}.{}.tmp",
            self.writer,
            NEXT_TEMP.fetch_add(1, Ordering::Relaxed)
        ));
        let result = (|| {
            let mut out = BufWriter::new(File::create(&temp)?);
            write(&mut out)?;
            let file = out.into_inner().map_err(|e| e.into_error())?;
            file.sync_all()?;
            fs::rename(&temp, &path)?;
            // The rename itself is durable once the directory is synced.
            File::open(&dir)?.sync_all()
        })();
        if result.is_err() {
            // Best effort: the temporary may not exist when creating it failed.
            let _ = fs::remove_file(&temp);
        }
        result.map_err(io(key))
    }

    fn open(&self, key: &str) -> Result<Option<Box<dyn Read + Send>>, StoreError> {
        let path = self.path(key)?;
        match File::open(&path) {
            Ok(f) => Ok(Some(Box::new(std::io::BufReader::with_capacity(
                1 << 20,
                f,
            )))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(io(key)(e)),
        }
    }

    fn get(&self, key: &str) -> Result<Option<Vec<u8>>, StoreError> {
        let path = self.path(key)?;
        match fs::read(&path) {
            Ok(b) => Ok(Some(b)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(io(key)(e)),
        }
    }

    fn delete(&self, key: &str) -> Result<(), StoreError> {
        let path = self.path(key)?;
        let result = if path.is_dir() {
            fs::remove_dir_all(&path)
        } else {
            fs::remove_file(&path)
        };
        match result {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(io(key)(e)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opening_removes_the_temporaries_of_an_interrupted_write() {
        let root = std::env::temp_dir().join(format!("latticeray-orphans-{}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        let job = root.join("jobs/job_1");
        fs::create_dir_all(&job).unwrap();
        fs::write(root.join(".77.0.tmp"), b"half").unwrap();
        fs::write(job.join(".77.1.tmp"), b"half").unwrap();
        fs::write(job.join("image.png"), b"whole").unwrap();
        let blobs = FileBlobs::open(root.clone()).unwrap();
        assert!(!root.join(".77.0.tmp").exists());
        assert!(!job.join(".77.1.tmp").exists());
        assert_eq!(
            blobs.get("jobs/job_1/image.png").unwrap().unwrap(),
            b"whole"
        );
        let _ = fs::remove_dir_all(&root);
    }
}
