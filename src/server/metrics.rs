//! Counters for `GET /metrics` (Prometheus text format 0.0.4): queue depth, jobs by state,
//! stage timings, cache use.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};

use crate::job::stats::Timings;

use super::queue::ClaimStats;
use super::store::JobStatus;

#[derive(Default)]
struct Counters {
    /// Stage → (seconds in all, jobs that ran it).
    stages: BTreeMap<&'static str, (f64, u64)>,
    /// Stage → times it was taken from the cache.
    cache_hits: BTreeMap<String, u64>,
}

#[derive(Default)]
pub struct Metrics {
    counters: Mutex<Counters>,
    /// Jobs refused with 503 since the start.
    refused_total: AtomicU64,
    /// Jobs refused since the queue last had room; 0 when it has room.
    refused_in_overload: AtomicU64,
    /// Uploads being decoded now, and the most at once since the start.
    decodes: AtomicU64,
    decodes_peak: AtomicU64,
}

/// An upload being decoded, counted in the decode gauges until dropped.
pub struct Decoding<'a> {
    metrics: &'a Metrics,
}

impl Drop for Decoding<'_> {
    fn drop(&mut self) {
        self.metrics.decodes.fetch_sub(1, Ordering::Relaxed);
    }
}

/// The gauges read when the metrics are asked for.
pub struct Snapshot {
    /// None (and `jobs` None) when the store cannot be read: the gauges are left out.
    pub queue_depth: Option<usize>,
    pub jobs: Option<Vec<(JobStatus, u64)>>,
    pub cache_bytes: usize,
    pub cache_entries: usize,
    /// This node's claims, where the queue is shared.
    pub claims: Option<ClaimStats>,
}

impl Metrics {
    fn counters(&self) -> MutexGuard<'_, Counters> {
        self.counters.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A job refused because the queue was full: the first refusal of an overload logs one
    /// warning, the others only count.
    pub fn overload_refused(&self, queued: usize) {
        self.refused_total.fetch_add(1, Ordering::Relaxed);
        if self.refused_in_overload.fetch_add(1, Ordering::Relaxed) == 0 {
            tracing::warn!(
                queued,
                "the job queue is full: new jobs get 503 queue_full until it has room"
            );
        }
    }

