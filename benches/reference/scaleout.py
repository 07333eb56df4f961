#!/usr/bin/env python3
"""Scale-out on one machine: 1, 2 and 3 `latticeray serve` nodes on one PostgreSQL.

Starts a throw-away PostgreSQL cluster (initdb into a temporary directory, pg_ctl on a
free local port; as root the cluster belongs to the `postgres` user, as in
tests/integration/support/postgres.rs), then for each node count starts that many nodes
on its database and one shared --data directory and measures:

- jobs/s: N small jobs (default 60, a few distinct scenes, 32x32 images) submitted from 6
  client threads, job k of client c to node (c + k) mod nodes, from the first submit to
  the last success (polled every 20 ms); the median of --runs runs (default 3), each on
  freshly started nodes, each checked to have claimed every job exactly once;
- claim latency: the mean time of the nodes' successful claim queries,
  latticeray_claim_seconds_sum / latticeray_claim_seconds_count over all nodes;
- recovery (2 nodes and more): a node started alone takes slow jobs; once it holds
  running ones, the others start and it is killed with SIGKILL; the figure is the time
  from the kill until every job it held has succeeded on another node (the lease running
  out, then the job run again from its start), beside the lease (--lease-s) and the
  number of jobs it held.

The nodes share the machine's cores (and PostgreSQL's), so on a small machine more nodes
add claimers, not compute. Stdlib only; needs PostgreSQL's server binaries
(Debian: apt-get install postgresql).
    cargo build --release && python3 benches/reference/scaleout.py
"""
import argparse
import glob
import json
import os
import queue
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
USER = "latticeray"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def pg_bindir():
    """`pg_config --bindir` when it holds pg_ctl, else the newest /usr/lib/postgresql/*/bin."""
    try:
        d = subprocess.run(["pg_config", "--bindir"], capture_output=True, text=True,
                           check=True).stdout.strip()
        if os.path.isfile(os.path.join(d, "pg_ctl")):
            return d
    except (OSError, subprocess.CalledProcessError):
        pass
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/pg_ctl"),
                   key=lambda p: int(p.split("/")[4]) if p.split("/")[4].isdigit() else 0)
    if not found:
        sys.exit("no PostgreSQL server binaries (apt-get install postgresql)")
    return os.path.dirname(found[-1])


class PgCluster:
    """A cluster in a temporary directory, stopped (-m immediate) and removed on close."""

    def __init__(self):
        self.bin = pg_bindir()
        self.dir = tempfile.mkdtemp(prefix="latticeray-bench-pg-")
        self.as_postgres = os.geteuid() == 0
        if self.as_postgres:
            # initdb refuses root: the cluster belongs to Debian's postgres user.
            shutil.chown(self.dir, user="postgres")
        self.data = os.path.join(self.dir, "data")
        self.run("initdb", "-A", "trust", "-U", USER, "--no-sync", "-E", "UTF8", "-D", self.data)
        self.port = free_port()
        options = (f"-p {self.port} -k {self.dir} -c listen_addresses=127.0.0.1 "
                   "-c fsync=off -c synchronous_commit=off -c full_page_writes=off")
        self.run("pg_ctl", "-D", self.data, "-l", os.path.join(self.dir, "log"),
                 "-o", options, "-w", "start")
        self.url = f"postgres://{USER}@127.0.0.1:{self.port}/postgres"

    def run(self, program, *args):
        cmd = [os.path.join(self.bin, program), *args]
        if self.as_postgres:
            cmd = ["runuser", "-u", "postgres", "--", *cmd]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            sys.exit(f"{program} failed:\n{p.stdout[-1000:]}{p.stderr[-1000:]}")

    def close(self):
        self.run("pg_ctl", "-D", self.data, "-m", "immediate", "-w", "stop")
        shutil.rmtree(self.dir, ignore_errors=True)


