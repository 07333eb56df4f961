//! Job workers: `concurrent_jobs` dispatcher threads take ids from the queue and run each
//! job's stages in one rayon pool sized to the machine (never on the async runtime's
//! threads).
//! A job's progress callback publishes its progress and answers false once the job is
//! cancelled or past its time limit; a panic fails only that job.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;

use crate::job::{JobError, JobOutput, Progress, Scene};

use super::error::StoreError;
use super::runner::{run_job, RunError};
use super::state::AppState;
use super::store::{JobRecord, JobStatus};

/// Starts the dispatcher threads; they end when the queue is closed.
pub fn spawn(
    state: Arc<AppState>,
    pool: Arc<rayon::ThreadPool>,
) -> std::io::Result<Vec<JoinHandle<()>>> {
    (0..state.config.concurrent_jobs)
        .map(|n| {
            let (state, pool) = (state.clone(), pool.clone());
            std::thread::Builder::new()
                .name(format!("latticeray-dispatch-{n}"))
                .spawn(move || {
                    while let Some(id) = state.queue.pop() {
                        execute(&state, &pool, &id);
                    }
                })
        })
        .collect()
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_string()
    }
}

/// What a finished job becomes.
struct Outcome {
    status: JobStatus,
    error: Option<String>,
    stats: Option<String>,
}

impl Outcome {
    fn failed(message: String) -> Outcome {
        Outcome {
            status: JobStatus::Failed,
            error: Some(message),
            stats: None,
        }
    }
}

