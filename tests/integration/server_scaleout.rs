//! Scale-out on a real PostgreSQL: several `latticeray serve` processes on one throw-away
//! cluster (support/postgres.rs) and one shared --data directory, with a lease of 2 s.
//! Every job runs to success exactly once whichever node takes it, a killed node's jobs
//! are finished by the others, a cancel reaches the node that runs the job, and the
//! images are byte for byte those of a single node on the embedded SQLite.

use std::collections::{BTreeMap, BTreeSet};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Barrier;
use std::time::{Duration, Instant};

use crate::support::postgres::PgCluster;
use crate::support::server::*;
use serde_json::{json, Value};

/// Short, so that a dead node's jobs come back within a test's time.
const LEASE_S: u64 = 2;

/// The data directory the nodes of one test share, removed at the end.
struct SharedDir(PathBuf);

impl SharedDir {
    fn new(name: &str) -> SharedDir {
        SharedDir(data_dir(name))
    }
}

impl Drop for SharedDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// One node of the cluster on `pg`'s database and the data directory `data`.
fn node(pg: &PgCluster, data: &Path, name: &str, concurrent_jobs: u32) -> ServeProcess {
    let url = pg.url();
    let lease = LEASE_S.to_string();
    let jobs = concurrent_jobs.to_string();
    ServeProcess::start_shared(
        data,
        &[
            "--database-url",
            &url,
            "--lease-s",
            &lease,
            "--node-id",
            name,
            "--concurrent-jobs",
            &jobs,
        ],
    )
}

/// A single node on the embedded SQLite with its own data directory: the reference.
fn single_node(name: &str) -> ServeProcess {
    ServeProcess::start(name, None, &["--concurrent-jobs", "2"])
}

/// Four distinct small scenes (each renders in milliseconds); the last one's volume is
/// uploaded to `addr`, so that nodes other than the one it was sent to read its samples
/// from the shared directory.
fn small_scenes(addr: SocketAddr) -> Vec<Value> {
    let upload = post_json(
        addr,
        "/v1/volumes/synthetic",
        &json!({"kind": "sphere", "size": [24, 24, 24], "radius": 6.5}),
    );
    assert_eq!(
        upload.status,
        201,
        "{}",
        String::from_utf8_lossy(&upload.body)
    );
    let uploaded = upload.json()["id"].as_str().expect("volume id").to_string();
    let sphere = json!({"synthetic": sphere24()});
    let mut fcc = scene(sphere.clone(), [11.5, 40.0, 30.0], 24, 24);
    fcc["lattice"] = json!({"kind": "fcc", "density": 1.0});
    let mut torus = scene(
        json!({"synthetic": {"kind": "torus", "size": [24, 24, 24]}}),
        [40.0, 30.0, 20.0],
        32,
        24,
    );
    torus["lattice"] = json!({"kind": "cc", "density": 1.0});
    vec![
        scene(sphere, [40.0; 3], 32, 32),
        fcc,
        torus,
        scene(json!(uploaded), [40.0, 30.0, 20.0], 24, 32),
    ]
}

/// Two distinct scenes of a few seconds each: a large antialiased image of a torus.
fn slow_scenes() -> Vec<Value> {
    [[80.0, 60.0, 50.0], [-30.0, 70.0, 40.0]]
        .into_iter()
        .map(|eye| {
            let mut s = scene(
                json!({"synthetic": {"kind": "torus", "size": [48, 48, 48]}}),
                eye,
                448,
                448,
            );
            s["camera"]["target"] = json!([23.5, 23.5, 23.5]);
            s["image"]["antialias"] = json!(3);
            s
        })
        .collect()
}

/// A job of far more than a test's time: only its start ever runs.
fn endless_scene() -> Value {
    let mut s = slow_scenes().remove(0);
    s["image"] = json!({"width": 2048, "height": 2048, "antialias": 4});
    s
}

/// Each scene's image.png from a single SQLite node.
fn reference_pngs(name: &str, scenes: impl FnOnce(SocketAddr) -> Vec<Value>) -> Vec<Vec<u8>> {
    let reference = single_node(name);
    let addr = reference.addr;
    let jobs: Vec<String> = scenes(addr).iter().map(|s| submit(addr, s)).collect();
    jobs.iter()
        .map(|job| {
            let done = wait_finished(addr, job);
            assert_eq!(done["status"], "succeeded", "reference: {done}");
            png(addr, job)
        })
        .collect()
}

