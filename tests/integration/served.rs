//! A `comeback` process under test: the built binary, started with its
//! console on a free port, its stdout read line by line (the console link,
//! then the summary), its API asked over plain HTTP/1.1 on 127.0.0.1, and
//! Ctrl-C (SIGINT, through `kill`) to stop it.
//!
//! The binary is `target/<profile>/comeback`, next to this test's own
//! `deps/` folder: `cargo test --workspace` builds it first (the backend's
//! CLI tests need it). `COMEBACK_BIN` names another one. A binary older
//! than the sources it is built from is refused with a message saying how
//! to rebuild, so a test never runs yesterday's controller.

use super::support::repo;
use serde_json::Value;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{self, Receiver};
use std::time::{Duration, Instant, SystemTime};

/// The token the tests give the console.
const TOKEN: &str = "hil-test-token-0123";

/// Newest modification time of any file under `dir`.
fn newest(dir: &Path) -> Option<SystemTime> {
    let mut best = None;
    for entry in std::fs::read_dir(dir).ok()?.flatten() {
        let path = entry.path();
        let t = if path.is_dir() {
            newest(&path)
        } else {
            entry.metadata().ok().and_then(|m| m.modified().ok())
        };
        best = best.max(t);
    }
    best
}

/// The `comeback` binary to run, checked to be newer than its sources.
pub fn comeback_bin() -> PathBuf {
    if let Some(p) = std::env::var_os("COMEBACK_BIN") {
        return PathBuf::from(p);
    }
    let exe = std::env::current_exe().expect("the test binary's path");
    let profile_dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>/deps/<test>");
    let bin = profile_dir.join("comeback");
    let built = std::fs::metadata(&bin)
        .and_then(|m| m.modified())
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e}; `cargo test --workspace` builds it (or `cargo build -p backend`, or set COMEBACK_BIN)",
                bin.display()
            )
        });
    for src in [
        "rover/src",
        "backend/src",
        "web",
        "rover/Cargo.toml",
        "backend/Cargo.toml",
    ] {
        let path = repo(src);
        let changed = if path.is_dir() {
            newest(&path)
        } else {
            std::fs::metadata(&path).and_then(|m| m.modified()).ok()
        };
        if changed.is_some_and(|c| c > built) {
            panic!(
                "{} is older than {src}: rebuild it (`cargo test --workspace` does, or `cargo build -p backend`)",
                bin.display()
            );
        }
    }
    bin
}

/// A running `comeback`.
#[derive(Debug)]
pub struct Served {
    child: Child,
    pub addr: String,
    lines: Receiver<String>,
    pub stderr_path: PathBuf,
}

/// An HTTP answer: status and the body as JSON (Null when it is not).
#[derive(Debug, Clone)]
pub struct Answer {
    pub status: u16,
    pub body: Value,
}

impl Served {
    /// Starts `comeback <args> --bind 127.0.0.1:0 --token ...` in the
    /// repository root, stderr into `<dir>/comeback.stderr`, and waits for
    /// its console link.
    pub fn start(args: &[String], dir: &Path) -> Self {
        let stderr_path = dir.join("comeback.stderr");
        let stderr = std::fs::File::create(&stderr_path).expect("stderr file");
        let mut child = Command::new(comeback_bin())
            .args(args)
            .args(["--bind", "127.0.0.1:0", "--token", TOKEN])
            .current_dir(repo(""))
            // Whatever the run writes stays in the test's folder.
            .env("COMEBACK_DATA_DIR", dir.join("data"))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::from(stderr))
            .spawn()
            .expect("comeback starts");
        let stdout = child.stdout.take().expect("piped stdout");
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                match line {
                    Ok(l) => {
                        if tx.send(l).is_err() {
                            return;
                        }
                    }
                    Err(_) => return,
                }
            }
        });
        let mut served = Self {
            child,
            addr: String::new(),
            lines,
            stderr_path,
        };
        let line = served
            .next_line(Duration::from_secs(30))
            .unwrap_or_else(|| panic!("no console link; stderr:\n{}", served.stderr()));
        let addr = line
            .strip_prefix("console: http://")
            .and_then(|rest| rest.split('/').next())
            .unwrap_or_else(|| panic!("not a console link: {line:?}"));
        served.addr = addr.to_string();
        served
    }

    /// The next stdout line, if one comes within `wait`.
    pub fn next_line(&self, wait: Duration) -> Option<String> {
        self.lines.recv_timeout(wait).ok()
    }

    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.stderr_path).unwrap_or_default()
    }

    /// Whether the process is still running.
    pub fn alive(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    fn request(&self, method: &str, path: &str) -> Answer {
        let mut s = TcpStream::connect(&self.addr).expect("connect to the console");
        s.set_read_timeout(Some(Duration::from_secs(10)))
            .expect("timeout");
        write!(
            s,
            "{method} {path} HTTP/1.1\r\nHost: {}\r\nAuthorization: Bearer {TOKEN}\r\nContent-Length: 0\r\nConnection: close\r\n\r\n",
            self.addr
        )
        .expect("send the request");
        let mut raw = Vec::new();
        s.read_to_end(&mut raw).expect("read the answer");
        let text = String::from_utf8_lossy(&raw);
        let (head, body) = text
            .split_once("\r\n\r\n")
            .unwrap_or_else(|| panic!("{method} {path}: no header end in {text:?}"));
        let status = head
            .split_whitespace()
            .nth(1)
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("{method} {path}: no status in {head:?}"));
        let body = if head
            .to_ascii_lowercase()
            .contains("transfer-encoding: chunked")
        {
            dechunk(body)
        } else {
            body.to_string()
        };
        Answer {
            status,
            body: serde_json::from_str(&body).unwrap_or(Value::Null),
        }
    }

    pub fn get(&self, path: &str) -> Answer {
        self.request("GET", path)
    }

    pub fn post(&self, path: &str) -> Answer {
        self.request("POST", path)
    }

    /// `/api/config` once the mission has configured itself.
    pub fn config(&self) -> Value {
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            let a = self.get("/api/config");
            if a.status == 200 {
                return a.body;
            }
            assert!(
                Instant::now() < deadline,
                "timed out waiting for /api/config: still {}: {}; stderr:\n{}",
                a.status,
                a.body,
                self.stderr()
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Ctrl-C, then waits for the exit (SIGKILL after 20 s).
    pub fn stop(mut self) -> ExitStatus {
        let pid = self.child.id().to_string();
        let _ = Command::new("kill").args(["-INT", &pid]).status();
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            if let Ok(Some(status)) = self.child.try_wait() {
                return status;
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                return self.child.wait().expect("killed comeback exits");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        // A test that failed half-way leaves nothing running.
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// A chunked body, joined.
fn dechunk(body: &str) -> String {
    let mut out = String::new();
    let mut rest = body;
    while let Some((size, after)) = rest.split_once("\r\n") {
        let Ok(n) = usize::from_str_radix(size.trim(), 16) else {
            break;
        };
        if n == 0 || after.len() < n {
            break;
        }
        out.push_str(&after[..n]);
        rest = after[n..].trim_start_matches("\r\n");
    }
    out
}
