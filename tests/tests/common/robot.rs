//! Helpers for the robot tests (robot.rs, yarp.rs).

use super::{repo, tutor_bin};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};
use tutor_engine::robot::{Action, Expression};

pub fn face(e: Expression) -> Action {
    Action::Expression { expression: e }
}

pub fn fixture(name: &str) -> String {
    repo()
        .join("data/fixtures/robot")
        .join(name)
        .display()
        .to_string()
}

pub fn fake_session(home: &Path, extra: &[&str], env: &[(&str, &Path)]) -> std::process::Output {
    let script = fixture("session.jsonl");
    let replies = fixture("replies.jsonl");
    let mut args = vec![
        "session",
        "--script",
        &script,
        "--stages",
        "model",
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

pub fn wait_until(what: &str, timeout: Duration, mut f: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(t0.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}
