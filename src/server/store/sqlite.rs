//! `Store` on SQLite (compiled in): one file DIR/latticeray.sqlite3 in WAL mode with
//! synchronous=FULL, so a committed record survives a crash of the process (kill -9)
//! and of the machine.

use std::path::Path;
use std::sync::{Mutex, MutexGuard};

use rusqlite::{params, Connection, OptionalExtension, Row};

use super::records::{corrupt, VolumeColumns};
use super::{JobRecord, JobStatus, Store, VolumeRecord};
use crate::server::error::StoreError;

pub struct SqliteStore {
    conn: Mutex<Connection>,
}

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS volumes (
    id         TEXT PRIMARY KEY,
    dims       TEXT NOT NULL,
    spacing    TEXT NOT NULL,
    bytes      INTEGER NOT NULL,
    synthetic  TEXT,
    created_ms INTEGER NOT NULL,
    to_scanner TEXT
);
CREATE TABLE IF NOT EXISTS jobs (
    seq             INTEGER PRIMARY KEY AUTOINCREMENT,
    id              TEXT NOT NULL UNIQUE,
    status          TEXT NOT NULL,
    scene           TEXT NOT NULL,
    error           TEXT,
    stats           TEXT,
    created_ms      INTEGER NOT NULL,
    idempotency_key TEXT UNIQUE
);
CREATE INDEX IF NOT EXISTS jobs_status ON jobs (status, seq);
CREATE TABLE IF NOT EXISTS readiness (
    id    INTEGER PRIMARY KEY CHECK (id = 1),
    at_ms INTEGER NOT NULL
);
";

const JOB_COLUMNS: &str = "id, status, scene, error, stats, created_ms";

/// Adds `volumes.to_scanner` to a store written without it (its volumes keep NULL: the
/// identity placement).
fn add_scanner_column(conn: &Connection) -> Result<(), StoreError> {
    let has: bool = conn
        .prepare("SELECT 1 FROM pragma_table_info('volumes') WHERE name = 'to_scanner'")?
        .exists([])?;
    if !has {
        conn.execute_batch("ALTER TABLE volumes ADD COLUMN to_scanner TEXT")?;
    }
    Ok(())
}

const VOLUME_COLUMNS: &str = "id, dims, spacing, bytes, synthetic, created_ms, to_scanner";

/// A volume record from a row of `VOLUME_COLUMNS`; a row that does not decode is corrupt.
fn volume_from_row(row: &Row<'_>) -> rusqlite::Result<Result<VolumeRecord, StoreError>> {
    let columns = VolumeColumns {
        dims: row.get(1)?,
        spacing: row.get(2)?,
        synthetic: row.get(4)?,
        to_scanner: row.get(6)?,
    };
    Ok(VolumeRecord::from_columns(
        row.get(0)?,
        columns,
        row.get(3)?,
        row.get(5)?,
    ))
}

/// A job row, its status checked.
fn job_from_row(row: &Row<'_>) -> rusqlite::Result<Result<JobRecord, StoreError>> {
    let id: String = row.get(0)?;
    let status: String = row.get(1)?;
    let Some(status) = JobStatus::parse(&status) else {
        return Ok(Err(corrupt(&id, format!("unknown status '{status}'"))));
    };
    Ok(Ok(JobRecord {
        id,
        status,
        scene: row.get(2)?,
        error: row.get(3)?,
        stats: row.get(4)?,
        created_ms: row.get(5)?,
        claim: 0,
        progress: 0.0,
    }))
}

impl SqliteStore {
    pub fn open(path: &Path) -> Result<SqliteStore, StoreError> {
        let conn = Connection::open(path)?;
        conn.pragma_update(None, "journal_mode", "WAL")?;
        conn.pragma_update(None, "synchronous", "FULL")?;
        conn.busy_timeout(std::time::Duration::from_secs(5))?;
        conn.execute_batch(SCHEMA)?;
        add_scanner_column(&conn)?;
        Ok(SqliteStore {
            conn: Mutex::new(conn),
        })
    }

    /// A panic elsewhere while holding the lock leaves the connection usable: SQLite
    /// rolls back an unfinished transaction itself.
    fn conn(&self) -> MutexGuard<'_, Connection> {
        self.conn.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Running jobs of a previous process go back to queued (they run again).
    pub fn requeue_interrupted(&self) -> Result<usize, StoreError> {
        Ok(self.conn().execute(
            "UPDATE jobs SET status = 'queued' WHERE status = 'running'",
            [],
        )?)
    }
}

impl Store for SqliteStore {
    fn put_volume(&self, v: &VolumeRecord) -> Result<bool, StoreError> {
        let VolumeColumns {
            dims,
            spacing,
            synthetic,
            to_scanner,
        } = v.columns()?;
        let n = self.conn().execute(
            "INSERT OR IGNORE INTO volumes
                 (id, dims, spacing, bytes, synthetic, created_ms, to_scanner)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
            params![
                v.id,
                dims,
                spacing,
                v.bytes as i64,
                synthetic,
                v.created_ms,
                to_scanner
            ],
        )?;
        Ok(n == 1)
    }

    fn volume(&self, id: &str) -> Result<Option<VolumeRecord>, StoreError> {
        let conn = self.conn();
        let mut stmt = conn.prepare(&format!(
            "SELECT {VOLUME_COLUMNS} FROM volumes WHERE id = ?1"
        ))?;
        let found = stmt.query_row([id], volume_from_row).optional()?;
        found.transpose()
    }

