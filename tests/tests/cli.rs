//! End-to-end tests of the `tutor` binary: bad input, help, and real sessions
//! through the real llama.cpp adapter on the small models `tutor models fetch`
//! obtains (`./setup.sh` fetches them; these tests fail, not skip, without them).

mod common;

use common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use tutor_engine::memory::graph::ingest::Outcome;
use tutor_engine::SessionEvent;

#[test]
fn every_command_explains_itself() {
    let home = scratch("help");
    for args in [
        vec!["--help"],
        vec!["models", "--help"],
        vec!["models", "fetch", "--help"],
        vec!["models", "list", "--help"],
        vec!["session", "--help"],
        vec!["bench", "agent", "--help"],
        vec!["memory", "ingest", "--help"],
        vec!["ask", "--help"],
        vec!["graph", "query", "--help"],
        vec!["graph", "export", "--help"],
        vec!["graph", "schema", "--help"],
        vec!["forget", "--help"],
        vec!["listen", "--help"],
        vec!["pose", "--help"],
        vec!["say", "--help"],
        vec!["face", "enroll", "--help"],
        vec!["face", "identify", "--help"],
    ] {
        let o = run(&args, &home);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(
            text.contains("Usage:") && text.len() > 200,
            "{args:?}: {text}"
        );
    }
}

#[test]
fn a_missing_model_says_to_fetch() {
    let home = scratch("nomodel");
    let o = run(
        &["session", "--script", "data/scripts/new_user.jsonl"],
        &home,
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("run `tutor models fetch`"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_file_that_is_not_gguf_is_refused_with_its_path() {
    let home = scratch("notgguf");
    let fake = home.join("model.gguf");
    std::fs::write(&fake, b"this is not a model at all").unwrap();
    let o = run(
        &[
            "session",
            "--script",
            "data/scripts/new_user.jsonl",
            "--model",
            fake.to_str().unwrap(),
        ],
        &home,
    );
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains(fake.to_str().unwrap()) && e.contains("not a GGUF"),
        "{e}"
    );
}

#[test]
fn a_malformed_script_names_the_line_and_field() {
    let home = scratch("badscript");
    let script = home.join("bad.jsonl");
    std::fs::write(
        &script,
        "{\"say\": \"hi\", \"expect\": \"identify\"}\n\n{\"say\": \"x\", \"expect\": \"dance\"}\n",
    )
    .unwrap();
    let fake = home.join("replies.jsonl");
    std::fs::write(&fake, "").unwrap();
    let o = run(
        &[
            "session",
            "--script",
            script.to_str().unwrap(),
            "--stages",
            "model",
            "--fake-llm",
            fake.to_str().unwrap(),
        ],
        &home,
    );
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("bad.jsonl:3: expect: unknown stage \"dance\""),
        "{e}"
    );
}

#[test]
fn an_unknown_pose_is_refused_with_the_list_of_poses() {
    let home = scratch("badpose");
    let script = home.join("pose.jsonl");
    std::fs::write(
        &script,
        concat!(
            "{\"say\": \"I am Ada\"}\n{\"say\": \"swim\"}\n{\"say\": \"go\"}\n{\"say\": \"ready\"}\n",
            "{\"frames\": {\"synth\": {\"pose\": \"crow\", \"seconds\": 2}}}\n"
        ),
    )
    .unwrap();
    let fake = home.join("replies.jsonl");
    std::fs::write(
        &fake,
        concat!(
            "{\"tool\":\"identify\",\"name\":\"Ada\",\"say\":\"Hi Ada\"}\n",
            "{\"tool\":\"profile\",\"say\":\"Sports?\"}\n",
            "{\"tool\":\"plan\",\"level\":1,\"say\":\"Level one\"}\n",
            "{\"tool\":\"show_pose\",\"pose\":\"mountain\",\"say\":\"Mountain\"}\n"
        ),
    )
    .unwrap();
    let o = run(
        &[
            "session",
            "--script",
            script.to_str().unwrap(),
            "--stages",
            "model",
            "--fake-llm",
            fake.to_str().unwrap(),
        ],
        &home,
    );
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("pose.jsonl:5")
            && e.contains("unknown pose \"crow\"; poses: mountain, tree, chair"),
        "{e}"
    );
}

