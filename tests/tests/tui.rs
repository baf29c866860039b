//! The operator's console in a real terminal: `tutor tui` inside tmux, keys
//! sent with `send-keys`, the screen read with `capture-pane`.

mod common;

use common::*;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use tutor_engine::robot::RobotReport;
use tutor_engine::{SessionEvent, Tool};

/// A private tmux server (its own socket) with one window.
struct Tmux {
    socket: String,
}

impl Tmux {
    fn start(name: &str, cmd: &str, w: u16, h: u16) -> Tmux {
        let t = Tmux {
            socket: format!("tutor-{name}-{}", std::process::id()),
        };
        let ok = t
            .cmd(&[
                "new-session",
                "-d",
                "-s",
                "main",
                "-x",
                &w.to_string(),
                "-y",
                &h.to_string(),
                cmd,
            ])
            .status()
            .expect("tmux runs (./setup.sh installs it)")
            .success();
        assert!(ok, "tmux new-session failed");
        t
    }

    fn cmd(&self, args: &[&str]) -> Command {
        let mut c = Command::new("tmux");
        c.args(["-L", &self.socket, "-f", "/dev/null"]).args(args);
        c
    }

    fn screen(&self) -> String {
        let o = self
            .cmd(&["capture-pane", "-p", "-t", "main"])
            .output()
            .expect("capture-pane");
        String::from_utf8_lossy(&o.stdout).into_owned()
    }

    /// Keys as tmux names them (`Enter`, `Escape`, `C-c`) or literal text.
    fn keys(&self, keys: &[&str]) {
        for k in keys {
            let ok = self
                .cmd(&["send-keys", "-t", "main", k])
                .status()
                .unwrap()
                .success();
            assert!(ok, "send-keys {k}");
            std::thread::sleep(Duration::from_millis(60));
        }
    }

    fn text(&self, text: &str) {
        let ok = self
            .cmd(&["send-keys", "-t", "main", "-l", text])
            .status()
            .unwrap()
            .success();
        assert!(ok);
    }