    fn volumes(&self) -> Result<Vec<VolumeRecord>, StoreError> {
        let conn = self.conn();
        let mut stmt = conn.prepare(&format!(
            "SELECT {VOLUME_COLUMNS} FROM volumes ORDER BY created_ms, id"
        ))?;
        let rows = stmt.query_map([], volume_from_row)?;
        let mut volumes = Vec::new();
        for row in rows {
            volumes.push(row??);
        }
        Ok(volumes)
    }

    fn delete_volume(&self, id: &str) -> Result<bool, StoreError> {
        Ok(self
            .conn()
            .execute("DELETE FROM volumes WHERE id = ?1", [id])?
            == 1)
    }

    fn insert_job(
        &self,
        job: &JobRecord,
        idempotency_key: Option<&str>,
    ) -> Result<(JobRecord, bool), StoreError> {
        let mut conn = self.conn();
        let tx = conn.transaction()?;
        if let Some(key) = idempotency_key {
            let existing = tx
                .query_row(
                    &format!("SELECT {JOB_COLUMNS} FROM jobs WHERE idempotency_key = ?1"),
                    [key],
                    job_from_row,
                )
                .optional()?;
            if let Some(found) = existing {
                return Ok((found?, false));
            }
        }
        tx.execute(
            "INSERT INTO jobs (id, status, scene, error, stats, created_ms, idempotency_key)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
            params![
                job.id,
                job.status.as_str(),
                job.scene,
                job.error,
                job.stats,
                job.created_ms,
                idempotency_key
            ],
        )?;
        tx.commit()?;
        Ok((job.clone(), true))
    }

    fn probe_write(&self) -> Result<(), StoreError> {
        self.conn().execute(
            "INSERT INTO readiness (id, at_ms) VALUES (1, ?1)
             ON CONFLICT (id) DO UPDATE SET at_ms = excluded.at_ms",
            [crate::server::ids::now_ms()],
        )?;
        Ok(())
    }

    fn job_by_idempotency_key(&self, key: &str) -> Result<Option<JobRecord>, StoreError> {
        let found = self
            .conn()
            .query_row(
                &format!("SELECT {JOB_COLUMNS} FROM jobs WHERE idempotency_key = ?1"),
                [key],
                job_from_row,
            )
            .optional()?;
        found.transpose()
    }

    fn job(&self, id: &str) -> Result<Option<JobRecord>, StoreError> {
        let found = self
            .conn()
            .query_row(
                &format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = ?1"),
                [id],
                job_from_row,
            )
            .optional()?;
        found.transpose()
    }

    fn jobs(&self, status: Option<JobStatus>) -> Result<Vec<JobRecord>, StoreError> {
        let conn = self.conn();
        let mut stmt = conn.prepare(&format!(
            "SELECT {JOB_COLUMNS} FROM jobs WHERE ?1 IS NULL OR status = ?1 ORDER BY seq"
        ))?;
        let rows = stmt.query_map([status.map(JobStatus::as_str)], job_from_row)?;
        let mut jobs = Vec::new();
        for row in rows {
            jobs.push(row??);
        }
        Ok(jobs)
    }

    fn transition(
        &self,
        id: &str,
        from: JobStatus,
        to: JobStatus,
        error: Option<&str>,
        stats: Option<&str>,
    ) -> Result<bool, StoreError> {
        let n = self.conn().execute(
            "UPDATE jobs SET status = ?3, error = ?4, stats = ?5 WHERE id = ?1 AND status = ?2",
            params![id, from.as_str(), to.as_str(), error, stats],
        )?;
        Ok(n == 1)
    }

    fn count_jobs(&self) -> Result<Vec<(JobStatus, u64)>, StoreError> {
        let conn = self.conn();
        let mut stmt = conn.prepare("SELECT status, COUNT(*) FROM jobs GROUP BY status")?;
        let rows = stmt.query_map([], |r| Ok((r.get::<_, String>(0)?, r.get::<_, i64>(1)?)))?;
        let mut counts = Vec::new();
        for row in rows {
            let (status, n) = row?;
            if let Some(s) = JobStatus::parse(&status) {
                counts.push((s, n.max(0) as u64));
            }
        }
        Ok(counts)
    }

    fn engine(&self) -> &'static str {
        "sqlite"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Affine;

    #[test]
    fn a_store_written_without_scanner_placements_opens_with_identity_ones() {
        let dir = std::env::temp_dir().join(format!("latticeray-sqlite-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("old.sqlite3");
        let _ = std::fs::remove_file(&path);
        let old = Connection::open(&path).unwrap();
        old.execute_batch(
            "CREATE TABLE volumes (id TEXT PRIMARY KEY, dims TEXT NOT NULL,
                 spacing TEXT NOT NULL, bytes INTEGER NOT NULL, synthetic TEXT,
                 created_ms INTEGER NOT NULL);
             INSERT INTO volumes VALUES ('vol_old', '[2,2,2]', '[1.0,1.0,1.0]', 32, NULL, 7);",
        )
        .unwrap();
        drop(old);
        let store = SqliteStore::open(&path).unwrap();
        let v = store.volume("vol_old").unwrap().expect("the old volume");
        assert_eq!(v.to_scanner, Affine::IDENTITY);
        let placed = VolumeRecord {
            id: "vol_new".into(),
            to_scanner: Affine {
                translation: [1.0, 2.0, 3.0],
                ..Affine::IDENTITY
            },
            ..v
        };
        assert!(store.put_volume(&placed).unwrap());
        assert_eq!(store.volume("vol_new").unwrap(), Some(placed));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