fn png(addr: SocketAddr, job: &str) -> Vec<u8> {
    let r = get(addr, &format!("/v1/jobs/{job}/image.png"));
    assert_eq!(r.status, 200, "{job}: {}", String::from_utf8_lossy(&r.body));
    r.body
}

/// The value of `series` in a node's /metrics: the sample with exactly these labels when
/// it names some, else the sum over the name's samples whatever their labels (a node may
/// label its counters). Panics showing the metrics when there is no such sample.
fn metric(addr: SocketAddr, series: &str) -> f64 {
    metric_or(addr, series, None)
}

/// The same, with `absent` for a series the node has not written yet.
fn metric_or(addr: SocketAddr, series: &str, absent: Option<f64>) -> f64 {
    let r = get(addr, "/metrics");
    assert_eq!(r.status, 200);
    let text = String::from_utf8_lossy(&r.body).to_string();
    let values: Vec<f64> = text
        .lines()
        .filter_map(|line| {
            let rest = line.strip_prefix(series)?;
            let value = match rest.strip_prefix(' ') {
                Some(value) => value,
                None if !series.contains('{') && rest.starts_with('{') => rest.split_once("} ")?.1,
                None => return None,
            };
            value.trim().parse::<f64>().ok()
        })
        .collect();
    match absent {
        Some(value) if values.is_empty() => value,
        _ => {
            assert!(
                !values.is_empty(),
                "{addr}: no `{series}` in /metrics:\n{text}"
            );
            values.iter().sum()
        }
    }
}

fn metric_sum(nodes: &[&ServeProcess], series: &str) -> f64 {
    nodes.iter().map(|n| metric(n.addr, series)).sum()
}

/// The files and directories under `dir` whose path names `id`.
fn paths_naming(dir: &Path, id: &str) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(d) = pending.pop() {
        for entry in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let path = entry.path();
            if path.to_string_lossy().contains(id) {
                found.push(path.clone());
            }
            if path.is_dir() {
                pending.push(path);
            }
        }
    }
    found
}

/// Jobs a node has run to success and stored (each finished run adds one); the series
/// appears with the node's first success.
fn runs_stored(addr: SocketAddr) -> f64 {
    metric_or(
        addr,
        "latticeray_stage_seconds_count{stage=\"total\"}",
        Some(0.0),
    )
}

fn runs_stored_sum(nodes: &[&ServeProcess]) -> f64 {
    nodes.iter().map(|n| runs_stored(n.addr)).sum()
}

