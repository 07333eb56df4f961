//! Job workers: `concurrent_jobs` dispatcher threads take claimed jobs from the queue and
//! run each job's stages in one rayon pool sized to the machine (never on the async
//! runtime's threads). Where claims lapse (a shared queue), a lease keeper renews the
//! claims of the running jobs and cancels those whose claim this node lost.
//! A job's progress callback publishes its progress and answers false once the job is
//! cancelled or past its time limit; a panic fails only that job.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::job::{JobError, JobOutput, Progress, Scene};

use super::runner::{run_job, RunError};
use super::state::AppState;
use super::store::{JobRecord, JobStatus};

/// Starts the dispatcher threads (and the lease keeper, where claims lapse); they end
/// when the queue is closed.
pub fn spawn(
    state: Arc<AppState>,
    pool: Arc<rayon::ThreadPool>,
) -> std::io::Result<Vec<JoinHandle<()>>> {
    let mut threads = (0..state.config.concurrent_jobs)
        .map(|n| {
            let (state, pool) = (state.clone(), pool.clone());
            std::thread::Builder::new()
                .name(format!("latticeray-dispatch-{n}"))
                .spawn(move || {
                    while let Some(job) = state.queue.claim() {
                        execute(&state, &pool, job);
                    }
                })
        })
        .collect::<std::io::Result<Vec<_>>>()?;
    if let Some(every) = state.queue.lease_renewal() {
        let state = state.clone();
        threads.push(
            std::thread::Builder::new()
                .name("latticeray-lease".into())
                .spawn(move || keep_leases(&state, every))?,
        );
    }
    Ok(threads)
}

/// Renews the running jobs' claims every `every` until the queue closes; a job whose
/// claim was lost stops at its next progress check, and its results are not kept.
fn keep_leases(state: &AppState, every: Duration) {
    loop {
        std::thread::sleep(every);
        let Some(lost) = state.queue.renew(&state.live.held()) else {
            return;
        };
        for id in lost {
            if let Some(control) = state.live.get(&id).filter(|c| !c.is_cancelled()) {
                tracing::info!(id, "claim lost: the job was cancelled or taken over");
                control.cancel();
            }
        }
    }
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

/// Runs one claimed job.
fn execute(state: &AppState, pool: &rayon::ThreadPool, job: JobRecord) {
    execute_with(state, pool, &job, &run_job)
}

fn execute_with(state: &AppState, pool: &rayon::ThreadPool, record: &JobRecord, runner: &Runner) {
    let id = record.id.as_str();
    let span = tracing::info_span!("job", id, claim = record.claim);
    let _entered = span.enter();
    tracing::info!("running");
    let control = state.live.start(id, record.claim);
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
        Ok(Ok(output)) => match save_results(state, record, &output) {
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
        remove_results(state, record);
    }
    // A job cancelled while it ran is already `canceled`, and one whose claim lapsed is
    // another node's: the end then changes nothing, and results stored meanwhile (under
    // this claim only) are removed.
    match state.queue.finish(
        record,
        outcome.status,
        outcome.error.as_deref(),
        outcome.stats.as_deref(),
    ) {
        Ok(true) => {
            remove_earlier_claims(state, record);
            tracing::info!(status = outcome.status.as_str(), error = ?outcome.error, "done")
        }
        Ok(false) => {
            remove_results(state, record);
            tracing::info!("done: cancelled or taken over while it ran");
        }
        Err(e) => {
            remove_results(state, record);
            tracing::error!(error = %e, "cannot record the job's end");
        }
    }
    state.live.finish(id);
}

/// Removes whatever results the run of `job` under its claim left behind.
fn remove_results(state: &AppState, job: &JobRecord) {
    if let Err(e) = state.blobs.delete(&job.result_dir()) {
        tracing::warn!(error = %e, "cannot remove the results of a job that did not succeed");
    }
}

/// Removes what runs of `job` under earlier claims left (a node that died while writing
/// them): the job's result is its latest claim's.
fn remove_earlier_claims(state: &AppState, job: &JobRecord) {
    for claim in 1..job.claim {
        if let Err(e) = state.blobs.delete(&JobRecord::claim_dir(&job.id, claim)) {
            tracing::warn!(error = %e, claim, "cannot remove an earlier claim's results");
        }
    }
}

/// Writes the frames' files (and the animation) as the job's blobs of its claim, by the
/// names the command line gives them; returns stats.json.
fn save_results(state: &AppState, job: &JobRecord, output: &JobOutput) -> Result<String, String> {
    output.put_files(&mut |file: &str, bytes: &[u8]| {
        state
            .blobs
            .put(&job.result_key(file), bytes)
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
            claim: 0,
            progress: 0.0,
        };
        state.store.insert_job(&record, None).unwrap();
        state.queue.push(id.into()).unwrap();
    }

    #[test]
    fn a_panicking_job_fails_with_its_message_and_the_next_job_runs() {
        let dir = std::env::temp_dir().join(format!("latticeray-worker-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let config = Config::new("127.0.0.1:0".parse().unwrap(), dir.clone());
        let (state, pool) = open(config).unwrap();
        queue_job(&state, "job_panics");
        queue_job(&state, "job_after");
        let claimed = state.queue.claim().unwrap();
        assert_eq!(claimed.id, "job_panics");
        execute_with(&state, &pool, &claimed, &|_, pool, _, _| {
            pool.install(|| panic!("boom in the renderer"))
        });
        let failed = state.store.job("job_panics").unwrap().unwrap();
        assert_eq!(failed.status, JobStatus::Failed);
        let error = failed.error.unwrap_or_default();
        assert!(error.contains("boom in the renderer"), "{error}");
        execute(&state, &pool, state.queue.claim().unwrap());
        let after = state.store.job("job_after").unwrap().unwrap();
        assert_eq!(after.status, JobStatus::Succeeded, "{:?}", after.error);
        assert!(state
            .blobs
            .get(&after.result_key(IMAGE_FILE))
            .unwrap()
            .is_some());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