    /// An upload starts decoding; it counts until the guard is dropped.
    pub fn decoding(&self) -> Decoding<'_> {
        let now = self.decodes.fetch_add(1, Ordering::Relaxed) + 1;
        self.decodes_peak.fetch_max(now, Ordering::Relaxed);
        Decoding { metrics: self }
    }

    /// A job was queued: an overload, if there was one, has ended.
    pub fn overload_ended(&self) {
        let refused = self.refused_in_overload.swap(0, Ordering::Relaxed);
        if refused > 0 {
            tracing::info!(refused, "the job queue has room again");
        }
    }

    /// A finished job's stage timings and the stages it took from the cache.
    pub fn record_job(&self, t: &Timings, cached: &[String]) {
        let mut c = self.counters();
        for (stage, ms) in [
            ("load", t.load),
            ("resample", t.resample),
            ("surface", t.surface),
            ("render", t.render),
            ("errors", t.errors),
            ("total", t.total),
        ] {
            let e = c.stages.entry(stage).or_default();
            e.0 += ms / 1e3;
            e.1 += 1;
        }
        for stage in cached {
            *c.cache_hits.entry(stage.clone()).or_default() += 1;
        }
    }

    pub fn render(&self, s: &Snapshot) -> String {
        let c = self.counters();
        let mut out = String::new();
        let _ = writeln!(out, "# HELP latticeray_queue_depth Jobs waiting to run.");
        let _ = writeln!(out, "# TYPE latticeray_queue_depth gauge");
        if let Some(depth) = s.queue_depth {
            let _ = writeln!(out, "latticeray_queue_depth {depth}");
        }
        let _ = writeln!(
            out,
            "# HELP latticeray_jobs_refused_total Jobs refused because the queue was full."
        );
        let _ = writeln!(out, "# TYPE latticeray_jobs_refused_total counter");
        let _ = writeln!(
            out,
            "latticeray_jobs_refused_total {}",
            self.refused_total.load(Ordering::Relaxed)
        );
        let _ = writeln!(out, "# HELP latticeray_jobs Jobs in the store by state.");
        let _ = writeln!(out, "# TYPE latticeray_jobs gauge");
        if let Some(jobs) = &s.jobs {
            for status in JobStatus::ALL {
                let n = jobs
                    .iter()
                    .find(|(st, _)| *st == status)
                    .map_or(0, |(_, n)| *n);
                let _ = writeln!(out, "latticeray_jobs{{state=\"{}\"}} {n}", status.as_str());
            }
        }
        let _ = writeln!(
            out,
            "# HELP latticeray_stage_seconds Time in each pipeline stage of finished jobs."
        );
        let _ = writeln!(out, "# TYPE latticeray_stage_seconds summary");
        for (stage, (sum, count)) in &c.stages {
            let _ = writeln!(
                out,
                "latticeray_stage_seconds_sum{{stage=\"{stage}\"}} {sum}"
            );
            let _ = writeln!(
                out,
                "latticeray_stage_seconds_count{{stage=\"{stage}\"}} {count}"
            );
        }
        let _ = writeln!(
            out,
            "# HELP latticeray_cache_hits_total Stages taken from the cache."
        );
        let _ = writeln!(out, "# TYPE latticeray_cache_hits_total counter");
        for (stage, n) in &c.cache_hits {
            let _ = writeln!(out, "latticeray_cache_hits_total{{stage=\"{stage}\"}} {n}");
        }
        let _ = writeln!(
            out,
            "# HELP latticeray_cache_bytes Bytes held by the stage cache."
        );
        let _ = writeln!(out, "# TYPE latticeray_cache_bytes gauge");
        let _ = writeln!(out, "latticeray_cache_bytes {}", s.cache_bytes);
        let _ = writeln!(out, "# TYPE latticeray_cache_entries gauge");
        let _ = writeln!(out, "latticeray_cache_entries {}", s.cache_entries);
        let _ = writeln!(
            out,
            "# HELP latticeray_decodes_in_progress Uploads being decoded now."
        );
        let _ = writeln!(out, "# TYPE latticeray_decodes_in_progress gauge");
        let _ = writeln!(
            out,
            "latticeray_decodes_in_progress {}",
            self.decodes.load(Ordering::Relaxed)
        );
        let _ = writeln!(
            out,
            "# HELP latticeray_decodes_peak The most uploads decoded at once since the start."
        );
        let _ = writeln!(out, "# TYPE latticeray_decodes_peak gauge");
        let _ = writeln!(
            out,
            "latticeray_decodes_peak {}",
            self.decodes_peak.load(Ordering::Relaxed)
        );
        if let Some(claims) = &s.claims {
            render_claims(&mut out, claims);
        }
        out
    }
}

/// A shared queue's counters of this node.
fn render_claims(out: &mut String, c: &ClaimStats) {
    for (name, help, value) in [
        ("claims_total", "Jobs this node claimed.", c.claims),
        (
            "lease_expiries_total",
            "Claims of jobs whose previous holder's lease had run out.",
            c.lease_expiries,
        ),
        (
            "reruns_total",
            "Claims of jobs that had been claimed before.",
            c.reruns,
        ),
    ] {
        let _ = writeln!(out, "# HELP latticeray_{name} {help}");
        let _ = writeln!(out, "# TYPE latticeray_{name} counter");
        let _ = writeln!(out, "latticeray_{name} {value}");
    }
    let _ = writeln!(
        out,
        "# HELP latticeray_claim_seconds Time of this node's successful claim queries."
    );
    let _ = writeln!(out, "# TYPE latticeray_claim_seconds summary");
    let _ = writeln!(out, "latticeray_claim_seconds_sum {}", c.claim_seconds);
    let _ = writeln!(out, "latticeray_claim_seconds_count {}", c.claims);
}