/// Submits `count` jobs from `clients` threads at once: job k of client c goes to node
/// (c + k) mod nodes and is scene (c + k) mod scenes. Returns (job id, scene index) pairs.
fn submit_spread(
    addrs: &[SocketAddr],
    scenes: &[Value],
    clients: usize,
    count: usize,
) -> Vec<(String, usize)> {
    let start = Barrier::new(clients);
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..clients)
            .map(|c| {
                let start = &start;
                s.spawn(move || {
                    start.wait();
                    (0..count / clients)
                        .map(|k| {
                            let at = c + k;
                            let which = at % scenes.len();
                            (submit(addrs[at % addrs.len()], &scenes[which]), which)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("client"))
            .collect()
    })
}

/// The ids of the jobs in `status`, as one node lists them.
fn jobs_in(addr: SocketAddr, status: &str) -> BTreeSet<String> {
    let r = get(addr, &format!("/v1/jobs?status={status}"));
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    r.json()["jobs"]
        .as_array()
        .expect("jobs")
        .iter()
        .map(|j| j["id"].as_str().expect("id").to_string())
        .collect()
}

/// Every job succeeded and its image is byte-identical to its scene's reference, each
/// asked of the nodes in turn (so mostly of nodes it was not sent to); every node lists
/// exactly these jobs and none still queued or running.
fn assert_all_succeeded(addrs: &[SocketAddr], jobs: &[(String, usize)], reference: &[Vec<u8>]) {
    for (i, (job, which)) in jobs.iter().enumerate() {
        let done = wait_finished(addrs[(i + 1) % addrs.len()], job);
        assert_eq!(done["status"], "succeeded", "{done}");
        assert!(
            png(addrs[(i + 2) % addrs.len()], job) == reference[*which],
            "{job} (scene {which}): its image differs from the single node's"
        );
    }
    let submitted: BTreeSet<String> = jobs.iter().map(|(j, _)| j.clone()).collect();
    assert_eq!(submitted.len(), jobs.len(), "two submissions got one id");
    for &addr in addrs {
        let listed = get(addr, "/v1/jobs").json()["jobs"]
            .as_array()
            .expect("jobs")
            .iter()
            .map(|j| j["id"].as_str().expect("id").to_string())
            .collect::<BTreeSet<_>>();
        assert_eq!(listed, submitted, "{addr} lists other jobs");
        for status in ["queued", "running"] {
            let left = jobs_in(addr, status);
            assert!(left.is_empty(), "{addr}: {status}: {left:?}");
        }
    }
}

#[test]
fn server_scaleout_three_nodes_run_60_jobs_each_once() {
    let Some(pg) = PgCluster::start("scaleout-60") else {
        return;
    };
    let reference = reference_pngs("scaleout-60-ref", small_scenes);
    let data = SharedDir::new("scaleout-60");
    let nodes: Vec<ServeProcess> = (0..3)
        .map(|i| node(&pg, &data.0, &format!("node-{i}"), 2))
        .collect();
    let addrs: Vec<SocketAddr> = nodes.iter().map(|n| n.addr).collect();
    let scenes = small_scenes(addrs[0]);
    let jobs = submit_spread(&addrs, &scenes, 6, 60);
    assert_eq!(jobs.len(), 60);
    assert_all_succeeded(&addrs, &jobs, &reference);

    let all: Vec<&ServeProcess> = nodes.iter().collect();
    let claims: Vec<f64> = all
        .iter()
        .map(|n| metric(n.addr, "latticeray_claims_total"))
        .collect();
    println!("claims per node: {claims:?}");
    assert_eq!(
        claims.iter().sum::<f64>(),
        60.0,
        "claims per node {claims:?}"
    );
    assert!(
        claims.iter().all(|&c| c >= 1.0),
        "a node claimed nothing: {claims:?}"
    );
    assert_eq!(runs_stored_sum(&all), 60.0);
    // The database's own count of each job's claims says the same.
    assert_eq!(
        pg.query("SELECT claims, status, count(*) FROM jobs GROUP BY 1, 2"),
        "1|succeeded|60"
    );
    assert_eq!(metric_sum(&all, "latticeray_reruns_total"), 0.0);
    assert_eq!(metric_sum(&all, "latticeray_lease_expiries_total"), 0.0);
    for &addr in &addrs {
        assert_eq!(metric(addr, "latticeray_queue_depth"), 0.0, "{addr}");
        assert_eq!(
            metric(addr, "latticeray_jobs{state=\"succeeded\"}"),
            60.0,
            "{addr}"
        );
    }
    // Every claim comes from one timed, successful claim query.
    for (n, claimed) in all.iter().zip(&claims) {
        let count = metric(n.addr, "latticeray_claim_seconds_count");
        let seconds = metric(n.addr, "latticeray_claim_seconds_sum");
        assert!(
            count >= *claimed,
            "{}: {count} claim queries, {claimed} claims",
            n.addr
        );
        assert!(
            seconds > 0.0 && seconds.is_finite(),
            "{}: {seconds} s",
            n.addr
        );
    }
}

#[test]
fn server_scaleout_a_killed_nodes_jobs_finish_elsewhere() {
    let Some(pg) = PgCluster::start("scaleout-kill") else {
        return;
    };
    let reference = reference_pngs("scaleout-kill-ref", |_| slow_scenes());
    let data = SharedDir::new("scaleout-kill");
    let mut victim = node(&pg, &data.0, "victim", 2);
    let scenes = slow_scenes();
    let jobs: Vec<(String, usize)> = (0..4)
        .map(|k| (submit(victim.addr, &scenes[k % 2]), k % 2))
        .collect();
    // Alone, the victim is the only node that can have claimed them.
    let start = Instant::now();
    let mut running = jobs_in(victim.addr, "running");
    while running.len() < 2 {
        assert!(start.elapsed() < Duration::from_secs(60), "{running:?}");
        std::thread::sleep(Duration::from_millis(20));
        running = jobs_in(victim.addr, "running");
    }
    let stored_by_victim = runs_stored(victim.addr);
    let survivors = [
        node(&pg, &data.0, "survivor-a", 2),
        node(&pg, &data.0, "survivor-b", 2),
    ];
    victim.kill();
    let killed_at = Instant::now();
    let addrs: Vec<SocketAddr> = survivors.iter().map(|n| n.addr).collect();
    // Still running after the kill: held by the dead node, whose lease has to run out.
    let held: Vec<String> = running
        .iter()
        .filter(|job| get(addrs[0], &format!("/v1/jobs/{job}")).json()["status"] == "running")
        .cloned()
        .collect();
    assert!(!held.is_empty(), "too fast to interrupt: {running:?}");
    for job in &held {
        wait_for(addrs[1], job, |s| s != "running" && s != "queued");
    }
    let recovered = killed_at.elapsed();
    println!(
        "{} jobs held by the killed node succeeded {} ms after the kill (lease {LEASE_S} s)",
        held.len(),
        recovered.as_millis()
    );
    assert_all_succeeded(&addrs, &jobs, &reference);

    let alive: Vec<&ServeProcess> = survivors.iter().collect();
    let held_n = held.len() as f64;
    let expiries = metric_sum(&alive, "latticeray_lease_expiries_total");
    assert!(
        expiries >= held_n,
        "{expiries} lease expiries, {held_n} jobs held"
    );
    let reruns = metric_sum(&alive, "latticeray_reruns_total");
    assert!(reruns >= held_n, "{reruns} reruns, {held_n} jobs held");
    let stored = runs_stored_sum(&alive);
    assert!(
        stored + stored_by_victim <= jobs.len() as f64,
        "{stored} runs stored by the survivors, {stored_by_victim} by the victim, {} jobs",
        jobs.len()
    );
    assert!(stored >= held_n, "{stored} runs stored by the survivors");
    // In the database: claimed twice exactly the jobs the killed node held, once the rest.
    for (job, _) in &jobs {
        let claims = pg.query(&format!("SELECT claims FROM jobs WHERE id = '{job}'"));
        let expected = if held.contains(job) { "2" } else { "1" };
        assert_eq!(
            claims,
            expected,
            "{job}: claims (held: {})",
            held.contains(job)
        );
    }
}

#[test]
fn server_scaleout_simultaneous_claims_and_replays_take_one_job() {
    let Some(pg) = PgCluster::start("scaleout-race") else {
        return;
    };
    let data = SharedDir::new("scaleout-race");
    let nodes = [
        node(&pg, &data.0, "race-a", 4),
        node(&pg, &data.0, "race-b", 4),
    ];
    let addrs: Vec<SocketAddr> = nodes.iter().map(|n| n.addr).collect();
    let scenes = small_scenes(addrs[1]);
    let jobs = submit_spread(&addrs, &scenes, 8, 48);
    // Every scene's jobs render the same bytes on either node.
    let mut first: BTreeMap<usize, Vec<u8>> = BTreeMap::new();
    for (job, which) in &jobs {
        let done = wait_finished(addrs[0], job);
        assert_eq!(done["status"], "succeeded", "{done}");
        first.entry(*which).or_insert_with(|| png(addrs[1], job));
    }
    let reference: Vec<Vec<u8>> = (0..scenes.len()).map(|k| first[&k].clone()).collect();
    assert_all_succeeded(&addrs, &jobs, &reference);
    let all: Vec<&ServeProcess> = nodes.iter().collect();
    assert_eq!(metric_sum(&all, "latticeray_claims_total"), 48.0);
    assert_eq!(metric_sum(&all, "latticeray_reruns_total"), 0.0);
    assert_eq!(runs_stored_sum(&all), 48.0);

    // One key sent to both nodes, one after the other and at the same instant.
    let body = scenes[0].to_string();
    let keyed = |addr: SocketAddr, key: &str| {
        let r = request(
            addr,
            "POST",
            "/v1/jobs",
            &[
                ("Content-Type", "application/json"),
                ("Idempotency-Key", key),
            ],
            body.as_bytes(),
        );
        assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
        r.json()["id"].as_str().expect("id").to_string()
    };
    let on_a = keyed(addrs[0], "scaleout-replay");
    assert_eq!(keyed(addrs[1], "scaleout-replay"), on_a);
    let together = Barrier::new(2);
    let ids: Vec<String> = std::thread::scope(|s| {
        let handles: Vec<_> = addrs
            .iter()
            .map(|&addr| {
                let (together, keyed) = (&together, &keyed);
                s.spawn(move || {
                    together.wait();
                    keyed(addr, "scaleout-together")
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("client"))
            .collect()
    });
    assert_eq!(ids[0], ids[1], "one key, two jobs");
    for job in [&on_a, &ids[0]] {
        assert_eq!(wait_finished(addrs[1], job)["status"], "succeeded");
    }
    assert_eq!(
        get(addrs[0], "/v1/jobs").json()["jobs"]
            .as_array()
            .map(Vec::len),
        Some(50)
    );
}

#[test]
fn server_scaleout_cancel_on_one_node_stops_the_job_on_another() {
    let Some(pg) = PgCluster::start("scaleout-cancel") else {
        return;
    };
    let data = SharedDir::new("scaleout-cancel");
    // Alone with one worker, B claims the job and nothing else can run beside it.
    let b = node(&pg, &data.0, "cancel-b", 1);
    let job = submit(b.addr, &endless_scene());
    wait_for(b.addr, &job, |s| s == "running");
    let a = node(&pg, &data.0, "cancel-a", 1);
    let cancelled_at = Instant::now();
    let r = request(a.addr, "DELETE", &format!("/v1/jobs/{job}"), &[], b"");
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.json()["status"], "canceled");
    assert_eq!(
        get(b.addr, &format!("/v1/jobs/{job}")).json()["status"],
        "canceled"
    );
    // With A gone, B's only worker takes the next job once the cancelled one has stopped.
    drop(a);
    let next = submit(
        b.addr,
        &scene(json!({"synthetic": sphere24()}), [40.0; 3], 8, 8),
    );
    let done = wait_finished(b.addr, &next);
    let latency = cancelled_at.elapsed();
    assert_eq!(done["status"], "succeeded", "{done}");
    println!(
        "cancel on A to B's next job done: {} ms",
        latency.as_millis()
    );
    assert!(
        latency < Duration::from_secs(2 * LEASE_S + 2),
        "B still ran the cancelled job {latency:?} after the DELETE"
    );
    let view = get(b.addr, &format!("/v1/jobs/{job}")).json();
    assert_eq!(view["status"], "canceled", "{view}");
    let image = get(b.addr, &format!("/v1/jobs/{job}/image.png"));
    assert_eq!(
        image.status,
        409,
        "{}",
        String::from_utf8_lossy(&image.body)
    );
    let left = paths_naming(&data.0, &job);
    assert!(left.is_empty(), "a cancelled job's files: {left:?}");
    assert_eq!(runs_stored(b.addr), 1.0, "only the next job stored");
}

#[test]
fn server_scaleout_readyz_reports_the_database() {
    let Some(mut pg) = PgCluster::start("scaleout-ready") else {
        return;
    };
    let sqlite = single_node("scaleout-ready-sqlite");
    let r = get(sqlite.addr, "/readyz");
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.json()["database"], "sqlite");
    let data = SharedDir::new("scaleout-ready");
    let n = node(&pg, &data.0, "ready", 1);
    let r = get(n.addr, "/readyz");
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.json()["database"], "postgresql", "{}", r.json());
    assert_eq!(r.json()["status"], "ready");

    pg.stop();
    let start = Instant::now();
    let down = loop {
        let r = get(n.addr, "/readyz");
        if r.status != 200 {
            break r;
        }
        assert!(
            start.elapsed() < Duration::from_secs(15),
            "still ready with the database stopped"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    assert_eq!(down.status, 503, "{}", String::from_utf8_lossy(&down.body));
    assert_eq!(down.error_code(), "not_ready");
    assert!(
        !down.message().contains("postgres://"),
        "the database URL (it may hold a password) shows: {}",
        down.message()
    );
    assert_eq!(get(n.addr, "/healthz").status, 200);
    // An outage is the service's, and passes: 503 with a retry, not 500.
    let jobs = get(n.addr, "/v1/jobs");
    assert_eq!(jobs.status, 503, "{}", String::from_utf8_lossy(&jobs.body));
    assert_eq!(jobs.error_code(), "database_unavailable");
    let metrics = get(n.addr, "/metrics");
    assert_eq!(
        metrics.status,
        200,
        "{}",
        String::from_utf8_lossy(&metrics.body)
    );
    assert!(String::from_utf8_lossy(&metrics.body).contains("latticeray_claims_total"));
}
