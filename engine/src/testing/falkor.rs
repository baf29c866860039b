//! A real FalkorDB server for tests and benchmarks (not a fake): the
//! `redis-server` and module that `setup-falkordb.sh` fetched, on a free
//! loopback port, with no persistence, stopped when dropped.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Where `setup-falkordb.sh` put the binaries.
pub fn falkordb_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("TUTOR_FALKORDB_DIR") {
        return PathBuf::from(d).join("bin");
    }
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(std::env::var_os("HOME").unwrap_or_default()).join(".cache")
        });
    cache.join("tutor/falkordb/bin")
}

#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    #[error("{0} is missing: run ./setup-falkordb.sh (./setup.sh runs it)")]
    Missing(PathBuf),
    #[error("starting {path}: {source}")]
    Spawn {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("FalkorDB on port {port} did not start (waited up to {secs} s); its log ends: {log}")]
    NoAnswer { port: u16, secs: u64, log: String },
}

pub struct FalkorServer {
    pub port: u16,
    child: Child,
    _dir: super::Scratch,
}

impl FalkorServer {
    pub fn start() -> Result<Self, ServerError> {
        let bin = falkordb_dir();
        let server = bin.join("redis-server");
        let module = bin.join("falkordb.so");
        for p in [&server, &module] {
            if !p.exists() {
                return Err(ServerError::Missing(p.clone()));
            }
        }
        let dir = super::Scratch::new("falkordb");
        // A port the kernel just handed out and took back: free unless
        // another process takes it in between (then the start is retried).
        for _ in 0..5 {
            let port = std::net::TcpListener::bind("127.0.0.1:0")
                .and_then(|l| l.local_addr())
                .map(|a| a.port())
                .map_err(|source| ServerError::Spawn {
                    path: server.clone(),
                    source,
                })?;
            let log = dir.join(format!("server-{port}.log"));
            let mut child = Command::new(&server)
                .args(["--port", &port.to_string(), "--bind", "127.0.0.1"])
                .args([
                    "--save",
                    "",
                    "--appendonly",
                    "no",
                    "--protected-mode",
                    "yes",
                ])
                .arg("--dir")
                .arg(dir.path())
                .arg("--logfile")
                .arg(&log)
                .arg("--loadmodule")
                .arg(&module)
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .map_err(|source| ServerError::Spawn {
                    path: server.clone(),
                    source,
                })?;
            let t = Instant::now();
            while t.elapsed() < Duration::from_secs(20) {
                if let Ok(Some(_)) = child.try_wait() {
                    break;
                }
                let ok = redis::Client::open(format!("redis://127.0.0.1:{port}/"))
                    .and_then(|c| c.get_connection_with_timeout(Duration::from_millis(200)))
                    .and_then(|mut c| redis::cmd("PING").query::<String>(&mut c))
                    .is_ok();
                if ok {
                    return Ok(FalkorServer {
                        port,
                        child,
                        _dir: dir,
                    });
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = child.kill();
            let _ = child.wait();
            let text = std::fs::read_to_string(&log).unwrap_or_default();
            if !text.contains("Address already in use") {
                return Err(ServerError::NoAnswer {
                    port,
                    secs: 20,
                    log: text.lines().rev().take(5).collect::<Vec<_>>().join(" / "),
                });
            }
        }
        Err(ServerError::NoAnswer {
            port: 0,
            secs: 20,
            log: "no free port after 5 tries".into(),
        })
    }

    /// `falkordb://127.0.0.1:PORT/GRAPH`.
    pub fn url(&self, graph: &str) -> String {
        format!("falkordb://127.0.0.1:{}/{graph}", self.port)
    }

    /// Stop the server now, as a lost connection would look to a client.
    pub fn stop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for FalkorServer {
    fn drop(&mut self) {
        self.stop();
    }
}
