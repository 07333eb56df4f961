//! What running jobs share with the HTTP side: their progress and a cancel flag, read and
//! set without touching the store.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use super::queue::Held;

#[derive(Debug, Default)]
pub struct JobControl {
    /// The claim the job runs under (`JobRecord::claim`).
    claim: u32,
    /// f64 bits of the progress 0..1.
    progress: AtomicU64,
    cancel: AtomicBool,
}

impl JobControl {
    pub fn set_progress(&self, f: f64) {
        self.progress
            .store(f.clamp(0.0, 1.0).to_bits(), Ordering::Relaxed);
    }

    pub fn progress(&self) -> f64 {
        f64::from_bits(self.progress.load(Ordering::Relaxed))
    }

    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// The controls of the jobs running now.
#[derive(Default)]
pub struct LiveJobs {
    jobs: Mutex<HashMap<String, Arc<JobControl>>>,
}

impl LiveJobs {
    fn jobs(&self) -> MutexGuard<'_, HashMap<String, Arc<JobControl>>> {
        self.jobs.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub fn start(&self, id: &str, claim: u32) -> Arc<JobControl> {
        let control = Arc::new(JobControl {
            claim,
            ..JobControl::default()
        });
        self.jobs().insert(id.to_string(), control.clone());
        control
    }

    pub fn finish(&self, id: &str) {
        self.jobs().remove(id);
    }

    pub fn get(&self, id: &str) -> Option<Arc<JobControl>> {
        self.jobs().get(id).cloned()
    }

    /// The running jobs' claims and progress, for their leases.
    pub fn held(&self) -> Vec<Held> {
        self.jobs()
            .iter()
            .map(|(id, c)| Held {
                id: id.clone(),
                claim: c.claim,
                progress: c.progress(),
            })
            .collect()
    }
}
