//! A throw-away PostgreSQL cluster per test: `initdb` into a temporary directory, started by
//! `pg_ctl` on a free local port with its socket in that directory, stopped and removed
//! when dropped. initdb refuses to run as root, so as root the cluster belongs to the
//! `postgres` user (Debian's package creates it) and its binaries run under `runuser`.
//! A cluster that cannot start is a failure where PostgreSQL is installed or CI is set
//! (`.ci/run` installs it); only on a machine without it is the test skipped, with a line
//! on stderr.

use std::net::TcpListener;
use std::path::PathBuf;
use std::process::{Command, Output};

/// The role initdb creates as the superuser; tests connect as it without a password.
pub const USER: &str = "latticeray";

/// How many ports are tried when another process takes the free one first.
const START_ATTEMPTS: u32 = 3;

pub struct PgCluster {
    dir: PathBuf,
    bin: PathBuf,
    /// Run the binaries as `postgres` (this process is root).
    as_postgres: bool,
    pub port: u16,
    running: bool,
}

pub fn in_ci() -> bool {
    std::env::var_os("CI").is_some_and(|v| !v.is_empty())
}

/// The directory of the server binaries: `pg_config --bindir` when it holds `pg_ctl`, else
/// the newest /usr/lib/postgresql/<version>/bin (Debian keeps them off PATH).
pub fn bindir() -> Option<PathBuf> {
    let from_pg_config = Command::new("pg_config")
        .arg("--bindir")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()))
        .filter(|dir| dir.join("pg_ctl").is_file() && dir.join("initdb").is_file());
    from_pg_config.or_else(|| {
        let mut versions: Vec<(u32, PathBuf)> = std::fs::read_dir("/usr/lib/postgresql")
            .ok()?
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let version = e.file_name().to_str()?.parse::<u32>().ok()?;
                let bin = e.path().join("bin");
                bin.join("pg_ctl").is_file().then_some((version, bin))
            })
            .collect();
        versions.sort();
        versions.pop().map(|(_, bin)| bin)
    })
}

fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() == 0 }
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port()
}

fn describe(what: &str, output: &Output) -> String {
    format!(
        "{what} exited with {}: {}{}",
        output.status,
        String::from_utf8_lossy(&output.stdout).trim(),
        String::from_utf8_lossy(&output.stderr).trim()
    )
}

impl PgCluster {
    /// A running cluster for the test `name`; None after a line on stderr when PostgreSQL
    /// is not installed and CI is not set. Panics with the reason when it is installed (or
    /// CI is set) and does not start.
    pub fn start(name: &str) -> Option<PgCluster> {
        match Self::try_start(name) {
            Ok(cluster) => Some(cluster),
            Err(reason) if in_ci() || bindir().is_some() => {
                panic!("PostgreSQL is installed or CI is set, but it cannot start for {name}: {reason}")
            }
            Err(reason) => {
                eprintln!("{name}: skipped, PostgreSQL cannot start: {reason}");
                None
            }
        }
    }

    fn try_start(name: &str) -> Result<PgCluster, String> {
        let bin = bindir().ok_or(
            "no pg_ctl from `pg_config --bindir` or in /usr/lib/postgresql/*/bin \
             (apt-get install postgresql)",
        )?;
        let dir = std::env::temp_dir().join(format!("latticeray-pg-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let mut cluster = PgCluster {
            dir,
            bin,
            as_postgres: is_root(),
            port: 0,
            running: false,
        };
        if cluster.as_postgres {
            let chown = Command::new("chown")
                .args(["-R", "postgres:"])
                .arg(&cluster.dir)
                .output()
                .map_err(|e| format!("chown: {e}"))?;
            if !chown.status.success() {
                return Err(describe(
                    "chown to the postgres user (root cannot run initdb)",
                    &chown,
                ));
            }
        }
        let data = cluster.data();
        let initdb = cluster
            .run("initdb")
            .args(["-A", "trust", "-U", USER, "--no-sync", "-E", "UTF8", "-D"])
            .arg(&data)
            .output()
            .map_err(|e| format!("initdb: {e}"))?;
        if !initdb.status.success() {
            return Err(describe("initdb", &initdb));
        }
        let mut last = String::new();
        for _ in 0..START_ATTEMPTS {
            let port = free_port();
            match cluster.pg_ctl_start(port) {
                Ok(()) => {
                    cluster.port = port;
                    cluster.running = true;
                    return Ok(cluster);
                }
                Err(e) => last = e,
            }
        }
        Err(last)
    }

    fn data(&self) -> PathBuf {
        self.dir.join("data")
    }

    fn log_path(&self) -> PathBuf {
        self.dir.join("postgres.log")
    }

    /// One of the cluster's binaries, as the user that owns the cluster.
    fn run(&self, program: &str) -> Command {
        let path = self.bin.join(program);
        if self.as_postgres {
            let mut c = Command::new("runuser");
            c.args(["-u", "postgres", "--"]).arg(path);
            c
        } else {
            Command::new(path)
        }
    }

    fn pg_ctl_start(&self, port: u16) -> Result<(), String> {
        let options = format!(
            "-p {port} -k {} -c listen_addresses=127.0.0.1 -c fsync=off \
             -c synchronous_commit=off -c full_page_writes=off",
            self.dir.display()
        );
        let start = self
            .run("pg_ctl")
            .arg("-D")
            .arg(self.data())
            .arg("-l")
            .arg(self.log_path())
            .args(["-o", &options, "-w", "-t", "30", "start"])
            .output()
            .map_err(|e| format!("pg_ctl: {e}"))?;
        if start.status.success() {
            return Ok(());
        }
        let log = std::fs::read_to_string(self.log_path()).unwrap_or_default();
        let tail: Vec<&str> = log.lines().rev().take(5).collect();
        Err(format!(
            "{}; log: {}",
            describe(&format!("pg_ctl start on port {port}"), &start),
            tail.into_iter().rev().collect::<Vec<_>>().join(" | ")
        ))
    }

    /// `postgres://latticeray@127.0.0.1:PORT/postgres`: the superuser on the default
    /// database, over TCP.
    pub fn url(&self) -> String {
        format!("postgres://{USER}@127.0.0.1:{}/postgres", self.port)
    }

    /// The rows of `sql` run by psql on the default database, one line a row, columns
    /// separated by `|`.
    pub fn query(&self, sql: &str) -> String {
        let out = Command::new(self.bin.join("psql"))
            .args([
                "-X",
                "-A",
                "-t",
                "-v",
                "ON_ERROR_STOP=1",
                "-d",
                &self.url(),
                "-c",
                sql,
            ])
            .output()
            .expect("psql runs");
        assert!(
            out.status.success(),
            "{}",
            describe(&format!("psql -c {sql:?}"), &out)
        );
        String::from_utf8_lossy(&out.stdout).trim().to_string()
    }

    /// Stops the cluster at once, as a crash would (`-m immediate`).
    pub fn stop(&mut self) {
        if !self.running {
            return;
        }
        self.running = false;
        let stop = self
            .run("pg_ctl")
            .arg("-D")
            .arg(self.data())
            .args(["-m", "immediate", "-w", "stop"])
            .output();
        if let Ok(out) = stop.as_ref() {
            if !out.status.success() {
                eprintln!("{}", describe("pg_ctl stop", out));
            }
        }
    }
}

impl Drop for PgCluster {
    fn drop(&mut self) {
        self.stop();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}
