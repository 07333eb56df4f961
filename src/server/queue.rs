//! The job queue behind a narrow trait: a node takes its next job from it as a claim,
//! and ends the job through it, so a queue shared by several nodes (`PgQueue`) decides
//! which node runs what. The local one is a bounded in-memory FIFO of job ids: durability
//! comes from the store, which the queue is refilled from at start-up.

use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::Duration;

use super::error::StoreError;
use super::store::{JobRecord, JobStatus, Store};

/// The queue is at capacity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QueueFull;

/// What a node's claims on a shared queue came to since it started.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClaimStats {
    pub claims: u64,
    /// Claims of jobs whose previous holder's lease had run out.
    pub lease_expiries: u64,
    /// Claims of jobs claimed before (by any node).
    pub reruns: u64,
    /// Time spent in the claims' queries.
    pub claim_seconds: f64,
}

/// A job this node holds and how far it has come, as the lease keeper renews it.
pub struct Held {
    pub id: String,
    pub claim: u32,
    pub progress: f64,
}

pub trait JobQueue: Send + Sync {
    /// Adds a job (already in the store as queued) at the back, unless the queue is full.
    fn push(&self, id: String) -> Result<(), QueueFull>;
    /// Adds a job found in the store at start-up: never refused.
    fn push_recovered(&self, id: String);
    /// The next job, claimed for this node: its record, running under its claim. Waits
    /// for one; None once the queue is closed.
    fn claim(&self) -> Option<JobRecord>;
    /// Ends the run of claimed `job`: running → `to`, with its error and stats, while this
    /// node still holds the claim; false when it does not (cancelled, or taken over).
    fn finish(
        &self,
        job: &JobRecord,
        to: JobStatus,
        error: Option<&str>,
        stats: Option<&str>,
    ) -> Result<bool, StoreError>;
    /// How often the claims held must be renewed; None when they never lapse.
    fn lease_renewal(&self) -> Option<Duration> {
        None
    }
    /// Renews the claims in `held`; the ids among them whose claim this node no longer
    /// holds (the job was cancelled, or its lease lapsed and another node took it), or
    /// None once the queue is closed.
    fn renew(&self, _held: &[Held]) -> Option<Vec<String>> {
        None
    }
    /// Drops a queued job (it was cancelled); true when it was there.
    fn remove(&self, id: &str) -> bool;
    /// Jobs waiting to run.
    fn len(&self) -> Result<usize, StoreError>;
    /// Wakes every waiting `claim` with None.
    fn close(&self);
    /// The claims this node made, where a shared queue hands them out.
    fn claim_stats(&self) -> Option<ClaimStats> {
        None
    }
}

/// The queue of one machine: ids in memory, claims by the store's queued → running.
pub struct LocalQueue {
    capacity: usize,
    state: Mutex<State>,
    ready: Condvar,
    store: Arc<dyn Store>,
}

struct State {
    ids: VecDeque<String>,
    closed: bool,
}

impl LocalQueue {
    pub fn new(capacity: usize, store: Arc<dyn Store>) -> LocalQueue {
        LocalQueue {
            capacity,
            state: Mutex::new(State {
                ids: VecDeque::new(),
                closed: false,
            }),
            ready: Condvar::new(),
            store,
        }
    }

    fn state(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The next id, waiting for one; None once closed.
    fn pop(&self) -> Option<String> {
        let mut s = self.state();
        loop {
            if s.closed {
                return None;
            }
            if let Some(id) = s.ids.pop_front() {
                return Some(id);
            }
            s = self.ready.wait(s).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// Moves job `id` from queued to running; None when it is no longer queued.
    fn claim_id(&self, id: &str) -> Result<Option<JobRecord>, StoreError> {
        if !self
            .store
            .transition(id, JobStatus::Queued, JobStatus::Running, None, None)?
        {
            return Ok(None);
        }
        self.store.job(id)
    }
}

impl JobQueue for LocalQueue {
    fn push(&self, id: String) -> Result<(), QueueFull> {
        let mut s = self.state();
        if s.ids.len() >= self.capacity {
            return Err(QueueFull);
        }
        s.ids.push_back(id);
        self.ready.notify_one();
        Ok(())
    }

    fn push_recovered(&self, id: String) {
        self.state().ids.push_back(id);
        self.ready.notify_one();
    }

    fn claim(&self) -> Option<JobRecord> {
        loop {
            let id = self.pop()?;
            // A cancelled job is skipped; a store that fails leaves the job queued in it,
            // for the next start.
            match self.claim_id(&id) {
                Ok(Some(job)) => return Some(job),
                Ok(None) => {}
                Err(e) => tracing::error!(id, error = %e, "cannot start the job"),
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
        self.store
            .transition(&job.id, JobStatus::Running, to, error, stats)
    }

    fn remove(&self, id: &str) -> bool {
        let mut s = self.state();
        let before = s.ids.len();
        s.ids.retain(|q| q != id);
        s.ids.len() != before
    }

    fn len(&self) -> Result<usize, StoreError> {
        Ok(self.state().ids.len())
    }

    fn close(&self) {
        self.state().closed = true;
        self.ready.notify_all();
    }
}
