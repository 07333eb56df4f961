//! `JobQueue` on the shared database: the queue is the jobs table. A node claims the
//! oldest claimable job (queued, or running under a lease that ran out) with
//! `FOR UPDATE SKIP LOCKED`, so two nodes claiming at once take different jobs; the claim
//! is numbered, and only the holder of the latest claim can end the job. NOTIFY tells
//! idle nodes that a job came in; without it they look again every POLL.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use tokio_postgres::{AsyncMessage, NoTls};

use super::client::PgClient;
use super::{job_from_row, JOB_COLUMNS};
use crate::server::error::StoreError;
use crate::server::queue::{ClaimStats, Held, JobQueue, QueueFull};
use crate::server::store::{JobRecord, JobStatus};

/// The channel new jobs are announced on.
const CHANNEL: &str = "latticeray_jobs";
/// How long an idle dispatcher waits before it looks for claimable jobs again: leases
/// run out without a notification.
const POLL: Duration = Duration::from_millis(500);
/// The longest wait between renewals of a held claim: also how soon a job cancelled on
/// another node stops here.
const RENEW_AT_MOST_EVERY: Duration = Duration::from_secs(1);

pub struct PgQueue {
    client: Arc<PgClient>,
    node: String,
    lease: Duration,
    /// The claim's query, made once: the oldest claimable job, locked so that no other
    /// node's claim waits for it or takes it, becomes this node's (its columns as
    /// `JOB_COLUMNS`, none of which `next` has, then its status before).
    claim_sql: String,
    closed: AtomicBool,
    /// Whether the last claim failed to reach the database.
    unreachable: AtomicBool,
    /// Bumped by every notification; idle dispatchers wait on it.
    wake: Arc<(Mutex<u64>, Condvar)>,
    claims: AtomicU64,
    lease_expiries: AtomicU64,
    reruns: AtomicU64,
    claim_nanos: AtomicU64,
}

impl PgQueue {
    /// The queue of node `node`, whose claims last `lease` unless renewed; starts the
    /// listener for new jobs. Jobs the node's previous process held (same node id) are
    /// claimable at once: that process is gone.
    pub fn new(
        client: Arc<PgClient>,
        node: String,
        lease: Duration,
    ) -> Result<PgQueue, StoreError> {
        let released = client.run(async |db| {
            db.execute(
                "UPDATE jobs SET lease_until = now() WHERE status = 'running' AND node = $1",
                &[&node],
            )
            .await
        })?;
        if released > 0 {
            tracing::info!(released, "jobs this node held before its restart run again");
        }
        let wake = Arc::new((Mutex::new(0), Condvar::new()));
        client.spawn(listen(client.config(), wake.clone()));
        Ok(PgQueue {
            client,
            node,
            lease,
            claim_sql: format!(
                "WITH next AS (
                     SELECT seq, status AS was FROM jobs
                     WHERE status = 'queued' OR (status = 'running' AND lease_until < now())
                     ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED)
                 UPDATE jobs SET status = 'running', claims = claims + 1, node = $1,
                     lease_until = now() + make_interval(secs => $2), progress = 0
                 FROM next WHERE jobs.seq = next.seq
                 RETURNING {JOB_COLUMNS}, next.was"
            ),
            closed: AtomicBool::new(false),
            unreachable: AtomicBool::new(false),
            wake,
            claims: AtomicU64::new(0),
            lease_expiries: AtomicU64::new(0),
            reruns: AtomicU64::new(0),
            claim_nanos: AtomicU64::new(0),
        })
    }

    fn lease_s(&self) -> f64 {
        self.lease.as_secs_f64()
    }

    /// Claims the oldest claimable job for this node, if there is one.
    fn try_claim(&self) -> Result<Option<JobRecord>, StoreError> {
        let started = Instant::now();
        let lease = self.lease_s();
        let row = self
            .client
            .run(async |db| db.query_opt(&self.claim_sql, &[&self.node, &lease]).await)?;
        let Some(row) = row else {
            return Ok(None);
        };
        self.claim_nanos
            .fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
        self.claims.fetch_add(1, Ordering::Relaxed);
        let job = job_from_row(&row)?;
        let was: String = row.get(8);
        if was == JobStatus::Running.as_str() {
            self.lease_expiries.fetch_add(1, Ordering::Relaxed);
            tracing::info!(id = job.id, "claimed a job whose lease ran out");
        }
        if job.claim > 1 {
            self.reruns.fetch_add(1, Ordering::Relaxed);
        }
        Ok(Some(job))
    }

    /// The count of notifications so far.
    fn notifications(&self) -> u64 {
        *self.wake.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Waits until a notification comes after the `seen`-th, or POLL passes.
    fn idle(&self, seen: u64) {
        let (count, ready) = &*self.wake;
        let guard = count.lock().unwrap_or_else(|e| e.into_inner());
        let _ = ready
            .wait_timeout_while(guard, POLL, |now| {
                *now == seen && !self.closed.load(Ordering::Relaxed)
            })
            .unwrap_or_else(|e| e.into_inner());
    }
}

