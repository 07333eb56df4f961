//! Shared by the server tests: a small HTTP/1.1 client over TcpStream (nothing to compile
//! beyond std), a server started in-process on its own tokio runtime, and scene helpers.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use latticeray::server::{start, Config, RunningServer};
use serde_json::{json, Value};

pub struct Response {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Response {
    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.body).unwrap_or_else(|e| {
            panic!(
                "status {}: body is not JSON ({e}): {}",
                self.status,
                String::from_utf8_lossy(&self.body)
            )
        })
    }

    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }

    /// The error code of a JSON error body, checking its shape.
    pub fn error_code(&self) -> String {
        let v = self.json();
        assert!(
            v["error"]["message"]
                .as_str()
                .is_some_and(|m| !m.is_empty()),
            "error without a message: {v}"
        );
        v["error"]["code"].as_str().unwrap_or_default().to_string()
    }

    pub fn message(&self) -> String {
        self.json()["error"]["message"]
            .as_str()
            .unwrap_or_default()
            .to_string()
    }
}

fn dechunk(mut body: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let Some(line_end) = body.windows(2).position(|w| w == b"\r\n") else {
            return out;
        };
        let size_text = String::from_utf8_lossy(&body[..line_end]);
        let size = usize::from_str_radix(size_text.split(';').next().unwrap_or("").trim(), 16)
            .unwrap_or(0);
        body = &body[line_end + 2..];
        if size == 0 || body.len() < size {
            return out;
        }
        out.extend_from_slice(&body[..size]);
        body = &body[(size + 2).min(body.len())..];
    }
}

/// One request on a fresh connection (`Connection: close`), read to the end.
pub fn request(
    addr: SocketAddr,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &[u8],
) -> Response {
    send(addr, method, path, headers, body, false)
}

/// The same with the body in chunks of 4 KiB (no Content-Length).
pub fn request_chunked(addr: SocketAddr, method: &str, path: &str, body: &[u8]) -> Response {
    send(addr, method, path, &[], body, true)
}

fn send(
    addr: SocketAddr,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &[u8],
    chunked: bool,
) -> Response {
    let mut stream = TcpStream::connect(addr).expect("connect");
    stream
        .set_read_timeout(Some(Duration::from_secs(60)))
        .expect("timeout");
    let mut head = format!("{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n");
    if chunked {
        head.push_str("Transfer-Encoding: chunked\r\n");
    } else {
        head.push_str(&format!("Content-Length: {}\r\n", body.len()));
    }
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str("\r\n");
    let mut payload = Vec::new();
    if chunked {
        for chunk in body.chunks(4096) {
            payload.extend_from_slice(format!("{:x}\r\n", chunk.len()).as_bytes());
            payload.extend_from_slice(chunk);
            payload.extend_from_slice(b"\r\n");
        }
        payload.extend_from_slice(b"0\r\n\r\n");
    } else {
        payload.extend_from_slice(body);
    }
    // The server may answer (413) and close before the whole body is sent.
    let _ = stream
        .write_all(head.as_bytes())
        .and_then(|_| stream.write_all(&payload));
    let mut raw = Vec::new();
    let mut buf = [0u8; 65536];
    loop {
        match stream.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => raw.extend_from_slice(&buf[..n]),
            Err(e) if !raw.is_empty() => {
                let _ = e;
                break;
            }
            Err(e) => panic!("{method} {path}: no response: {e}"),
        }
    }
    assert!(!raw.is_empty(), "{method} {path}: no response");
    parse_response(&raw)
}

/// A response as read from the wire: status line, header fields, body (de-chunked).
pub fn parse_response(raw: &[u8]) -> Response {
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| {
            panic!(
                "no header end in {} bytes: {}",
                raw.len(),
                String::from_utf8_lossy(&raw[..raw.len().min(200)])
            )
        });
    let head = String::from_utf8_lossy(&raw[..split]).to_string();
    let mut lines = head.split("\r\n");
    let status = lines
        .next()
        .and_then(|l| l.split(' ').nth(1))
        .and_then(|s| s.parse().ok())
        .expect("status line");
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect();
    let mut body = raw[split + 4..].to_vec();
    let chunked = headers.iter().any(|(k, v)| {
        k.eq_ignore_ascii_case("transfer-encoding") && v.eq_ignore_ascii_case("chunked")
    });
    if chunked {
        body = dechunk(&body);
    }
    Response {
        status,
        headers,
        body,
    }
}

