//! Durable state behind two narrow traits, so a shared database and an object store can
//! replace the local ones: `Store` holds the records (volumes, jobs, their status and
//! stats), `BlobStore` the bytes (volume samples, job results). The local versions are
//! SQLite (`SqliteStore`) and files written atomically (`FileBlobs`), both in --data DIR;
//! several nodes share PostgreSQL (`PgStore`, with `PgQueue`) and a shared --data DIR.

mod files;
mod postgres;
mod records;
mod sqlite;

use std::io::{Read, Write};

pub use files::FileBlobs;
pub use postgres::{PgClient, PgQueue, PgStore};
pub use records::{JobRecord, JobStatus, VolumeRecord, VolumeSource};
pub use sqlite::SqliteStore;

use super::error::StoreError;

/// Records of volumes and jobs. Status changes are conditional (`from` → `to`), so two
/// parties (a worker claiming a job, a client cancelling it) never both win.
pub trait Store: Send + Sync {
    /// Inserts the volume unless one with its id exists; true when it was inserted.
    fn put_volume(&self, volume: &VolumeRecord) -> Result<bool, StoreError>;
    fn volume(&self, id: &str) -> Result<Option<VolumeRecord>, StoreError>;
    /// Every volume, oldest first.
    fn volumes(&self) -> Result<Vec<VolumeRecord>, StoreError>;
    /// True when there was one.
    fn delete_volume(&self, id: &str) -> Result<bool, StoreError>;

    /// Inserts a job; with an idempotency key already used, returns that key's job instead
    /// (and false).
    fn insert_job(
        &self,
        job: &JobRecord,
        idempotency_key: Option<&str>,
    ) -> Result<(JobRecord, bool), StoreError>;
    fn job(&self, id: &str) -> Result<Option<JobRecord>, StoreError>;
    /// The job first submitted with `key`, if any.
    fn job_by_idempotency_key(&self, key: &str) -> Result<Option<JobRecord>, StoreError>;
    /// Jobs in submission order, optionally of one status.
    fn jobs(&self, status: Option<JobStatus>) -> Result<Vec<JobRecord>, StoreError>;
    /// Moves a job from `from` to `to` (with its error and stats); false when it was not in
    /// `from`.
    fn transition(
        &self,
        id: &str,
        from: JobStatus,
        to: JobStatus,
        error: Option<&str>,
        stats: Option<&str>,
    ) -> Result<bool, StoreError>;
    /// Jobs per status.
    fn count_jobs(&self) -> Result<Vec<(JobStatus, u64)>, StoreError>;
    /// Writes a record that nothing reads, to learn that the store takes writes.
    fn probe_write(&self) -> Result<(), StoreError>;
    /// The database behind the store, as `/readyz` names it.
    fn engine(&self) -> &'static str;
}

/// Named byte objects (keys like `volumes/vol_….f32`, `jobs/job_…/image.png`). Every put
/// is atomic: a reader sees the old object or the whole new one.
pub trait BlobStore: Send + Sync {
    fn put(&self, key: &str, bytes: &[u8]) -> Result<(), StoreError>;
    /// Writes the object through `write`, which streams into it.
    fn put_with(
        &self,
        key: &str,
        write: &mut dyn FnMut(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<(), StoreError>;
    fn open(&self, key: &str) -> Result<Option<Box<dyn Read + Send>>, StoreError>;
    fn get(&self, key: &str) -> Result<Option<Vec<u8>>, StoreError>;
    /// Removes the object, or every object under `key/`.
    fn delete(&self, key: &str) -> Result<(), StoreError>;
    /// Writes, syncs and removes a small object, to learn that blobs can be stored.
    fn probe_write(&self) -> Result<(), StoreError> {
        const KEY: &str = "readiness.probe";
        self.put(KEY, b"ok")?;
        self.delete(KEY)
    }
}
