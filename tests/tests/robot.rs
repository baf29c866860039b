//! The robot drivers against real peers: a real YARP (built by
//! ./setup-yarp.sh) inside a private network namespace, a serial robot on a
//! socat pty pair, and the simulator on a shipped script with the real LLM.

mod common;

use common::*;
use serde_json::Value;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tutor_engine::robot::{
    Action, Backoff, Expression, Gaze, LinkState, RobotDriver, RobotReport, Supervised,
};

fn events(o: &std::process::Output) -> Vec<Value> {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

fn fixture(name: &str) -> String {
    repo()
        .join("data/fixtures/robot")
        .join(name)
        .display()
        .to_string()
}

fn fake_session(home: &Path, extra: &[&str], env: &[(&str, &Path)]) -> std::process::Output {
    let script = fixture("session.jsonl");
    let replies = fixture("replies.jsonl");
    let mut args = vec![
        "session",
        "--script",
        &script,
        "--fake-llm",
        &replies,
        "--no-ingest",
    ];
    args.extend_from_slice(extra);
    let mut c = Command::new(tutor_bin());
    c.args(&args).env("TUTOR_HOME", home).current_dir(repo());
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("tutor runs")
}

fn wait_until(what: &str, timeout: Duration, mut f: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(t0.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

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

fn face(e: Expression) -> Action {
    Action::Expression { expression: e }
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

// ------------------------------------------------------------------ serial

/// A socat pty pair: the tutor opens `a`, the fake robot `b`.
struct Pty {
    socat: Child,
    a: PathBuf,
    b: PathBuf,
}

impl Pty {
    fn new(name: &str) -> Self {
        let dir = scratch(&format!("pty-{name}"));
        let (a, b) = (dir.join("a"), dir.join("b"));
        let socat = Command::new("socat")
            .arg(format!("pty,raw,echo=0,link={}", a.display()))
            .arg(format!("pty,raw,echo=0,link={}", b.display()))
            .stderr(Stdio::null())
            .spawn()
            .expect("socat runs (./setup.sh installs it)");
        wait_until("socat's ptys", Duration::from_secs(5), || {
            a.exists() && b.exists()
        });
        Pty { socat, a, b }
    }
}

impl Drop for Pty {
    fn drop(&mut self) {
        let _ = self.socat.kill();
        let _ = self.socat.wait();
    }
}

/// A small robot on the far end: answers the line protocol, refuses the
/// angry face, goes silent after `SILENCE`, and reports every line it got.
fn fake_robot(b: &Path) -> std::sync::mpsc::Receiver<String> {
    let f = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(b)
        .unwrap();
    let mut w = f.try_clone().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut silent = false;
        for line in BufReader::new(f).lines() {
            let Ok(line) = line else { break };
            let _ = tx.send(line.clone());
            if line.starts_with("SAY SILENCE") {
                silent = true;
            }
            if silent {
                continue;
            }
            let reply = match line.as_str() {
                "HELLO" => "OK fake-robot 1".to_string(),
                "FACE ang" => "ERR no angry face".to_string(),
                _ => "OK".to_string(),
            };
            let _ = w.write_all(format!("{reply}\n").as_bytes());
        }
    });
    rx
}

#[test]
fn a_serial_robot_gets_the_line_protocol_and_its_refusals_and_silence_are_reported() {
    let pty = Pty::new("lib");
    let lines = fake_robot(&pty.b);
    let t = tutor_models::robot::serial::SerialTransport::new(
        pty.a.to_str().unwrap(),
        115_200,
        Duration::from_millis(300),
    );
    let mut d = Supervised::start("serial", t.describe(), t, Backoff::default());
    d.act(face(Expression::Happy));
    d.act(face(Expression::Angry));
    d.act(Action::Look { gaze: Gaze::DEMO });
    let r = d.flush(Duration::from_secs(3));
    let got: Vec<String> = lines.try_iter().collect();
    assert_eq!(got, ["HELLO", "FACE hap", "FACE ang", "LOOK 0.0 -25.0 3.0"]);
    assert!(
        matches!(&r[..], [RobotReport::Link { link: LinkState::Connected }, RobotReport::Done { .. }, RobotReport::Refused { reason, .. }, RobotReport::Done { .. }] if reason == "no angry face"),
        "{r:?}"
    );
    d.act(Action::Speak {
        text: "SILENCE now".into(),
    });
    let r = d.flush(Duration::from_secs(3));
    assert!(
        r.iter().any(|r| matches!(r, RobotReport::Link { link: LinkState::Retrying { error, .. } } if error.contains("no reply"))),
        "{r:?}"
    );
}

#[test]
fn a_session_drives_a_serial_robot() {
    let pty = Pty::new("session");
    let lines = fake_robot(&pty.b);
    let home = scratch("serial-session");
    let o = fake_session(
        &home,
        &[
            "--robot",
            "serial",
            "--serial-port",
            pty.a.to_str().unwrap(),
            "--speak",
            "robot",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let got: Vec<String> = lines.try_iter().collect();
    for want in [
        "HELLO",
        "REST",
        "FACE hap",
        "POSE tree",
        "MOVE left_leg 3000 35.0 60.0 40.0 -110.0 0.0 0.0",
        "SAY Let us try the tree pose.",
        "SAY Goodbye Ada, see you soon!",
    ] {
        assert!(got.iter().any(|l| l == want), "{want:?} not in {got:?}");
    }
    let report = last_json(&o);
    assert_eq!(report["body"]["skipped"], 0, "{report}");
    assert_eq!(report["body"]["link"]["state"], "connected", "{report}");
}

#[test]
fn a_session_without_a_sound_card_goes_on_silent_and_says_so() {
    let home = scratch("no-card");
    let o = fake_session(&home, &["--robot", "sim", "--speak", "card"], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = last_json(&o);
    let e = stderr(&o);
    // Where a card exists the tutor is heard; where none does, it says so.
    assert!(
        e.contains("the tutor will not be heard")
            || report["body"]["utterances"].as_u64() > Some(0),
        "{e}"
    );
    assert!(
        !e.contains("ALSA lib"),
        "ALSA's noise reached the terminal: {e}"
    );
}

// ------------------------------------------------------------------ simulator

#[test]
fn the_simulator_performs_a_shipped_script_with_the_real_llm_and_voice() {
    let _lock = real_model_lock();
    let home = scratch("sim-session");
    link_models(&home);
    let wav = home.join("tutor.wav");
    let m = model("qwen2.5-coder-0.5b-instruct-q4_k_m.gguf");
    let speak = format!("wav:{}", wav.display());
    let o = run(
        &[
            "session",
            "--script",
            "data/scripts/stop_early.jsonl",
            "--model",
            m.to_str().unwrap(),
            "--robot",
            "sim",
            "--speak",
            &speak,
            "--no-ingest",
        ],
        &home,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let ev = events(&o);
    let acted: Vec<&str> = ev
        .iter()
        .filter(|e| e["event"] == "robot")
        .filter_map(|e| e["action"]["action"].as_str())
        .collect();
    for a in ["rest", "look", "expression", "show_pose"] {
        assert!(acted.contains(&a), "{a} not among {acted:?}");
    }
    let shown = ev
        .iter()
        .find(|e| e["event"] == "robot" && e["action"]["action"] == "show_pose")
        .unwrap();
    let started = ev.iter().find(|e| e["event"] == "pose_start").unwrap();
    assert_eq!(shown["action"]["pose"], started["pose"]);
    let report = last_json(&o);
    let body = &report["body"];
    assert_eq!(body["robot"], "sim");
    assert!(body["utterances"].as_u64().unwrap() >= 5, "{body}");
    assert_eq!(body["speech_errors"], 0, "{body}");
    assert!(wav.exists());
    let secs = std::fs::metadata(&wav).unwrap().len() as f64 / 2.0 / 22_050.0;
    assert!(
        (body["audio_s"].as_f64().unwrap() - secs).abs() < 1.0,
        "{body} vs {secs} s on disk"
    );
}