    /// Wait until the screen satisfies `ok`; the last screen on timeout.
    fn until(&self, what: &str, secs: u64, ok: impl Fn(&str) -> bool) -> String {
        let end = Instant::now() + Duration::from_secs(secs);
        loop {
            let s = self.screen();
            if ok(&s) {
                return s;
            }
            assert!(
                Instant::now() < end,
                "timed out waiting for {what}; the screen:\n{s}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn shows(&self, text: &str, secs: u64) -> String {
        self.until(text, secs, |s| s.contains(text))
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = self.cmd(&["kill-server"]).status();
    }
}

fn console(home: &Path, args: &str) -> String {
    console_with(home, "", args)
}

/// `tutor tui ARGS` with environment assignments `env` before it; the
/// exit status is printed after it, and the pane stays.
fn console_with(home: &Path, env: &str, args: &str) -> String {
    format!(
        "cd {} && {env} TUTOR_HOME={} {} tui {args} --log {}/tui.log; echo exit=$?; sleep 600",
        repo().display(),
        home.display(),
        tutor_bin().display(),
        home.display()
    )
}

fn session_dir(home: &Path, user: &str) -> PathBuf {
    let dir = home.join("memories").join(user);
    let mut sessions: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    sessions.sort();
    sessions.pop().expect("a session")
}

fn log_events(dir: &Path) -> Vec<SessionEvent> {
    std::fs::read_to_string(dir.join("session.log"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not an event ({e}): {l}")))
        .collect()
}

/// The hold line's seconds since the pose began ("hold 0.0/10 s · 12/60 s").
fn pose_seconds(screen: &str) -> Option<u32> {
    let l = screen.lines().find(|l| l.contains("hold "))?;
    let after = l.split(" · ").nth(1)?;
    after.split('/').next()?.trim().parse().ok()
}

#[test]
fn an_operator_steers_a_scripted_session() {
    let home = scratch("tui-script");
    let t = Tmux::start(
        "script",
        &console(
            &home,
            "--script data/fixtures/tui/session.jsonl --stages model --fake-llm data/fixtures/tui/replies.jsonl \
             --robot sim --no-ingest --gap 0.3",
        ),
        100,
        30,
    );
    t.shows("Pose: tree", 30);
    assert!(
        !t.screen().contains("FAKE model"),
        "stderr stays off the screen"
    );
    // Help overlay, closed by any key.
    t.keys(&["?"]);
    t.shows("Keys (any key closes)", 5);
    t.keys(&["x"]);
    t.until("the help to close", 5, |s| {
        !s.contains("Keys (any key closes)")
    });
    // Pause: the pose's clock stops; resume: it goes on.
    t.keys(&["p"]);
    t.shows("PAUSED", 5);
    // The engine takes the pause between two frames: let one in flight land.
    std::thread::sleep(Duration::from_millis(600));
    let at = pose_seconds(&t.screen()).expect("the hold line");
    std::thread::sleep(Duration::from_millis(2500));
    let still = t.screen();
    assert_eq!(
        pose_seconds(&still),
        Some(at),
        "paused, the pose waits:\n{still}"
    );
    t.keys(&["p"]);
    t.until("the pose to go on", 10, |s| {
        !s.contains("PAUSED") && pose_seconds(s) > Some(at + 1)
    });
    // Forcing goodbye during a pose: the stage rules refuse it, and say why.
    t.keys(&["f"]);
    t.shows("Force a stage", 5);
    t.keys(&["7"]);
    t.shows("force goodbye refused: goodbye is not allowed now", 5);
    // A marked moment.
    t.keys(&["m"]);
    t.text("knee wobbles");
    t.keys(&["Enter"]);
    t.shows("mark knee wobbles", 5);
    // Approve mode holds the robot's actions; repeating the pose queues its moves.
    t.keys(&["a"]);
    t.shows("APPROVE 0 waiting", 5);
    t.keys(&["r"]);
    t.shows("repeat tree", 5);
    t.until("actions waiting", 5, |s| {
        s.contains("APPROVE") && !s.contains("APPROVE 0 waiting")
    });
    // The pose's own moves wait behind its "look down" (and perhaps a
    // correction's "look at the user"): approve up to the pose itself.
    t.keys(&["y"]);
    t.shows("approved: look", 5);
    for _ in 0..4 {
        if t.screen().contains("next: show pose tree") {
            break;
        }
        t.keys(&["y"]);
        std::thread::sleep(Duration::from_millis(200));
    }
    t.shows("next: show pose tree", 5);
    t.keys(&["n"]);
    t.shows("rejected: show pose tree", 5);
    t.keys(&["a"]);
    t.until("approve mode off", 5, |s| !s.contains("APPROVE"));
    // Skip: the script goes on to feedback and goodbye, and the session ends.
    t.keys(&["s"]);
    t.shows("skip tree", 5);
    let end = t.shows("session ended", 30);
    assert!(end.contains("→ goodbye"), "{end}");
    t.keys(&["q"]);
    let out = t.shows("exit=0", 10);
    // The pane wraps the report's one long line wherever its width falls.
    assert!(
        out.replace('\n', "").contains("\"summary_written\":true"),
        "the report is printed after the screen is restored:\n{out}"
    );
    let dir = session_dir(&home, "ada");
    let ev = log_events(&dir);
    let has = |f: &dyn Fn(&SessionEvent) -> bool| ev.iter().any(f);
    assert!(has(
        &|e| matches!(e, SessionEvent::Operator { action, .. } if action == "pause")
    ));
    assert!(has(
        &|e| matches!(e, SessionEvent::Operator { action, .. } if action == "resume")
    ));
    assert!(has(
        &|e| matches!(e, SessionEvent::Mark { note, .. } if note == "knee wobbles")
    ));
    assert!(has(&|e| matches!(
        e,
        SessionEvent::ForceRefused {
            tool: Tool::Goodbye,
            ..
        }
    )));
    assert!(has(&|e| matches!(e, SessionEvent::PoseRepeat { .. })));
    assert!(has(&|e| matches!(e, SessionEvent::PoseSkipped { .. })));
    assert!(has(&|e| matches!(
        e,
        SessionEvent::RobotSkipped {
            report: RobotReport::Skipped { reason, .. },
            ..
        } if reason == "rejected by the operator"
    )));
    assert!(dir.join("Summary.txt").exists());
    let log = std::fs::read_to_string(home.join("tui.log")).unwrap();
    assert!(
        log.contains("scripted FAKE model"),
        "notes go to the log: {log}"
    );
}

#[test]
fn a_small_terminal_gets_a_message_and_ctrl_c_ends_cleanly() {
    let home = scratch("tui-small");
    let t = Tmux::start(
        "small",
        &console(
            &home,
            "--script data/fixtures/tui/session.jsonl --stages model --fake-llm data/fixtures/tui/replies.jsonl --no-ingest",
        ),
        70,
        20,
    );
    t.shows("needs at least 80×24; this terminal is 70×20", 30);
    t.cmd(&["resize-window", "-t", "main", "-x", "80", "-y", "24"])
        .status()
        .unwrap();
    t.shows("Transcript", 10);
    t.keys(&["C-c"]);
    let out = t.shows("exit=0", 30);
    assert!(
        out.replace('\n', "").contains("\"turns\""),
        "ended cleanly with a report:\n{out}"
    );
    // The terminal is back to normal: the shell's output is on the main screen.
    assert!(!out.contains("Transcript"), "{out}");
}

#[test]
fn a_live_typed_session_with_the_real_model() {
    let _lock = real_model_lock();
    let home = scratch("tui-live");
    link_models(&home);
    let m = model("qwen2.5-coder-0.5b-instruct-q4_k_m.gguf");
    let t = Tmux::start(
        "live",
        &console(&home, &format!("--model {} --robot sim", m.display())),
        100,
        30,
    );
    t.until("the model to load", 120, |s| {
        s.contains(" threads") && s.contains("running")
    });
    t.keys(&["t"]);
    t.text("Hello, I am Ada.");
    t.keys(&["Enter"]);
    t.shows("you   Hello, I am Ada.", 10);
    let s = t.until("the tutor's reply", 180, |s| {
        s.lines()
            .any(|l| l.contains("tutor ") && !l.contains(" tutor  "))
            && s.contains("latency ")
            && !s.contains("▌")
    });
    assert!(s.contains("→ "), "the stage is marked:\n{s}");
    t.keys(&["t"]);
    t.text("I like swimming and I have never done yoga.");
    t.keys(&["Enter"]);
    t.until("the second reply", 180, |s| {
        s.matches("tutor ").count() >= 3 && !s.contains("▌")
    });
    t.keys(&["e"]);
    t.shows("session ended", 400);
    t.keys(&["q"]);
    t.shows("exit=0", 10);
    let users: Vec<_> = std::fs::read_dir(home.join("memories"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect();
    assert_eq!(users.len(), 1, "one user's dataset: {users:?}");
    let dir = session_dir(&home, &users[0]);
    let chat = std::fs::read_to_string(dir.join("Raw_Chat.txt")).unwrap();
    assert!(chat.contains("Hello, I am Ada."), "{chat}");
    assert!(chat.contains("I like swimming"), "{chat}");
    let ev = log_events(&dir);
    assert!(
        ev.iter().any(|e| matches!(e, SessionEvent::Summary { .. })),
        "the summary was written"
    );
    assert!(
        ev.iter().any(|e| matches!(e, SessionEvent::Ingest { .. })),
        "the session was ingested: {:?}",
        ev.iter()
            .filter(|e| matches!(
                e,
                SessionEvent::Ingest { .. } | SessionEvent::IngestError { .. }
            ))
            .collect::<Vec<_>>()
    );
}

#[test]
fn without_a_microphone_the_operator_types() {
    let home = scratch("tui-mic");
    link_models(&home);
    let t = Tmux::start(
        "mic",
        &console(
            &home,
            "--mic --stages model --fake-llm data/fixtures/tui/replies.jsonl --robot sim --no-ingest",
        ),
        100,
        30,
    );
    // This machine has no sound card; a machine with one listens instead.
    let s = t.until("the microphone's state", 60, |s| {
        s.contains("type instead") || s.contains("mic listening")
    });
    if s.contains("mic listening") {
        eprintln!("a microphone is listening here; typing is tested alone");
    }
    t.keys(&["t"]);
    t.text("Hello, I am Ada.");
    t.keys(&["Enter"]);
    t.shows("tutor Hello Ada, nice to meet you.", 20);
    t.keys(&["C-c"]);
    t.shows("exit=0", 30);
}

/// A video through the real pose model, paced at its own frame rate, and a
/// photo through the face models; the stranger is enrolled at the end.
#[test]
fn pixels_come_at_their_own_pace() {
    let home = scratch("tui-video");
    link_models(&home);
    kick_clip(&home);
    let (script, fake) = barack_session(&home);
    let args = format!(
        "--script {} --stages model --fake-llm {} --no-ingest --gap 0.2",
        script.display(),
        fake.display()
    );
    let t = Tmux::start("video", &console(&home, &args), 100, 30);
    t.shows("a stranger (new)", 60);
    let s = t.until("frames at about 4 a second", 60, |s| {
        s.contains("Pose: mountain") && (s.contains("camera 3.") || s.contains("camera 4."))
    });
    assert!(s.contains("L kne"), "{s}");
    t.shows("the script is done", 30);
    t.keys(&["e"]);
    t.shows("face of Barack enrolled", 60);
    t.shows("session ended", 60);
    t.keys(&["q"]);
    t.shows("exit=0", 10);
    let ev = log_events(&session_dir(&home, "barack"));
    let frames: Vec<f64> = ev
        .iter()
        .filter_map(|e| match e {
            SessionEvent::Frame { t, .. } => Some(*t),
            _ => None,
        })
        .collect();
    assert_eq!(frames.len(), 12, "every frame of the clip was scored");
    assert!(
        (frames[11] - frames[0] - 2.75).abs() < 0.05,
        "the clip's own times: {frames:?}"
    );
}

#[test]
fn a_missing_camera_is_reported_and_the_session_goes_on() {
    let home = scratch("tui-camera");
    link_models(&home);
    let fake = barack_replies(&home);
    let args = format!(
        "--camera /dev/video-none --stages model --fake-llm {} --no-ingest",
        fake.display()
    );
    let t = Tmux::start("camera", &console(&home, &args), 100, 30);
    t.until("the session to start", 60, |s| s.contains("running"));
    for said in ["I am Barack", "swim", "go", "ready"] {
        t.keys(&["t"]);
        t.text(said);
        t.keys(&["Enter"]);
        t.shows(&format!("you   {said}"), 10);
    }
    t.shows("the camera stopped: type on", 30);
    t.keys(&["s"]);
    t.shows("skip mountain", 10);
    t.keys(&["C-c"]);
    t.shows("exit=0", 30);
}

#[test]
fn without_a_terminal_it_says_so_and_starts_nothing() {
    let home = scratch("tui-no-tty");
    let o = run(
        &[
            "tui",
            "--stages",
            "model",
            "--fake-llm",
            "data/fixtures/tui/replies.jsonl",
            "--no-ingest",
        ],
        &home,
    );
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("the console needs a terminal"), "{err}");
    assert!(!home.join("memories").exists(), "no session was opened");
    let o = run(&["tui", "--keys", "/nonexistent/keys.toml"], &home);
    assert!(
        stderr(&o).contains("cannot read the keys file /nonexistent/keys.toml"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_panic_gives_the_terminal_back() {
    let home = scratch("tui-panic");
    let cmd = console_with(
        &home,
        "TUTOR_TUI_PANIC_KEY=Z",
        "--script data/fixtures/tui/session.jsonl --stages model --fake-llm data/fixtures/tui/replies.jsonl --no-ingest",
    );
    let t = Tmux::start("panic", &cmd, 100, 30);
    t.shows("Pose: tree", 30);
    t.keys(&["Z"]);
    let s = t.shows("exit=101", 10);
    assert!(
        s.contains("the console panicked on purpose"),
        "the panic is on the restored screen:\n{s}"
    );
    assert!(
        !s.contains("Transcript"),
        "the alternate screen is gone:\n{s}"
    );
    // Raw mode is off: the shell's line discipline is back (typed text echoes).
    t.text("echo typed-after-panic");
    t.keys(&["Enter"]);
    t.shows("typed-after-panic", 5);
    // Every finished turn is on disk.
    let chat = std::fs::read_to_string(session_dir(&home, "ada").join("Raw_Chat.txt")).unwrap();
    assert!(chat.contains("Let us try the tree pose."), "{chat}");
}

/// The operator asks long-term memory while a session runs, by the same
/// path as `tutor ask`: a question the code understands is answered with
/// the count and the names from the lab's ingested summaries, with no model
/// loaded; one it does not understand, on the FAKE model, says why there is
/// no answer. The session goes on meanwhile.
#[test]
fn the_operator_asks_memory_during_a_session() {
    let home = scratch("tui-ask");
    let dir = "data/fixtures/paper/dev";
    let o = run(&["memory", "ingest", dir, "--fake-embedder"], &home);
    assert!(o.status.success(), "{}", stderr(&o));
    let truth: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join(dir).join("truth.json")).unwrap(),
    )
    .unwrap();
    // Everyone whose latest level is 3 (advanced).
    let want: Vec<String> = truth["people"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["sessions"].as_array().unwrap().last().unwrap()["level"] == 3)
        .map(|p| p["name"].as_str().unwrap().to_string())
        .collect();
    assert!(!want.is_empty());
    let t = Tmux::start(
        "ask",
        &console(
            &home,
            "--script data/fixtures/tui/session.jsonl --stages model --fake-llm data/fixtures/tui/replies.jsonl \
             --robot sim --no-ingest --gap 0.3",
        ),
        140,
        40,
    );
    t.shows("Pose: tree", 30);
    t.keys(&["k"]);
    t.shows("ask memory ▸", 5);
    t.text("How many people are at the advanced level? List them.");
    t.keys(&["Enter"]);
    let s = t.shows("memory (graph-query", 30);
    // The transcript wraps: read it as one line.
    let flat = s.split_whitespace().collect::<Vec<_>>().join(" ");
    let answer = flat
        .split("List them. → ")
        .nth(1)
        .unwrap_or_else(|| panic!("the answer after the question: {s}"));
    assert!(
        answer.starts_with(&want.len().to_string()),
        "the count {} first: {answer}",
        want.len()
    );
    for name in &want {
        let first = name.split_whitespace().next().unwrap();
        assert!(answer.contains(first), "{first} named: {answer}");
    }
    t.keys(&["k"]);
    t.text("Whose dog is the loudest?");
    t.keys(&["Enter"]);
    t.shows("no answer", 30);
    assert!(
        t.screen().contains("Pose: tree") || t.screen().contains("tutor"),
        "the session is still on screen"
    );
    t.keys(&["C-c"]);
    t.shows("exit=0", 30);
}