/// How a job's scene becomes its output: `run_job`, or another runner in tests.
type Runner = dyn Fn(&AppState, &rayon::ThreadPool, &Scene, Progress<'_>) -> Result<JobOutput, RunError>
    + Sync;

/// Runs one job, if it is still queued (a cancelled job is skipped).
fn execute(state: &AppState, pool: &rayon::ThreadPool, id: &str) {
    execute_with(state, pool, id, &run_job)
}

fn execute_with(state: &AppState, pool: &rayon::ThreadPool, id: &str, runner: &Runner) {
    let span = tracing::info_span!("job", id);
    let _entered = span.enter();
    let record = match claim(state, id) {
        Ok(Some(r)) => r,
        Ok(None) => return,
        Err(e) => {
            tracing::error!(error = %e, "cannot start the job");
            return;
        }
    };
    tracing::info!("running");
    let control = state.live.start(id);
    let deadline = Instant::now() + state.config.job_time_limit;
    let timed_out = AtomicBool::new(false);
    let progress = |f: f64| {
        control.set_progress(f);
        if control.is_cancelled() {
            return false;
        }
        if Instant::now() > deadline {
            timed_out.store(true, Ordering::Relaxed);
            return false;
        }
        true
    };
    // The runner puts the stages' work into the pool; a panic there reaches this thread.
    let result = catch_unwind(AssertUnwindSafe(|| -> Result<JobOutput, RunError> {
        let scene = Scene::from_json(&record.scene).map_err(JobError::from)?;
        runner(state, pool, &scene, &progress)
    }));
    let outcome = match result {
        // Cancelled after the last check: nothing is stored.
        Ok(Ok(_)) if control.is_cancelled() => Outcome {
            status: JobStatus::Canceled,
            error: None,
            stats: None,
        },
        Ok(Ok(output)) => match save_results(state, id, &output) {
            Ok(stats) => {
                state
                    .metrics
                    .record_job(&output.stats.timings_ms, &output.stats.cached);
                Outcome {
                    status: JobStatus::Succeeded,
                    error: None,
                    stats: Some(stats),
                }
            }
            Err(e) => Outcome::failed(format!("cannot store the results: {e}")),
        },
        Ok(Err(RunError::Job(JobError::Cancelled))) if timed_out.load(Ordering::Relaxed) => {
            Outcome::failed(format!(
                "the job ran past its time limit of {} s",
                state.config.job_time_limit.as_secs()
            ))
        }
        Ok(Err(RunError::Job(JobError::Cancelled))) => Outcome {
            status: JobStatus::Canceled,
            error: None,
            stats: None,
        },
        Ok(Err(e)) => Outcome::failed(e.to_string()),
        Err(payload) => Outcome::failed(format!(
            "the job panicked: {}",
            panic_message(payload.as_ref())
        )),
    };
    // Before the status says so, so that a failed job is never seen with files.
    if outcome.status != JobStatus::Succeeded {
        remove_results(state, id);
    }
    // A job cancelled while it ran is already `canceled`: the transition then changes
    // nothing, and results stored meanwhile are removed.
    match state.store.transition(
        id,
        JobStatus::Running,
        outcome.status,
        outcome.error.as_deref(),
        outcome.stats.as_deref(),
    ) {
        Ok(true) => {
            tracing::info!(status = outcome.status.as_str(), error = ?outcome.error, "done")
        }
        Ok(false) => {
            remove_results(state, id);
            tracing::info!(status = "canceled", "done: cancelled while it ran");
        }
        Err(e) => {
            remove_results(state, id);
            tracing::error!(error = %e, "cannot record the job's end");
        }
    }
    state.live.finish(id);
}

/// Removes whatever results a job that did not succeed left behind.
fn remove_results(state: &AppState, id: &str) {
    if let Err(e) = state.blobs.delete(&JobRecord::result_dir(id)) {
        tracing::warn!(error = %e, "cannot remove the results of a job that did not succeed");
    }
}

/// Moves the job from queued to running; None when it is no longer queued.
fn claim(state: &AppState, id: &str) -> Result<Option<JobRecord>, StoreError> {
    if !state
        .store
        .transition(id, JobStatus::Queued, JobStatus::Running, None, None)?
    {
        return Ok(None);
    }
    state.store.job(id)
}

/// Writes the frames' files (and the animation) as the job's blobs, by the names the
/// command line gives them; returns stats.json.
fn save_results(state: &AppState, id: &str, output: &JobOutput) -> Result<String, String> {
    output.put_files(&mut |file: &str, bytes: &[u8]| {
        state
            .blobs
            .put(&JobRecord::result_key(id, file), bytes)
            .map_err(|e| e.to_string())
    })?;
    serde_json::to_string(&output.stats).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::outputs::IMAGE_FILE;
    use crate::server::{open, Config};

    const SCENE: &str = r#"{"volume": {"synthetic": {"kind": "sphere", "size": [12, 12, 12]}},
        "camera": {"eye": [30, 20, 10], "target": [5.5, 5.5, 5.5]},
        "image": {"width": 8, "height": 8}}"#;

    fn queue_job(state: &AppState, id: &str) {
        let record = JobRecord {
            id: id.into(),
            status: JobStatus::Queued,
            scene: SCENE.into(),
            error: None,
            stats: None,
            created_ms: 0,
        };
        state.store.insert_job(&record, None).unwrap();
    }

    #[test]
    fn a_panicking_job_fails_with_its_message_and_the_next_job_runs() {
        let dir = std::env::temp_dir().join(format!("latticeray-worker-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let config = Config::new("127.0.0.1:0".parse().unwrap(), dir.clone());
        let (state, pool) = open(config).unwrap();
        queue_job(&state, "job_panics");
        queue_job(&state, "job_after");
        execute_with(&state, &pool, "job_panics", &|_, pool, _, _| {
            pool.install(|| panic!("boom in the renderer"))
        });
        let failed = state.store.job("job_panics").unwrap().unwrap();
        assert_eq!(failed.status, JobStatus::Failed);
        let error = failed.error.unwrap_or_default();
        assert!(error.contains("boom in the renderer"), "{error}");
        execute(&state, &pool, "job_after");
        let after = state.store.job("job_after").unwrap().unwrap();
        assert_eq!(after.status, JobStatus::Succeeded, "{:?}", after.error);
        assert!(state
            .blobs
            .get(&JobRecord::result_key("job_after", IMAGE_FILE))
            .unwrap()
            .is_some());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
