//! `GET /readyz`: whether the service can take work, by writing to the store, the blob
//! directory and the spool directory; the answer is kept for a second so a busy prober
//! costs at most one probe a second.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use super::state::AppState;

/// How long a probe's answer is reused.
const CACHE_FOR: Duration = Duration::from_secs(1);

/// The last probe: when it ran and what failed, if anything.
#[derive(Default)]
pub struct Readiness {
    last: Mutex<Option<(Instant, Result<(), String>)>>,
}

impl Readiness {
    /// Ok when the store, the blobs and the spool take writes; else what failed. Runs a
    /// probe when the last one is older than a second.
    pub fn check(&self, state: &AppState) -> Result<(), String> {
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((at, result)) = last.as_ref() {
            if at.elapsed() < CACHE_FOR {
                return result.clone();
            }
        }
        let result = probe(state);
        *last = Some((Instant::now(), result.clone()));
        result
    }
}

fn probe(state: &AppState) -> Result<(), String> {
    state.store.probe_write().map_err(|e| {
        let engine = state.store.engine();
        format!("the store ({engine} database) cannot be written: {e}")
    })?;
    state
        .blobs
        .probe_write()
        .map_err(|e| format!("the blob store cannot be written: {e}"))?;
    let spool = state.spool_dir.join("readiness.probe");
    std::fs::write(&spool, b"ok")
        .and_then(|_| std::fs::remove_file(&spool))
        .map_err(|e| format!("the upload spool cannot be written: {e}"))
}