/// Bumps `wake` at every notification on CHANNEL, reconnecting after a lost connection.
async fn listen(config: tokio_postgres::Config, wake: Arc<(Mutex<u64>, Condvar)>) {
    loop {
        match config.connect(NoTls).await {
            Ok((client, mut connection)) => {
                let wake = wake.clone();
                let pump = tokio::spawn(async move {
                    while let Some(message) =
                        std::future::poll_fn(|cx| connection.poll_message(cx)).await
                    {
                        match message {
                            Ok(AsyncMessage::Notification(_)) => {
                                let (seen, ready) = &*wake;
                                *seen.lock().unwrap_or_else(|e| e.into_inner()) += 1;
                                ready.notify_all();
                            }
                            Ok(_) => {}
                            Err(_) => break,
                        }
                    }
                });
                if let Err(e) = client.batch_execute(&format!("LISTEN {CHANNEL}")).await {
                    tracing::warn!(error = %e, "cannot listen for new jobs");
                }
                // Runs until the connection ends; the client must live as long.
                let _ = pump.await;
                drop(client);
            }
            Err(e) => tracing::warn!(error = %e, "cannot connect to listen for new jobs"),
        }
        tokio::time::sleep(Duration::from_secs(1)).await;
    }
}

impl JobQueue for PgQueue {
    fn push(&self, _id: String) -> Result<(), QueueFull> {
        // The job is in the table already; the notification only wakes idle nodes early.
        let sql = format!("NOTIFY {CHANNEL}");
        if let Err(e) = self.client.run(async |db| db.batch_execute(&sql).await) {
            tracing::warn!(error = %e, "cannot announce a new job: nodes find it when they next look");
        }
        Ok(())
    }

    fn push_recovered(&self, _id: String) {}

    fn claim(&self) -> Option<JobRecord> {
        loop {
            if self.closed.load(Ordering::Relaxed) {
                return None;
            }
            // Read before the claim: a job announced while the claim looks is not missed.
            let seen = self.notifications();
            let claimed = self.try_claim();
            // An outage is logged once, when it starts, and once when it ends.
            let failed = claimed.is_err();
            if self.unreachable.swap(failed, Ordering::Relaxed) != failed {
                match &claimed {
                    Err(e) => tracing::error!(error = %e, "cannot claim jobs: retrying"),
                    Ok(_) => tracing::info!("claiming jobs again"),
                }
            }
            match claimed {
                Ok(Some(job)) => return Some(job),
                Ok(None) | Err(_) => self.idle(seen),
            }
        }
    }

    fn finish(
        &self,
        job: &JobRecord,
        to: JobStatus,
        error: Option<&str>,
        stats: Option<&str>,
    ) -> Result<bool, StoreError> {
        let claim = job.claim as i32;
        let n = self.client.run(async |db| {
            db.execute(
                "UPDATE jobs SET status = $3, error = $4, stats = $5, lease_until = NULL
                 WHERE id = $1 AND claims = $2 AND status = 'running'",
                &[&job.id, &claim, &to.as_str(), &error, &stats],
            )
            .await
        })?;
        Ok(n == 1)
    }

    fn lease_renewal(&self) -> Option<Duration> {
        Some((self.lease / 3).min(RENEW_AT_MOST_EVERY))
    }

    fn renew(&self, held: &[Held]) -> Option<Vec<String>> {
        if self.closed.load(Ordering::Relaxed) {
            return None;
        }
        let lease = self.lease_s();
        let renewed = self.client.run(async |db| {
            let mut lost = Vec::new();
            for h in held {
                let n = db
                    .execute(
                        "UPDATE jobs SET lease_until = now() + make_interval(secs => $3),
                             progress = $4
                         WHERE id = $1 AND claims = $2 AND status = 'running'",
                        &[&h.id, &(h.claim as i32), &lease, &h.progress],
                    )
                    .await?;
                if n == 0 {
                    lost.push(h.id.clone());
                }
            }
            Ok(lost)
        });
        // Unreachable, the leases may run out: another node then takes the jobs over, and
        // these runs' ends change nothing.
        Some(renewed.unwrap_or_else(|e| {
            tracing::warn!(error = %e, "cannot renew the running jobs' leases");
            Vec::new()
        }))
    }

    fn remove(&self, _id: &str) -> bool {
        // A cancelled job is no longer queued in the table: no node claims it.
        true
    }

    fn len(&self) -> Result<usize, StoreError> {
        let row = self.client.run(async |db| {
            db.query_one("SELECT COUNT(*) FROM jobs WHERE status = 'queued'", &[])
                .await
        })?;
        Ok(row.get::<_, i64>(0).max(0) as usize)
    }

    fn close(&self) {
        self.closed.store(true, Ordering::Relaxed);
        self.wake.1.notify_all();
    }

    fn claim_stats(&self) -> Option<ClaimStats> {
        Some(ClaimStats {
            claims: self.claims.load(Ordering::Relaxed),
            lease_expiries: self.lease_expiries.load(Ordering::Relaxed),
            reruns: self.reruns.load(Ordering::Relaxed),
            claim_seconds: self.claim_nanos.load(Ordering::Relaxed) as f64 * 1e-9,
        })
    }
}
