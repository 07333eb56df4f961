//! `Store` on PostgreSQL (`--database-url`), shared by every node of a cluster: the same
//! records as the embedded SQLite store, plus each job's claim (how many times it was
//! claimed, by which node, until when), which `PgQueue` hands out and renews.

mod client;
mod queue;
mod schema;

use std::sync::Arc;

use tokio_postgres::Row;

pub use client::PgClient;
pub use queue::PgQueue;

use super::records::{corrupt, VolumeColumns};
use super::{JobRecord, JobStatus, Store, VolumeRecord};
use crate::server::error::StoreError;

const VOLUME_COLUMNS: &str = "id, dims, spacing, bytes, synthetic, created_ms, to_scanner";
const JOB_COLUMNS: &str = "id, status, scene, error, stats, created_ms, claims, progress";

pub struct PgStore {
    client: Arc<PgClient>,
    /// This node's name, for its readiness record.
    node: String,
}

impl PgStore {
    /// Connects, applies the schema's migrations and returns the store.
    pub fn open(client: Arc<PgClient>, node: String) -> Result<PgStore, StoreError> {
        let applied = client.run(async |c| schema::migrate(c).await)?;
        if applied > 0 {
            tracing::info!(applied, "database schema migrated");
        }
        Ok(PgStore { client, node })
    }
}

fn volume_from_row(row: &Row) -> Result<VolumeRecord, StoreError> {
    let columns = VolumeColumns {
        dims: row.get(1),
        spacing: row.get(2),
        synthetic: row.get(4),
        to_scanner: row.get(6),
    };
    VolumeRecord::from_columns(row.get(0), columns, row.get(3), row.get(5))
}

/// A job row of `JOB_COLUMNS`, its status checked.
pub(super) fn job_from_row(row: &Row) -> Result<JobRecord, StoreError> {
    let id: String = row.get(0);
    let status: String = row.get(1);
    let Some(status) = JobStatus::parse(&status) else {
        return Err(corrupt(&id, format!("unknown status '{status}'")));
    };
    let claims: i32 = row.get(6);
    Ok(JobRecord {
        id,
        status,
        scene: row.get(2),
        error: row.get(3),
        stats: row.get(4),
        created_ms: row.get(5),
        claim: claims.max(0) as u32,
        progress: row.get(7),
    })
}

impl Store for PgStore {
    fn put_volume(&self, v: &VolumeRecord) -> Result<bool, StoreError> {
        let c = v.columns()?;
        let bytes = v.bytes as i64;
        let n =
            self.client.run(async |db| {
                db.execute(
                "INSERT INTO volumes (id, dims, spacing, bytes, synthetic, created_ms, to_scanner)
                 VALUES ($1, $2, $3, $4, $5, $6, $7) ON CONFLICT (id) DO NOTHING",
                &[&v.id, &c.dims, &c.spacing, &bytes, &c.synthetic, &v.created_ms, &c.to_scanner],
            )
            .await
            })?;
        Ok(n == 1)
    }

    fn volume(&self, id: &str) -> Result<Option<VolumeRecord>, StoreError> {
        let sql = format!("SELECT {VOLUME_COLUMNS} FROM volumes WHERE id = $1");
        let row = self
            .client
            .run(async |db| db.query_opt(&sql, &[&id]).await)?;
        row.as_ref().map(volume_from_row).transpose()
    }

    fn volumes(&self) -> Result<Vec<VolumeRecord>, StoreError> {
        let sql = format!("SELECT {VOLUME_COLUMNS} FROM volumes ORDER BY created_ms, id");
        let rows = self.client.run(async |db| db.query(&sql, &[]).await)?;
        rows.iter().map(volume_from_row).collect()
    }

    fn delete_volume(&self, id: &str) -> Result<bool, StoreError> {
        let n = self.client.run(async |db| {
            db.execute("DELETE FROM volumes WHERE id = $1", &[&id])
                .await
        })?;
        Ok(n == 1)
    }

    fn insert_job(
        &self,
        job: &JobRecord,
        idempotency_key: Option<&str>,
    ) -> Result<(JobRecord, bool), StoreError> {
        // A key used at the same instant on another node: one insert wins the unique key,
        // the other finds the winner's job.
        let n = self.client.run(async |db| {
            db.execute(
                "INSERT INTO jobs (id, status, scene, error, stats, created_ms, idempotency_key)
                 VALUES ($1, $2, $3, $4, $5, $6, $7)
                 ON CONFLICT (idempotency_key) DO NOTHING",
                &[
                    &job.id,
                    &job.status.as_str(),
                    &job.scene,
                    &job.error,
                    &job.stats,
                    &job.created_ms,
                    &idempotency_key,
                ],
            )
            .await
        })?;
        if n == 1 {
            return Ok((job.clone(), true));
        }
        let key = idempotency_key.unwrap_or_default();
        match self.job_by_idempotency_key(key)? {
            Some(found) => Ok((found, false)),
            None => Err(corrupt(&job.id, "neither inserted nor found by its key")),
        }
    }

    fn job(&self, id: &str) -> Result<Option<JobRecord>, StoreError> {
        let sql = format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = $1");
        let row = self
            .client
            .run(async |db| db.query_opt(&sql, &[&id]).await)?;
        row.as_ref().map(job_from_row).transpose()
    }

    fn job_by_idempotency_key(&self, key: &str) -> Result<Option<JobRecord>, StoreError> {
        let sql = format!("SELECT {JOB_COLUMNS} FROM jobs WHERE idempotency_key = $1");
        let row = self
            .client
            .run(async |db| db.query_opt(&sql, &[&key]).await)?;
        row.as_ref().map(job_from_row).transpose()
    }

    fn jobs(&self, status: Option<JobStatus>) -> Result<Vec<JobRecord>, StoreError> {
        let sql = format!(
            "SELECT {JOB_COLUMNS} FROM jobs WHERE $1::TEXT IS NULL OR status = $1 ORDER BY seq"
        );
        let status = status.map(JobStatus::as_str);
        let rows = self
            .client
            .run(async |db| db.query(&sql, &[&status]).await)?;
        rows.iter().map(job_from_row).collect()
    }

    fn transition(
        &self,
        id: &str,
        from: JobStatus,
        to: JobStatus,
        error: Option<&str>,
        stats: Option<&str>,
    ) -> Result<bool, StoreError> {
        let n = self.client.run(async |db| {
            db.execute(
                "UPDATE jobs SET status = $3, error = $4, stats = $5
                 WHERE id = $1 AND status = $2",
                &[&id, &from.as_str(), &to.as_str(), &error, &stats],
            )
            .await
        })?;
        Ok(n == 1)
    }

    fn count_jobs(&self) -> Result<Vec<(JobStatus, u64)>, StoreError> {
        let rows = self.client.run(async |db| {
            db.query("SELECT status, COUNT(*) FROM jobs GROUP BY status", &[])
                .await
        })?;
        Ok(rows
            .iter()
            .filter_map(|row| {
                let n: i64 = row.get(1);
                JobStatus::parse(row.get(0)).map(|s| (s, n.max(0) as u64))
            })
            .collect())
    }

    fn probe_write(&self) -> Result<(), StoreError> {
        self.client.run(async |db| {
            db.execute(
                "INSERT INTO readiness (node, at_ms) VALUES ($1, $2)
                 ON CONFLICT (node) DO UPDATE SET at_ms = excluded.at_ms",
                &[&self.node, &crate::server::ids::now_ms()],
            )
            .await
        })?;
        Ok(())
    }

    fn engine(&self) -> &'static str {
        "postgresql"
    }
}