#[test]
fn the_tiny_real_model_runs_a_whole_session() {
    let _lock = real_model_lock();
    let home = scratch("tiny");
    // The model picks every tool here (`--stages model`), so every turn
    // prompts it and the prefix cache shows.
    let m = model("smollm2-135m-instruct-q4_1.gguf");
    link_models(&home);
    let o = run(
        &[
            "session",
            "--script",
            "data/scripts/stop_early.jsonl",
            "--model",
            m.to_str().unwrap(),
            "--stages",
            "model",
        ],
        &home,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let report = last_json(&o);
    assert_eq!(report["turns"], 7, "{report}");
    assert_eq!(report["annotated"], 7);
    let s = report["interaction_success"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&s));
    assert!(report["latency_ms"]["median"].as_f64().unwrap() > 0.0);
    // The prefix cache works: later turns evaluate only part of the prompt.
    assert!(
        report["prompt_tokens_evaluated"].as_f64().unwrap()
            < report["prompt_tokens_total"].as_f64().unwrap() / 2.0,
        "{report}"
    );
    let dir = PathBuf::from(report["session_dir"].as_str().unwrap());
    for f in ["Raw_Chat.txt", "Raw_Performance.csv", "session.log"] {
        assert!(dir.join(f).is_file(), "{f} missing in {}", dir.display());
    }
    assert!(dir.starts_with(home.join("memories")));
    // Every line before the report is a session event.
    assert!(!events(&o).is_empty());
}

