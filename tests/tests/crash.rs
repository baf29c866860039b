//! A real-model session killed with SIGKILL at random moments (issue 18):
//! every turn the session reported finished is on disk, the home has no
//! damage (`tutor memory check` passes: a cut-off session is a notice, not
//! damage), and the next session in the same home runs to the end.
//!
//! CI kills at 3 points; `tests/kill9.sh` runs 20 (`TUTOR_KILL_POINTS`), and
//! `TUTOR_KILL_SEED` repeats a run's points.

mod common;

use common::{link_models, model, real_model_lock, run, scratch, stderr, tutor_bin};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A session of the shipped script on the default model takes ~17 s here;
/// kills fall anywhere in it, model load and ingest included.
const SPAN_S: f64 = 18.0;

fn session_cmd(home: &Path) -> Command {
    let m = model("qwen2.5-coder-0.5b-instruct-q4_k_m.gguf");
    let mut c = Command::new(tutor_bin());
    c.args([
        "session",
        "--script",
        "data/scripts/new_user.jsonl",
        "--robot",
        "sim",
        "--model",
    ])
    .arg(m)
    .env("TUTOR_HOME", home)
    .current_dir(common::repo())
    .stdout(Stdio::piped())
    .stderr(Stdio::null());
    c
}

/// Run a session, SIGKILL it after `after`; the events it printed before.
fn killed_session(home: &Path, after: Duration) -> Vec<Value> {
    let mut child = session_cmd(home).spawn().unwrap();
    let out = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        BufReader::new(out)
            .lines()
            .map_while(Result::ok)
            .filter_map(|l| serde_json::from_str::<Value>(&l).ok())
            .collect::<Vec<_>>()
    });
    let t0 = Instant::now();
    while t0.elapsed() < after {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill(); // SIGKILL
    let _ = child.wait();
    reader.join().unwrap()
}

/// The session folder of `id`, wherever the kill left it.
fn session_dir(home: &Path, id: &str) -> Option<PathBuf> {
    let memories = home.join("memories");
    std::fs::read_dir(&memories)
        .ok()?
        .flatten()
        .map(|u| u.path().join(id))
        .find(|p| p.is_dir())
}

/// `tutor memory check` finds no damage, save a journal record torn by the
/// kill itself (the store reads around it and the next write sets it aside:
/// crash residue that is named, not hidden).
fn check_home(home: &Path, what: &str) {
    let o = run(&["memory", "check", "--json"], home);
    let out = String::from_utf8_lossy(&o.stdout);
    let report: Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| {
        panic!(
            "{what}: memory check printed no report ({e}): {out} {}",
            stderr(&o)
        )
    });
    for f in report["findings"].as_array().unwrap() {
        let damage = f["notice"] == false && f["repaired"] == false;
        let torn = f["problem"]
            .as_str()
            .unwrap_or_default()
            .contains("torn by a crash");
        assert!(!damage || torn, "{what}: memory check found damage: {f}");
    }
}

#[test]
fn a_session_killed_anywhere_keeps_every_finished_turn() {
    let _lock = real_model_lock();
    let home = scratch("kill9");
    link_models(home.path());
    let points: usize = std::env::var("TUTOR_KILL_POINTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let mut seed: u64 = std::env::var("TUTOR_KILL_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap()
                .as_nanos() as u64
        });
    eprintln!("kill points: {points}, TUTOR_KILL_SEED={seed}");
    let mut turns_checked = 0;
    for k in 0..points {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        // One point in each of `points` equal slices of the session, so
        // the model's load, the dialogue, the poses and the ingest are all
        // hit, wherever the random numbers fall.
        let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
        let at = 0.3 + (k as f64 + u) * SPAN_S / points as f64;
        let events = killed_session(home.path(), Duration::from_secs_f64(at));
        let id = events
            .iter()
            .find(|e| e["event"] == "session_start")
            .and_then(|e| e["session_id"].as_str())
            .map(String::from);
        let turns: Vec<&Value> = events.iter().filter(|e| e["event"] == "turn").collect();
        eprintln!(
            "kill {}: at {at:.2} s, {} turns reported",
            k + 1,
            turns.len()
        );
        if let Some(id) = id {
            let dir = session_dir(home.path(), &id).unwrap_or_else(|| {
                panic!("kill {} at {at:.2} s: session {id} has no folder", k + 1)
            });
            let chat = std::fs::read_to_string(dir.join("Raw_Chat.txt")).unwrap_or_default();
            for t in &turns {
                for (who, key) in [("user", "user"), ("tutor", "utterance")] {
                    let said = t[key].as_str().unwrap_or_default().replace('\n', " ");
                    assert!(
                        chat.contains(&format!("{who}: {said}")),
                        "kill {} at {at:.2} s: turn {} ({who}: {said:?}) reported but not on disk:\n{chat}",
                        k + 1,
                        t["turn"]
                    );
                }
                turns_checked += 1;
            }
            if let Ok(s) = std::fs::read_to_string(dir.join("Summary.txt")) {
                assert!(
                    s.starts_with("# General information"),
                    "a whole summary or none: {s}"
                );
            }
        } else {
            assert!(turns.is_empty());
        }
        check_home(home.path(), &format!("after kill {} at {at:.2} s", k + 1));
    }
    // The next session in the same home starts cleanly and finishes.
    let o = session_cmd(home.path())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "the session after the kills: {}",
        stderr(&o)
    );
    check_home(home.path(), "after the last session");
    eprintln!("{points} kills, {turns_checked} reported turns found on disk");
}