class Node:
    """`latticeray serve` on the shared database and data directory; its address is the
    one it logs."""

    def __init__(self, binary, pg, data, name, lease_s, concurrent_jobs):
        env = dict(os.environ, RUST_LOG="info")
        env.pop("LATTICERAY_TOKEN", None)
        self.name = name
        self.proc = subprocess.Popen(
            [binary, "serve", "--addr", "127.0.0.1:0", "--data", data,
             "--database-url", pg.url, "--lease-s", str(lease_s), "--node-id", name,
             "--concurrent-jobs", str(concurrent_jobs)],
            env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE, text=True)
        found = queue.Queue()
        self.log = []

        def read():
            for line in self.proc.stderr:
                self.log.append(line)
                if "listening addr=" in line:
                    found.put(line.split("listening addr=", 1)[1].split()[0])

        threading.Thread(target=read, daemon=True).start()
        try:
            self.addr = found.get(timeout=30)
        except queue.Empty:
            self.kill()
            sys.exit(f"{name} did not start:\n{''.join(self.log[-20:])}")

    def kill(self):
        self.proc.kill()
        self.proc.wait()


def http(addr, method, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(f"http://{addr}{path}", data=data, method=method,
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def submit(addr, scene):
    status, body = http(addr, "POST", "/v1/jobs", scene)
    if status != 202:
        sys.exit(f"POST /v1/jobs on {addr}: {status} {body[:300]!r}")
    return json.loads(body)["id"]


def job_ids(addr, status):
    code, body = http(addr, "GET", f"/v1/jobs?status={status}")
    if code != 200:
        sys.exit(f"GET /v1/jobs on {addr}: {code} {body[:300]!r}")
    return {j["id"] for j in json.loads(body)["jobs"]}


def metrics(addr):
    code, body = http(addr, "GET", "/metrics")
    out = {}
    for line in body.decode().splitlines():
        if line and not line.startswith("#"):
            name, _, value = line.rpartition(" ")
            out[name] = float(value)
    return out


def summed(nodes, name):
    values = [metrics(n.addr).get(name) for n in nodes]
    if None in values:
        sys.exit(f"a node's /metrics has no {name}")
    return sum(values)


def wait_succeeded(addr, jobs, timeout_s=600):
    """Polls until every job in `jobs` has succeeded; returns when it saw the last one."""
    start = time.monotonic()
    while True:
        done = job_ids(addr, "succeeded")
        if jobs <= done:
            return time.monotonic()
        bad = jobs & (job_ids(addr, "failed") | job_ids(addr, "canceled"))
        if bad:
            sys.exit(f"jobs that did not succeed: {sorted(bad)}")
        if time.monotonic() - start > timeout_s:
            sys.exit(f"{len(jobs - done)} jobs unfinished after {timeout_s} s")
        time.sleep(0.02)


def small_scenes():
    def scene(volume, eye, lattice, w, h):
        return {"volume": {"synthetic": volume}, "lattice": {"kind": lattice, "density": 1.0},
                "camera": {"eye": eye, "target": [11.5, 11.5, 11.5], "up": [0, 0, 1],
                           "fov_deg": 40},
                "image": {"width": w, "height": h}, "outputs": ["color", "depth"]}
    sphere = {"kind": "sphere", "size": [24, 24, 24], "radius": 8.0}
    torus = {"kind": "torus", "size": [24, 24, 24]}
    return [scene(sphere, [40, 40, 40], "bcc", 32, 32),
            scene(sphere, [11.5, 40, 30], "fcc", 32, 32),
            scene(torus, [40, 30, 20], "cc", 32, 32),
            scene(torus, [-20, 30, 40], "bcc", 32, 32)]


def slow_scene(k):
    """A few seconds of rendering: a large antialiased torus, a different view per k."""
    return {"volume": {"synthetic": {"kind": "torus", "size": [48, 48, 48]}},
            "lattice": {"kind": "bcc", "density": 1.0},
            "camera": {"eye": [80, 60 - 10 * k, 50], "target": [23.5, 23.5, 23.5],
                       "up": [0, 0, 1], "fov_deg": 40},
            "image": {"width": 448, "height": 448, "antialias": 3},
            "outputs": ["color"]}


def throughput(args, pg, data, count):
    nodes = [Node(args.binary, pg, data, f"bench-{count}-{i}", args.lease_s,
                  args.concurrent_jobs) for i in range(count)]
    try:
        scenes = small_scenes()
        ids, lock = set(), threading.Lock()
        per_client = args.jobs // args.clients

        def client(c):
            for k in range(per_client):
                job = submit(nodes[(c + k) % count].addr, scenes[(c + k) % len(scenes)])
                with lock:
                    ids.add(job)

        threads = [threading.Thread(target=client, args=(c,)) for c in range(args.clients)]
        start = time.monotonic()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        end = wait_succeeded(nodes[0].addr, ids)
        claims = summed(nodes, "latticeray_claims_total")
        seconds = summed(nodes, "latticeray_claim_seconds_sum")
        queries = summed(nodes, "latticeray_claim_seconds_count")
        return {"jobs": len(ids), "jobs_per_s": len(ids) / (end - start),
                "claim_ms": 1e3 * seconds / queries if queries else float("nan"),
                "claims": claims}
    finally:
        for n in nodes:
            n.kill()


def recovery(args, pg, data, count):
    """Seconds from killing a node that holds running jobs until they succeeded elsewhere,
    and how many it held."""
    victim = Node(args.binary, pg, data, f"victim-{count}", args.lease_s, args.concurrent_jobs)
    others = []
    try:
        jobs = {submit(victim.addr, slow_scene(k)) for k in range(args.concurrent_jobs * 2)}
        start = time.monotonic()
        while len(job_ids(victim.addr, "running") & jobs) < args.concurrent_jobs:
            if time.monotonic() - start > 60:
                sys.exit("the victim never ran its jobs")
            time.sleep(0.02)
        # Alone, the victim is the only node that can hold them.
        running = job_ids(victim.addr, "running") & jobs
        others = [Node(args.binary, pg, data, f"rescuer-{count}-{i}", args.lease_s,
                       args.concurrent_jobs) for i in range(count - 1)]
        victim.kill()
        killed = time.monotonic()
        held = running & job_ids(others[0].addr, "running")
        if not held:
            sys.exit("the victim finished its jobs before it was killed: use slower jobs")
        end = wait_succeeded(others[0].addr, held)
        wait_succeeded(others[0].addr, jobs)
        return end - killed, len(held)
    finally:
        victim.kill()
        for n in others:
            n.kill()


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=60)
    ap.add_argument("--clients", type=int, default=6)
    ap.add_argument("--runs", type=int, default=3, help="throughput runs per node count")
    ap.add_argument("--nodes", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--lease-s", type=int, default=2)
    ap.add_argument("--concurrent-jobs", type=int, default=2)
    ap.add_argument("--binary", default=os.path.join(ROOT, "target", "release", "latticeray"))
    args = ap.parse_args()
    if not os.path.isfile(args.binary):
        sys.exit(f"no {args.binary}: cargo build --release")

    pg = PgCluster()
    data = tempfile.mkdtemp(prefix="latticeray-bench-data-")
    try:
        print(f"{args.jobs} small jobs from {args.clients} clients, --concurrent-jobs "
              f"{args.concurrent_jobs} a node, --lease-s {args.lease_s}; the nodes share "
              f"{os.cpu_count()} cores with PostgreSQL and the clients")
        print(f"{'nodes':>5s} {'jobs/s':>7s} {'claim ms':>8s} {'jobs':>6s} "
              f"{'recovery s':>10s} {'held':>4s} {'lease s':>7s}")
        for count in args.nodes:
            runs = [throughput(args, pg, data, count) for _ in range(args.runs)]
            for t in runs:
                if t["claims"] != t["jobs"]:
                    sys.exit(f"{t['claims']:.0f} claims for {t['jobs']} jobs")
            rate = statistics.median(t["jobs_per_s"] for t in runs)
            claim_ms = statistics.median(t["claim_ms"] for t in runs)
            if count < 2:
                rec = f"{'-':>10s} {'-':>4s}"
            else:
                seconds, held = recovery(args, pg, data, count)
                rec = f"{seconds:10.2f} {held:4d}"
            print(f"{count:5d} {rate:7.1f} {claim_ms:8.2f} {args.jobs:6d} {rec} "
                  f"{args.lease_s:7d}")
    finally:
        pg.close()
        shutil.rmtree(data, ignore_errors=True)


if __name__ == "__main__":
    main()