/// `tutor session` on a shipped script, the fake model answering: every
/// line it prints before the report reads as a typed event and writes back
/// as the same bytes.
#[test]
fn a_session_prints_typed_events() {
    let home = scratch("typed");
    let fake = home.join("replies.jsonl");
    std::fs::write(
        &fake,
        concat!(
            "{\"tool\":\"identify\",\"name\":\"Marco\",\"say\":\"Hi Marco, nice to meet you.\"}\n",
            "{\"tool\":\"profile\",\"say\":\"Do you play any sports?\"}\n",
            "{\"tool\":\"profile\",\"say\":\"Have you done yoga before?\"}\n",
            "{\"tool\":\"plan\",\"level\":1,\"say\":\"We start at level one.\"}\n",
            "{\"tool\":\"show_pose\",\"pose\":\"mountain\",\"say\":\"The mountain pose.\"}\n",
            "{\"tool\":\"show_pose\",\"pose\":\"tree\",\"say\":\"The tree pose.\"}\n",
            "{\"tool\":\"show_pose\",\"pose\":\"chair\",\"say\":\"The chair pose.\"}\n",
            "{\"tool\":\"feedback\",\"say\":\"How did you like it?\"}\n",
            "{\"tool\":\"goodbye\",\"say\":\"Goodbye Marco!\"}\n",
            "{\"hobbies\":\"cycling\",\"current_sports\":\"football\",\"past_sports\":\"none\",",
            "\"yoga_experience\":\"none\",\"difficulties\":\"balance\",\"feedback\":\"liked it\",\"other\":\"none\"}\n",
            // The ingest's extraction of that summary: a session whose memory
            // is not written exits non-zero.
            "{\"current_sports\":[{\"name\":\"football\",\"frequency\":\"none\"}],\"past_sports\":[],\"hobbies\":[\"cycling\"],",
            "\"interests\":[],\"job\":[],\"feedback\":[\"liked it\"],\"emotions\":[],\"difficulties\":[\"balance\"],\"other\":[]}\n",
        ),
    )
    .unwrap();
    let o = run(
        &[
            "session",
            "--script",
            "data/scripts/new_user.jsonl",
            "--stages",
            "model",
            "--fake-llm",
            fake.to_str().unwrap(),
            "--robot",
            "sim",
        ],
        &home,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = out.lines().collect();
    let events = events(&o);
    for (ev, line) in events.iter().zip(&lines) {
        assert_eq!(&ev.to_string(), line);
    }
    let turns = events
        .iter()
        .filter(|e| matches!(e, SessionEvent::Turn { .. }))
        .count();
    assert_eq!(turns, 9);
    for (what, seen) in [
        (
            "pose_end",
            events
                .iter()
                .any(|e| matches!(e, SessionEvent::PoseEnd { .. })),
        ),
        (
            "robot",
            events
                .iter()
                .any(|e| matches!(e, SessionEvent::Robot { .. })),
        ),
        (
            "summary",
            events
                .iter()
                .any(|e| matches!(e, SessionEvent::Summary { .. })),
        ),
        (
            "ingest",
            events.iter().any(|e| {
                matches!(
                    e,
                    SessionEvent::Ingest { .. } | SessionEvent::IngestError { .. }
                )
            }),
        ),
    ] {
        assert!(seen, "no {what} event in {out}");
    }
    let report = last_json(&o);
    assert_eq!(report["turns"], 9, "{report}");
}

#[test]
fn the_default_model_follows_the_stages_of_a_new_users_session() {
    let _lock = real_model_lock();
    let home = scratch("default");
    let o = session(
        "data/scripts/new_user.jsonl",
        "qwen2.5-coder-0.5b-instruct-q4_k_m.gguf",
        &home,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let report = last_json(&o);
    assert_eq!(report["turns"], 9, "{report}");
    assert!(
        report["interaction_success"].as_f64().unwrap() >= 0.85,
        "{report}"
    );
    assert_eq!(report["summary_written"], true, "{report}");
    let dir = PathBuf::from(report["session_dir"].as_str().unwrap());
    assert!(
        dir.starts_with(home.join("memories").join("marco")),
        "{}",
        dir.display()
    );
    let summary = std::fs::read_to_string(dir.join("Summary.txt")).unwrap();
    assert!(
        summary.contains("# Interests and activities") && summary.contains("Name: Marco"),
        "{summary}"
    );
    let meta = std::fs::read_to_string(dir.join("Meta_Performance.csv")).unwrap();
    assert_eq!(meta.lines().count(), 4, "three poses: {meta}");
    // The finished session went into the graph and the RAG index.
    let ingest: SessionEvent = serde_json::from_value(report["ingest"].clone()).unwrap();
    let SessionEvent::Ingest {
        outcomes,
        chunks_added,
        ..
    } = &ingest
    else {
        panic!("not ingested: {report}");
    };
    assert!(matches!(outcomes[0], Outcome::Added { .. }), "{ingest}");
    assert!(*chunks_added >= 1, "{ingest}");
    let o = run(
        &[
            "graph",
            "query",
            "MATCH (p:Person {name: 'Marco'})-[r:PERFORMED]->(y:YogaPose) RETURN count(r) AS n",
            "--json",
        ],
        &home,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let rows: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(rows, serde_json::json!([{"n": 3}]));
}

#[test]
fn a_killed_session_keeps_every_finished_turn() {
    let _lock = real_model_lock();
    use std::io::{BufRead, BufReader};
    let home = scratch("kill");
    let m = model("smollm2-135m-instruct-q4_1.gguf");
    let mut child = Command::new(tutor_bin())
        .args([
            "session",
            "--script",
            "data/scripts/new_user.jsonl",
            "--model",
            m.to_str().unwrap(),
        ])
        .env("TUTOR_HOME", &home)
        .current_dir(repo())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let mut turns = Vec::new();
    for line in BufReader::new(stdout).lines() {
        let ev: SessionEvent = serde_json::from_str(&line.unwrap()).unwrap();
        if let SessionEvent::Turn { utterance, .. } = ev {
            turns.push(utterance);
            if turns.len() == 2 {
                child.kill().unwrap();
                break;
            }
        }
    }
    child.wait().unwrap();
    assert_eq!(turns.len(), 2);
    // Wherever the session folder ended up, its chat holds both finished turns.
    let chats: Vec<PathBuf> = walk(&home.join("memories"))
        .into_iter()
        .filter(|p| p.ends_with("Raw_Chat.txt"))
        .collect();
    assert_eq!(chats.len(), 1, "{chats:?}");
    let chat = std::fs::read_to_string(&chats[0]).unwrap();
    for t in &turns {
        assert!(chat.contains(&format!("tutor: {t}")), "{t:?} not in {chat}");
    }
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(walk(&p));
            } else {
                out.push(p);
            }
        }
    }
    out
}
