//! Helpers shared by the end-to-end test files.
#![allow(dead_code)]

pub mod robot;
pub mod yarp;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use tutor_engine::SessionEvent;

/// The workspace's `tutor` binary, built beside this test executable.
pub fn tutor_bin() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target profile dir");
    let bin = dir.join("tutor");
    assert!(
        bin.exists(),
        "{} is missing: run `cargo build --workspace` first",
        bin.display()
    );
    bin
}

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

pub use tutor_engine::testing::Scratch;

/// A fresh folder for a test (a `tempfile::TempDir`), removed when dropped:
/// keep it bound while the test uses it.
pub fn scratch(name: &str) -> Scratch {
    Scratch::new(&format!("e2e-{name}"))
}

/// Where the fetched models are: the same home `./setup.sh` filled.
pub fn models_home() -> PathBuf {
    if let Some(h) = std::env::var_os("TUTOR_HOME") {
        return PathBuf::from(h);
    }
    if let Some(x) = std::env::var_os("XDG_DATA_HOME") {
        return Path::new(&x).join("tutor");
    }
    Path::new(&std::env::var_os("HOME").expect("HOME")).join(".local/share/tutor")
}

/// Real-model sessions run one at a time: two llama.cpp processes with two
/// threads each on a two-core machine would take several times longer.
pub static REAL_MODEL: std::sync::Mutex<()> = std::sync::Mutex::new(());

pub fn real_model_lock() -> std::sync::MutexGuard<'static, ()> {
    REAL_MODEL.lock().unwrap_or_else(|e| e.into_inner())
}

pub fn model(file: &str) -> PathBuf {
    let p = models_home().join("models").join(file);
    assert!(
        p.exists(),
        "{} is missing: run ./setup.sh (it runs `tutor models fetch --with tiny`)",
        p.display()
    );
    p
}

pub fn run(args: &[&str], home: &Path) -> Output {
    Command::new(tutor_bin())
        .args(args)
        .env("TUTOR_HOME", home)
        .current_dir(repo())
        .output()
        .expect("tutor runs")
}

/// `tutor ARGS` with `input` on its stdin.
pub fn run_with_stdin(args: &[&str], home: &Path, input: &[u8]) -> Output {
    use std::io::Write;
    use std::process::Stdio;
    let mut child = Command::new(tutor_bin())
        .args(args)
        .env("TUTOR_HOME", home)
        .current_dir(repo())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("tutor runs");
    child.stdin.take().unwrap().write_all(input).unwrap();
    child.wait_with_output().unwrap()
}

/// A session on a script with a real model file from the fetched home.
pub fn session(script: &str, model_file: &str, home: &Path) -> Output {
    let m = model(model_file);
    link_models(home);
    run(
        &[
            "session",
            "--script",
            script,
            "--model",
            m.to_str().unwrap(),
        ],
        home,
    )
}

/// The scratch home shares the fetched models (the embedder is found there).
pub fn link_models(home: &Path) {
    let to = home.join("models");
    if !to.exists() {
        std::os::unix::fs::symlink(models_home().join("models"), to).unwrap();
    }
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// What `tutor session` printed before its report, as typed events: every
/// line must be one.
pub fn events(o: &Output) -> Vec<SessionEvent> {
    let out = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = out.lines().collect();
    lines[..lines.len().saturating_sub(1)]
        .iter()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not an event ({e}): {l}")))
        .collect()
}

pub fn last_json(o: &Output) -> Value {
    let out = String::from_utf8_lossy(&o.stdout);
    let last = out
        .lines()
        .last()
        .unwrap_or_else(|| panic!("no output; stderr: {}", stderr(o)));
    serde_json::from_str(last).unwrap_or_else(|e| panic!("last line is not JSON ({e}): {last}"))
}

/// A three-second clip (4 frames a second) of a footballer mid-kick, made
/// from a test photo with ffmpeg.
pub fn kick_clip(dir: &Path) -> PathBuf {
    let clip = dir.join("clip.mp4");
    let o = Command::new("ffmpeg")
        .args(["-v", "error", "-loop", "1", "-i"])
        .arg(model("photo-messi5.jpg"))
        .args([
            "-t",
            "3",
            "-r",
            "4",
            "-pix_fmt",
            "yuv420p",
            "-vf",
            "scale=548:342",
        ])
        .arg(&clip)
        .output()
        .expect("ffmpeg (./setup.sh installs it)");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    clip
}

/// A session that sees a face photo, talks up to a mountain pose and shows
/// `clip.mp4` (beside it) to the trainer; with the fake replies for it.
pub fn barack_session(dir: &Path) -> (PathBuf, PathBuf) {
    let script = dir.join("s.jsonl");
    std::fs::write(
        &script,
        format!(
            "{{\"face\": {{\"image\": \"{}\"}}}}\n{{\"say\": \"I am Barack\"}}\n{{\"say\": \"swim\"}}\n{{\"say\": \"go\"}}\n{{\"say\": \"ready\"}}\n{{\"frames\": {{\"video\": \"clip.mp4\"}}}}\n",
            model("photo-obama.jpg").display()
        ),
    )
    .unwrap();
    (script, barack_replies(dir))
}

/// The scripted model's reply for the summary's fields: a fake session
/// whose summary cannot be written exits non-zero (its memory was lost).
pub const SUMMARY_REPLY: &str = "{\"hobbies\":\"none\",\"current_sports\":\"none\",\"past_sports\":\"none\",\"yoga_experience\":\"none\",\"difficulties\":\"none\",\"feedback\":\"liked it\",\"other\":\"none\"}\n";

pub fn barack_replies(dir: &Path) -> PathBuf {
    let fake = dir.join("replies.jsonl");
    std::fs::write(
        &fake,
        concat!(
            "{\"tool\":\"identify\",\"name\":\"Barack\",\"say\":\"Hi Barack\"}\n",
            "{\"tool\":\"profile\",\"say\":\"Sports?\"}\n",
            "{\"tool\":\"plan\",\"level\":1,\"say\":\"Level one\"}\n",
            "{\"tool\":\"show_pose\",\"pose\":\"mountain\",\"say\":\"Mountain\"}\n"
        )
        .to_string()
            + SUMMARY_REPLY,
    )
    .unwrap();
    fake
}
