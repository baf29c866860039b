//! A private YARP network for the tests that drive real YARP (yarp.rs,
//! contracts.rs): the name server and the peers a test starts, all inside a
//! network namespace of the test binary's own (YARP also tries multicast).

use super::robot::wait_until;
use super::{scratch, stderr, Scratch};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// Re-run this test binary's `netns_` tests inside a network namespace that
/// has only loopback, and check that `passed` of them passed. Skipped (with a
/// note) when `TUTOR_SKIP_YARP` is set.
pub fn run_netns_tests(passed: usize) {
    if std::env::var_os("TUTOR_SKIP_YARP").is_some() {
        eprintln!("TUTOR_SKIP_YARP is set: the YARP tests are skipped");
        return;
    }
    yarp_bin("yarpserver");
    let exe = std::env::current_exe().unwrap();
    let o = Command::new("unshare")
        .args([
            "-n",
            "--",
            "sh",
            "-c",
            "ip link set lo up && exec \"$0\" --ignored --test-threads 1 netns_",
        ])
        .arg(&exe)
        .env("TUTOR_IN_NETNS", "1")
        .output()
        .expect("unshare runs (util-linux; needs root or user namespaces)");
    let out = String::from_utf8_lossy(&o.stdout);
    println!("{out}");
    assert!(
        o.status.success(),
        "the YARP tests failed:\n{out}\n{}",
        stderr(&o)
    );
    assert!(out.contains(&format!("{passed} passed")), "{out}");
}

pub fn yarp_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("TUTOR_YARP_DIR") {
        return PathBuf::from(d).join("bin");
    }
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(std::env::var_os("HOME").unwrap()).join(".cache"));
    cache.join("tutor/yarp/bin")
}

pub fn yarp_bin(name: &str) -> PathBuf {
    let p = yarp_dir().join(name);
    assert!(
        p.exists(),
        "{} is missing: run ./setup-yarp.sh (./setup.sh runs it)",
        p.display()
    );
    p
}

/// A private YARP network: its name server and the peers a test starts.
pub struct Yarp {
    pub conf: Scratch,
    server: Option<Child>,
    peers: Vec<(String, Child)>,
}

impl Yarp {
    pub fn start(name: &str) -> Self {
        assert!(
            std::env::var_os("TUTOR_IN_NETNS").is_some(),
            "YARP tests run only inside the private network namespace"
        );
        let conf = scratch(&format!("yarpconf-{name}"));
        let o = Command::new(yarp_bin("yarp"))
            .args(["conf", "127.0.0.1", "10000"])
            .env("YARP_CONFIG_HOME", &conf)
            .output()
            .unwrap();
        assert!(o.status.success(), "yarp conf: {}", stderr(&o));
        let mut y = Yarp {
            conf,
            server: None,
            peers: vec![],
        };
        y.start_server();
        y
    }

    pub fn cmd(&self, bin: &str) -> Command {
        let mut c = Command::new(yarp_bin(bin));
        c.env("YARP_CONFIG_HOME", &self.conf);
        c
    }

    pub fn start_server(&mut self) {
        let log = std::fs::File::create(self.conf.join("yarpserver.log")).unwrap();
        let child = self
            .cmd("yarpserver")
            .args(["--ip", "127.0.0.1", "--socket", "10000"])
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .unwrap();
        self.server = Some(child);
        let ns = tutor_yarp::NameServer::new("127.0.0.1:10000");
        wait_until("yarpserver", Duration::from_secs(10), || ns.list().is_ok());
    }

    pub fn kill_server(&mut self) {
        if let Some(mut c) = self.server.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    /// Until the port is registered and accepts connections.
    pub fn wait_port(&self, port: &str) {
        let ns = tutor_yarp::NameServer::new("127.0.0.1:10000");
        wait_until(port, Duration::from_secs(10), || {
            ns.query(port)
                .ok()
                .and_then(|r| r.addr().ok())
                .is_some_and(|a| std::net::TcpStream::connect(a).is_ok())
        });
    }

    /// `yarp rpcserver --echo PORT`: answers each command with itself.
    pub fn echo(&mut self, port: &str) {
        let log = std::fs::File::create(self.log_path(port)).unwrap();
        let c = self
            .cmd("yarp")
            .args(["rpcserver", "--echo", port])
            .stdin(Stdio::null())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .unwrap();
        self.peers.push((port.into(), c));
        self.wait_port(port);
    }

    /// `yarp read PORT`: prints each Bottle it receives.
    pub fn read(&mut self, port: &str) -> PathBuf {
        let path = self.log_path(port);
        let log = std::fs::File::create(&path).unwrap();
        let c = self
            .cmd("yarp")
            .args(["read", port])
            .stdout(log)
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        self.peers.push((port.into(), c));
        self.wait_port(port);
        path
    }

    pub fn kill_peer(&mut self, port: &str) {
        let i = self.peers.iter().position(|(p, _)| p == port).unwrap();
        let (_, mut c) = self.peers.remove(i);
        let _ = c.kill();
        let _ = c.wait();
    }

    pub fn log_path(&self, port: &str) -> PathBuf {
        self.conf.join(format!("{}.log", port.replace('/', "_")))
    }
}

impl Drop for Yarp {
    fn drop(&mut self) {
        for (_, c) in &mut self.peers {
            let _ = c.kill();
            let _ = c.wait();
        }
        self.kill_server();
    }
}
