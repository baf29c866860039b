//! Hostile and clumsy input at the CLI's edge (issue 18): each case is
//! refused with a message that says what and where, and nothing is lost or
//! replaced. No model is needed: every refusal comes before one would load.

mod common;

use common::{run, scratch, stderr, tutor_bin};
use std::os::unix::fs::FileTypeExt;
use std::path::Path;
use std::process::Command;

fn mkfifo(p: &Path) -> bool {
    Command::new("mkfifo")
        .arg(p)
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
fn without_any_home_nothing_is_written_to_the_current_folder() {
    let dir = scratch("no-home");
    let o = Command::new(tutor_bin())
        .args(["models", "list"])
        .env_clear()
        .env("PATH", std::env::var_os("PATH").unwrap_or_default())
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("HOME is unset") && e.contains("TUTOR_HOME"),
        "{e}"
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn a_wav_output_that_is_not_a_file_is_refused_not_replaced() {
    let dir = scratch("say-fifo");
    let fifo = dir.path().join("out.wav");
    if !mkfifo(&fifo) {
        eprintln!("skipped: no mkfifo here");
        return;
    }
    let o = run(
        &["say", "hello", "--wav", fifo.to_str().unwrap()],
        dir.path(),
    );
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("not a regular file") && e.contains("out.wav"),
        "{e}"
    );
    let ft = std::fs::symlink_metadata(&fifo).unwrap().file_type();
    assert!(ft.is_fifo(), "the FIFO is still a FIFO");
}

#[test]
fn errors_say_each_cause_once() {
    let dir = scratch("once");
    // espeak-ng speaks when the home has no Piper: no model needed.
    let o = run(
        &["say", "hi", "--wav", "/nonexistent/folder/x.wav"],
        dir.path(),
    );
    assert!(!o.status.success());
    let e = stderr(&o);
    let last = e.lines().last().unwrap_or_default();
    assert!(last.starts_with("error:"), "{e}");
    assert_eq!(last.matches("os error 2").count(), 1, "{last}");
    assert_eq!(
        last.matches("/nonexistent/folder/x.wav").count(),
        1,
        "{last}"
    );
}

/// Three `tutor memory ingest` runs on one home at the same moment: each
/// waits for the one before (the lock on the home), and every person's
/// graph facts and RAG chunks are there at the end. Without the lock each
/// wrote back the store it had read, and the last one won.
#[test]
fn concurrent_ingests_on_one_home_lose_nothing() {
    let home = scratch("concurrent");
    let sources = [
        "data/fixtures/memories",
        "data/fixtures/summaries",
        "data/dialogues/memories",
    ];
    let children: Vec<_> = sources
        .iter()
        .map(|src| {
            Command::new(tutor_bin())
                .args(["memory", "ingest", src, "--no-llm", "--fake-embedder"])
                .env("TUTOR_HOME", home.path())
                .current_dir(common::repo())
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let o = run(
        &[
            "graph",
            "query",
            "MATCH (p:Person) RETURN p.name AS name ORDER BY name",
            "--json",
        ],
        home.path(),
    );
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let names: Vec<String> = rows
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["name"].as_str().unwrap().to_lowercase())
        .collect();
    for who in ["harriet", "declan", "ornella", "ettore", "giulia", "anna"] {
        assert!(names.iter().any(|n| n == who), "{who} is in {names:?}");
    }
    let chunks = std::fs::read_to_string(home.path().join("rag/chunks.json")).unwrap();
    for who in ["harriet", "declan", "ornella", "ettore", "giulia", "anna"] {
        assert!(
            chunks.to_lowercase().contains(&format!("\"{who}\"")),
            "{who} has chunks"
        );
    }
}