pub fn get(addr: SocketAddr, path: &str) -> Response {
    request(addr, "GET", path, &[], b"")
}

pub fn post_json(addr: SocketAddr, path: &str, body: &Value) -> Response {
    request(
        addr,
        "POST",
        path,
        &[("Content-Type", "application/json")],
        body.to_string().as_bytes(),
    )
}

/// A fresh, empty directory for one test's data.
pub fn data_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("latticeray-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("data dir");
    dir
}

/// A server in this process on 127.0.0.1:<ephemeral>, on its own runtime.
pub struct TestServer {
    pub addr: SocketAddr,
    runtime: tokio::runtime::Runtime,
    server: Option<RunningServer>,
    pub dir: PathBuf,
}

impl TestServer {
    pub fn start(name: &str, adjust: impl FnOnce(&mut Config)) -> TestServer {
        let dir = data_dir(name);
        let mut config = Config::new("127.0.0.1:0".parse().expect("addr"), dir.clone());
        adjust(&mut config);
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .expect("runtime");
        let server = runtime.block_on(start(config)).expect("server starts");
        TestServer {
            addr: server.addr(),
            runtime,
            server: Some(server),
            dir,
        }
    }
}

impl Drop for TestServer {
    fn drop(&mut self) {
        if let Some(s) = self.server.take() {
            let _ = self.runtime.block_on(s.stop());
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// A sphere of radius 8 in a 24³ box, as a synthetic description.
pub fn sphere24() -> Value {
    json!({"kind": "sphere", "size": [24, 24, 24], "radius": 8.0})
}

/// A scene on `volume` seen from `eye`, `w`×`h` pixels.
pub fn scene(volume: Value, eye: [f64; 3], w: u32, h: u32) -> Value {
    json!({
        "volume": volume,
        "lattice": {"kind": "bcc", "density": 1.0},
        "camera": {"eye": eye, "target": [11.5, 11.5, 11.5], "up": [0, 0, 1], "fov_deg": 40},
        "image": {"width": w, "height": h},
        "outputs": ["color", "depth"]
    })
}

/// Submits a scene; returns the job id (asserting 202 and the Location header).
pub fn submit(addr: SocketAddr, scene: &Value) -> String {
    let r = post_json(addr, "/v1/jobs", scene);
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let v = r.json();
    let id = v["id"].as_str().expect("id").to_string();
    assert_eq!(v["status"], "queued");
    assert_eq!(
        r.header("location"),
        Some(format!("/v1/jobs/{id}").as_str())
    );
    id
}

/// Polls a job until `done(status)`; returns its last view.
pub fn wait_for(addr: SocketAddr, id: &str, done: impl Fn(&str) -> bool) -> Value {
    let start = Instant::now();
    loop {
        let r = get(addr, &format!("/v1/jobs/{id}"));
        assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
        let v = r.json();
        let status = v["status"].as_str().unwrap_or_default().to_string();
        let p = v["progress"].as_f64().expect("progress");
        assert!((0.0..=1.0).contains(&p), "progress {p}");
        if done(&status) {
            return v;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "job {id} still {status}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

pub fn wait_finished(addr: SocketAddr, id: &str) -> Value {
    wait_for(addr, id, |s| {
        matches!(s, "succeeded" | "failed" | "canceled")
    })
}

/// `latticeray serve` as a child process on 127.0.0.1:<ephemeral>, its stderr (the log)
/// collected, optionally under `ulimit -n`; killed when dropped.
pub struct ServeProcess {
    pub addr: SocketAddr,
    child: std::process::Child,
    log: std::sync::Arc<std::sync::Mutex<Vec<String>>>,
    pub dir: PathBuf,
    /// Whether `dir` is this process's own, removed when it is dropped.
    owns_dir: bool,
}

impl ServeProcess {
    pub fn start(name: &str, open_files: Option<u32>, args: &[&str]) -> ServeProcess {
        let dir = data_dir(name);
        let mut flags: Vec<std::ffi::OsString> = vec!["--addr".into(), "127.0.0.1:0".into()];
        flags.extend(["--data".into(), dir.clone().into_os_string()]);
        flags.extend(args.iter().map(|a| a.into()));
        Self::spawn(dir, open_files, &flags, &[])
    }

    /// One node of several on a data directory they share (`--data dir`): the directory is
    /// the caller's and stays when this process ends.
    pub fn start_shared(dir: &std::path::Path, args: &[&str]) -> ServeProcess {
        let mut flags: Vec<std::ffi::OsString> = vec!["--addr".into(), "127.0.0.1:0".into()];
        flags.extend(["--data".into(), dir.as_os_str().to_owned()]);
        flags.extend(args.iter().map(|a| a.into()));
        let mut node = Self::spawn(dir.to_path_buf(), None, &flags, &[]);
        node.owns_dir = false;
        node
    }

    /// The same with the address and the data directory from the environment
    /// (`LATTICERAY_ADDR`, `LATTICERAY_DATA`) and `env` besides.
    pub fn start_from_env(name: &str, env: &[(&str, &str)]) -> ServeProcess {
        let dir = data_dir(name);
        let data = dir.display().to_string();
        let mut vars = vec![
            ("LATTICERAY_ADDR", "127.0.0.1:0"),
            ("LATTICERAY_DATA", &data),
        ];
        vars.extend_from_slice(env);
        Self::spawn(dir.clone(), None, &[], &vars)
    }

    fn spawn(
        dir: PathBuf,
        open_files: Option<u32>,
        flags: &[std::ffi::OsString],
        env: &[(&str, &str)],
    ) -> ServeProcess {
        use std::io::BufRead;
        let limit = open_files.map_or(String::new(), |n| format!("ulimit -n {n} && "));
        let mut child = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!(r#"{limit}exec "$0" serve "$@""#))
            .arg(env!("CARGO_BIN_EXE_latticeray"))
            .args(flags)
            // A database in the caller's environment would turn every node into one of its
            // cluster; tests that want one say so.
            .env_remove("LATTICERAY_DATABASE_URL")
            .envs(env.iter().copied())
            .env_remove("LATTICERAY_TOKEN")
            .env("RUST_LOG", "info")
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("latticeray serve starts");
        let stderr = child.stderr.take().expect("stderr");
        let log = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let (tx, rx) = std::sync::mpsc::channel();
        let lines = log.clone();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stderr).lines() {
                let Ok(line) = line else { break };
                // The text log says `listening addr=…`, the JSON log `"addr":"…"`.
                for key in ["listening addr=", "\"addr\":\""] {
                    if let Some(at) = line.find(key) {
                        let rest = &line[at + key.len()..];
                        let addr = rest.split([' ', '"']).next().unwrap_or_default();
                        let _ = tx.send(addr.to_string());
                    }
                }
                lines.lock().unwrap_or_else(|e| e.into_inner()).push(line);
            }
        });
        let addr = rx
            .recv_timeout(Duration::from_secs(30))
            .expect("the server logs the address it listens on")
            .parse()
            .expect("a socket address");
        ServeProcess {
            addr,
            child,
            log,
            dir,
            owns_dir: true,
        }
    }

    /// Kills the process with SIGKILL, as a crash of its machine would, and reaps it.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// The log lines so far.
    pub fn log(&self) -> Vec<String> {
        self.log.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// The process's peak resident memory (VmHWM), in KiB.
    pub fn peak_rss_kib(&self) -> u64 {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id()))
            .expect("/proc status");
        status
            .lines()
            .find_map(|l| l.strip_prefix("VmHWM:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
            .expect("VmHWM")
    }
}

impl Drop for ServeProcess {
    fn drop(&mut self) {
        let exited = self.child.try_wait().ok().flatten();
        self.kill();
        // A failing test shows what the server said last, and whether it had died.
        if std::thread::panicking() {
            let log = self.log();
            let state = exited.map_or("running".to_string(), |s| format!("exited, {s}"));
            eprintln!(
                "--- the server on {} ({state}), its last log lines:",
                self.addr
            );
            for line in &log[log.len().saturating_sub(20)..] {
                eprintln!("{line}");
            }
        }
        if self.owns_dir {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}
