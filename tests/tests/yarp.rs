//! The YARP driver against a real YARP (built by ./setup-yarp.sh) inside a
//! private network namespace: `yarp rpcserver --echo` stands in for iCub's
//! modules and `yarp read` for iSpeak.

mod common;

use common::robot::*;
use common::*;
use serde_json::Value;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tutor_engine::robot::{
    Action, Backoff, Expression, Gaze, LinkState, RobotDriver, RobotReport, Supervised,
};

// ------------------------------------------------------------------ YARP

fn yarp_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("TUTOR_YARP_DIR") {
        return PathBuf::from(d).join("bin");
    }
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(std::env::var_os("HOME").unwrap()).join(".cache"));
    cache.join("tutor/yarp/bin")
}

fn yarp_bin(name: &str) -> PathBuf {
    let p = yarp_dir().join(name);
    assert!(
        p.exists(),
        "{} is missing: run ./setup-yarp.sh (./setup.sh runs it)",
        p.display()
    );
    p
}

/// A private YARP network: its name server and the peers a test starts.
struct Yarp {
    conf: PathBuf,
    server: Option<Child>,
    peers: Vec<(String, Child)>,
}

impl Yarp {
    fn start(name: &str) -> Self {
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

    fn cmd(&self, bin: &str) -> Command {
        let mut c = Command::new(yarp_bin(bin));
        c.env("YARP_CONFIG_HOME", &self.conf);
        c
    }

    fn start_server(&mut self) {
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

    fn kill_server(&mut self) {
        if let Some(mut c) = self.server.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    /// Until the port is registered and accepts connections.
    fn wait_port(&self, port: &str) {
        let ns = tutor_yarp::NameServer::new("127.0.0.1:10000");
        wait_until(port, Duration::from_secs(10), || {
            ns.query(port)
                .ok()
                .and_then(|r| r.addr().ok())
                .is_some_and(|a| std::net::TcpStream::connect(a).is_ok())
        });
    }

    /// `yarp rpcserver --echo PORT`: answers each command with itself.
    fn echo(&mut self, port: &str) {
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
    fn read(&mut self, port: &str) -> PathBuf {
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

    fn kill_peer(&mut self, port: &str) {
        let i = self.peers.iter().position(|(p, _)| p == port).unwrap();
        let (_, mut c) = self.peers.remove(i);
        let _ = c.kill();
        let _ = c.wait();
    }

    fn log_path(&self, port: &str) -> PathBuf {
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

/// YARP also tries multicast: every YARP process of these tests runs in a
/// network namespace of its own that has only loopback. This test re-runs
/// this binary's `netns_` tests inside one.
#[test]
fn yarp_tests_run_in_a_private_network_namespace() {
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
    assert!(out.contains("3 passed"), "{out}");
}

const PARTS: [&str; 5] = ["torso", "left_arm", "right_arm", "left_leg", "right_leg"];

fn numbers(s: &str) -> Vec<f64> {
    s.split(|c: char| c.is_whitespace() || c == '(' || c == ')')
        .filter_map(|w| w.parse().ok())
        .collect()
}

#[test]
#[ignore = "run inside the network namespace by yarp_tests_run_in_a_private_network_namespace"]
fn netns_a_session_drives_the_icub_ports() {
    let mut y = Yarp::start("session");
    y.echo("/icub/face/emotions/in");
    y.echo("/iKinGazeCtrl/rpc");
    for p in PARTS {
        y.echo(&format!("/ctpservice/{p}/rpc"));
    }
    let speech = y.read("/iSpeak");
    let home = scratch("yarp-session");
    for carrier in ["text", "tcp"] {
        let o = fake_session(
            &home,
            &[
                "--robot",
                "yarp",
                "--speak",
                "robot",
                "--yarp-carrier",
                carrier,
            ],
            &[("YARP_CONFIG_HOME", &y.conf)],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let ev = events(&o);
        let skipped: Vec<&Value> = ev
            .iter()
            .filter(|e| e["event"] == "robot_skipped" || e["event"] == "robot_refused")
            .collect();
        assert!(skipped.is_empty(), "{carrier}: {skipped:?}");
        let sent: Vec<&Value> = ev
            .iter()
            .filter(|e| e["event"] == "robot")
            .flat_map(|e| e["sent"].as_array().unwrap())
            .collect();
        // Every rpc was answered by the echo server with the command itself.
        for s in sent.iter().filter(|s| !s["reply"].is_null()) {
            let (c, r) = (s["command"].as_str().unwrap(), s["reply"].as_str().unwrap());
            assert_eq!(numbers(c), numbers(r), "{carrier}: {s}");
            assert_eq!(
                c.split_whitespace().next(),
                r.split_whitespace().next(),
                "{carrier}: {s}"
            );
        }
        let to = |port: &str| {
            sent.iter()
                .filter(|s| s["target"] == port)
                .map(|s| s["command"].as_str().unwrap().to_string())
                .collect::<Vec<_>>()
        };
        assert!(to("/icub/face/emotions/in").contains(&"set all hap".to_string()));
        assert!(to("/iKinGazeCtrl/rpc")
            .iter()
            .any(|c| c.starts_with("look ang (abs") && numbers(c) == [0.0, -25.0, 3.0]));
        // The tree pose, as its file gives it, then the home posture.
        let leg = to("/ctpservice/left_leg/rpc");
        assert!(
            leg.iter().any(|c| c.starts_with("ctpq time 3.0 off 0 pos")
                && numbers(c) == [3.0, 0.0, 35.0, 60.0, 40.0, -110.0, 0.0, 0.0]),
            "{leg:?}"
        );
        assert_eq!(
            to("/ctpservice/torso/rpc").len(),
            4,
            "home, tree, home, home"
        );
    }
    // What iSpeak received, as `yarp read` printed it.
    wait_until("yarp read", Duration::from_secs(5), || {
        std::fs::read_to_string(&speech)
            .unwrap_or_default()
            .matches("Goodbye Ada, see you soon!")
            .count()
            == 2
    });
    let heard = std::fs::read_to_string(&speech).unwrap();
    assert!(heard.contains("\"Let us try the tree pose.\""), "{heard}");
    assert!(
        heard.contains("join your hands above your head."),
        "{heard}"
    );
}

fn yarp_driver() -> Supervised {
    let cfg = tutor_models::robot::yarp::YarpConfig {
        nameserver: "127.0.0.1:10000".into(),
        ..Default::default()
    };
    let t = tutor_models::robot::yarp::YarpTransport::new(cfg).unwrap();
    let fast = Backoff {
        first: Duration::from_millis(100),
        max: Duration::from_millis(400),
        check_every: Duration::from_millis(200),
    };
    Supervised::start("yarp", t.describe(), t, fast)
}

fn flush_until(
    d: &mut Supervised,
    what: &str,
    mut f: impl FnMut(&[RobotReport]) -> bool,
) -> Vec<RobotReport> {
    let mut all = vec![];
    let t0 = Instant::now();
    loop {
        all.extend(d.flush(Duration::from_secs(2)));
        if f(&all) {
            return all;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(15),
            "timed out waiting for {what}: {all:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
#[ignore = "run inside the network namespace by yarp_tests_run_in_a_private_network_namespace"]
fn netns_the_link_survives_a_name_server_restart() {
    let mut y = Yarp::start("restart");
    y.echo("/icub/face/emotions/in");
    let mut d = yarp_driver();
    d.act(face(Expression::Happy));
    let r = flush_until(&mut d, "the first action", |r| {
        r.iter().any(|r| matches!(r, RobotReport::Done { .. }))
    });
    assert_eq!(d.link(), LinkState::Connected, "{r:?}");
    let ns = tutor_yarp::NameServer::new("127.0.0.1:10000");
    assert!(ns.query("/tutor/face:o").is_ok(), "our port is registered");

    y.kill_server();
    flush_until(&mut d, "the loss to be noticed", |r| {
        r.iter().any(|r| {
            matches!(
                r,
                RobotReport::Link {
                    link: LinkState::Retrying { .. }
                }
            )
        })
    });
    // The session goes on meanwhile: the established connection still works or
    // the action is kept for later; nothing blocks.
    let t0 = Instant::now();
    d.act(face(Expression::Sad));
    assert!(t0.elapsed() < Duration::from_millis(50));

    y.start_server();
    flush_until(&mut d, "the link to come back", |r| {
        r.iter().any(|r| {
            matches!(
                r,
                RobotReport::Link {
                    link: LinkState::Connected
                }
            )
        })
    });
    // Our port is registered again with the new name server.
    assert!(ns.query("/tutor/face:o").is_ok(), "re-registered");
    d.act(face(Expression::Shy));
    let r = flush_until(&mut d, "an action after the restart", |r| {
        r.iter().any(
            |r| matches!(r, RobotReport::Done { action, .. } if *action == face(Expression::Shy)),
        )
    });
    let last = r.iter().rev().find_map(|r| match r {
        RobotReport::Done { sent, .. } => Some(sent[0].clone()),
        _ => None,
    });
    assert_eq!(last.unwrap().reply.as_deref(), Some("set all shy"));
}

#[test]
#[ignore = "run inside the network namespace by yarp_tests_run_in_a_private_network_namespace"]
fn netns_a_lost_port_is_retried_and_the_robot_shows_the_present() {
    let mut y = Yarp::start("lostport");
    y.echo("/icub/face/emotions/in");
    y.echo("/iKinGazeCtrl/rpc");
    let mut d = yarp_driver();
    d.act(face(Expression::Happy));
    flush_until(&mut d, "the first action", |r| {
        r.iter().any(|r| matches!(r, RobotReport::Done { .. }))
    });
    y.kill_peer("/icub/face/emotions/in");
    let ns = tutor_yarp::NameServer::new("127.0.0.1:10000");
    let _ = ns.unregister("/icub/face/emotions/in");
    d.act(face(Expression::Sad));
    d.act(Action::Look { gaze: Gaze::USER });
    d.act(face(Expression::Surprised));
    let r = flush_until(&mut d, "the loss", |r| {
        r.iter().any(|r| {
            matches!(
                r,
                RobotReport::Link {
                    link: LinkState::Retrying { .. }
                }
            )
        })
    });
    assert!(
        r.iter().any(|r| matches!(r, RobotReport::Skipped { .. })),
        "{r:?}"
    );
    // The gaze controller is still there: its action is not held up.
    assert!(
        r.iter().any(|r| matches!(
            r,
            RobotReport::Done {
                action: Action::Look { .. },
                ..
            }
        )),
        "{r:?}"
    );
    // The face module comes back: the newest face is replayed.
    y.echo("/icub/face/emotions/in");
    let r = flush_until(&mut d, "the replay", |r| {
        r.iter().any(|r| matches!(r, RobotReport::Done { action, .. } if *action == face(Expression::Surprised)))
    });
    assert!(
        !r.iter().any(
            |r| matches!(r, RobotReport::Done { action, .. } if *action == face(Expression::Sad))
        ),
        "only the newest face is replayed: {r:?}"
    );
    assert_eq!(d.link(), LinkState::Connected);
}
