//! The robot drivers against real peers: a serial robot on a socat pty pair,
//! and the simulator on a shipped script with the real LLM and voice. YARP
//! has its own file (yarp.rs).

mod common;

use common::robot::*;
use common::*;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;
use tutor_engine::robot::{
    Action, Backoff, Expression, Gaze, LinkState, RobotDriver, RobotReport, Supervised,
};
use tutor_engine::SessionEvent;

// ------------------------------------------------------------------ serial

/// A socat pty pair: the tutor opens `a`, the fake robot `b`.
struct Pty {
    socat: Child,
    a: PathBuf,
    b: PathBuf,
    /// The folder of the links, kept while they are used.
    _dir: Scratch,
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
        Pty {
            socat,
            a,
            b,
            _dir: dir,
        }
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

/// A pose shown by a motion sequence and a correction's gesture, as the
/// paper's imported poses have them: `PLAY <name>` lines.
#[test]
fn a_serial_robot_plays_sequences_and_gestures() {
    let pty = Pty::new("play");
    let lines = fake_robot(&pty.b);
    let t = tutor_models::robot::serial::SerialTransport::new(
        pty.a.to_str().unwrap(),
        115_200,
        Duration::from_millis(300),
    );
    let mut d = Supervised::start("serial", t.describe(), t, Backoff::default());
    d.act(Action::ShowPose {
        pose: "aeroplano".into(),
        moves: vec![],
        sequence: Some("aeroplano".into()),
    });
    d.act(Action::Gesture {
        name: "aeroplano_armL".into(),
    });
    let r = d.flush(Duration::from_secs(3));
    let got: Vec<String> = lines.try_iter().collect();
    assert_eq!(
        got,
        [
            "HELLO",
            "POSE aeroplano",
            "PLAY aeroplano",
            "PLAY aeroplano_armL"
        ]
    );
    assert_eq!(
        r.iter()
            .filter(|r| matches!(r, RobotReport::Done { .. }))
            .count(),
        2,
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
    let acted: Vec<&Action> = ev
        .iter()
        .filter_map(|e| match e {
            SessionEvent::Robot {
                report: RobotReport::Done { action, .. },
                ..
            } => Some(action),
            _ => None,
        })
        .collect();
    type Kind = (&'static str, fn(&Action) -> bool);
    let kinds: [Kind; 4] = [
        ("rest", |a| matches!(a, Action::Rest { .. })),
        ("look", |a| matches!(a, Action::Look { .. })),
        ("expression", |a| matches!(a, Action::Expression { .. })),
        ("show_pose", |a| matches!(a, Action::ShowPose { .. })),
    ];
    for (name, is) in kinds {
        assert!(acted.iter().any(|a| is(a)), "{name} not among {acted:?}");
    }
    let shown = acted
        .iter()
        .find_map(|a| match a {
            Action::ShowPose { pose, .. } => Some(pose),
            _ => None,
        })
        .unwrap();
    let started = ev
        .iter()
        .find_map(|e| match e {
            SessionEvent::PoseStart { pose, .. } => Some(pose),
            _ => None,
        })
        .unwrap();
    assert_eq!(shown, started);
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
