//! Many robots, one memory: two `tutor` processes, each with a home of its
//! own, finish a session at the same moment against one real FalkorDB
//! server (`--graph falkordb://…`); both people, their facts and their
//! sessions are in the one graph, either robot recalls either person, and
//! `tutor forget` on one robot forgets the person for both.

mod common;

use common::{events, last_json, repo, run, scratch, stderr, tutor_bin, Scratch};
use serde_json::{json, Value};
use std::process::{Command, Output};
use tutor_engine::testing::falkor::FalkorServer;
use tutor_engine::SessionEvent;

/// A new user's session as the shipped script has it, for `name` who plays
/// `sport`, and the scripted model's replies for it (the ingest's
/// extraction last).
fn person(home: &Scratch, name: &str, sport: &str) -> (String, String) {
    let script = std::fs::read_to_string(repo().join("data/scripts/new_user.jsonl"))
        .unwrap()
        .replace("Marco", name)
        .replace("football", sport);
    let s = home.join(format!("script-{name}.jsonl"));
    std::fs::write(&s, script).unwrap();
    let replies = [
        json!({"tool": "identify", "name": name, "say": format!("Hi {name}, nice to meet you.")}),
        json!({"tool": "profile", "say": "Do you play any sports?"}),
        json!({"tool": "profile", "say": "Have you done yoga before?"}),
        json!({"tool": "plan", "level": 1, "say": "We start at level one."}),
        json!({"tool": "show_pose", "pose": "mountain", "say": "The mountain pose."}),
        json!({"tool": "show_pose", "pose": "tree", "say": "The tree pose."}),
        json!({"tool": "show_pose", "pose": "chair", "say": "The chair pose."}),
        json!({"tool": "feedback", "say": "How did you like it?"}),
        json!({"tool": "goodbye", "say": format!("Goodbye {name}!")}),
        json!({"hobbies": "cycling", "current_sports": sport, "past_sports": "none", "yoga_experience": "none", "difficulties": "balance", "feedback": "liked it", "other": "none"}),
        json!({"current_sports": [{"name": sport, "frequency": "twice a week"}], "past_sports": [], "hobbies": ["cycling"], "interests": [], "job": [], "feedback": ["liked it"], "emotions": [], "difficulties": ["balance"], "other": []}),
    ];
    let r = home.join(format!("replies-{name}.jsonl"));
    let text: String = replies.iter().map(|v| format!("{v}\n")).collect();
    std::fs::write(&r, text).unwrap();
    (s.display().to_string(), r.display().to_string())
}

fn session(home: &Scratch, url: &str, files: &(String, String), ingest: bool) -> Command {
    let mut c = Command::new(tutor_bin());
    c.args(["--graph", url, "session", "--script", &files.0])
        .args([
            "--stages",
            "model",
            "--fake-llm",
            &files.1,
            "--fake-embedder",
        ])
        .env("TUTOR_HOME", home.path())
        .current_dir(repo());
    if !ingest {
        c.arg("--no-ingest");
    }
    c
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", stderr(o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn rows(home: &Scratch, url: &str, cypher: &str) -> Value {
    let out = ok(&run(
        &["--graph", url, "graph", "query", "--json", cypher],
        home,
    ));
    serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{e}: {out}"))
}

fn recalled(o: &Output) -> Option<tutor_engine::session::event::Recollected> {
    events(o).into_iter().find_map(|e| match e {
        SessionEvent::Recalled { recollection, .. } => recollection,
        _ => None,
    })
}

#[test]
fn two_robots_share_one_memory_on_a_falkordb_server() {
    let server = FalkorServer::start().unwrap_or_else(|e| panic!("{e}"));
    let url = server.url("lab");
    let (a, b) = (scratch("fleet-a"), scratch("fleet-b"));
    let ada = person(&a, "Ada", "rowing");
    let bruno = person(&b, "Bruno", "judo");
    // Both sessions run at once and end (and ingest) within moments of
    // each other.
    let pa = session(&a, &url, &ada, true).output_async();
    let pb = session(&b, &url, &bruno, true).output_async();
    let (oa, ob) = (pa.join().unwrap(), pb.join().unwrap());
    for o in [&oa, &ob] {
        ok(o);
        assert!(
            events(o)
                .iter()
                .any(|e| matches!(e, SessionEvent::Ingest { .. })),
            "not ingested: {}",
            stderr(o)
        );
    }
    // One graph: either home sees both people, their sessions and facts.
    for home in [&a, &b] {
        assert_eq!(
            rows(home, &url, "MATCH (p:Person)-[:ATTENDED]->(s:Session) RETURN p.name AS who, count(s) AS sessions ORDER BY who"),
            json!([{"who": "Ada", "sessions": 1}, {"who": "Bruno", "sessions": 1}])
        );
        assert_eq!(
            rows(home, &url, "MATCH (p:Person)-[:PRACTISES]->(s:Sport) RETURN p.name AS who, s.name AS sport ORDER BY who"),
            json!([{"who": "Ada", "sport": "rowing"}, {"who": "Bruno", "sport": "judo"}])
        );
    }
    // The memory datasets stay where each robot wrote them.
    assert!(a.join("memories/ada").exists() && !a.join("memories/bruno").exists());
    // Identity recall on either robot finds the person the other one met.
    let met_by_b = session(&a, &url, &bruno, false).output().unwrap();
    let r = recalled(&met_by_b)
        .unwrap_or_else(|| panic!("robot A does not know Bruno: {}", ok(&met_by_b)));
    assert!(
        r.user == "Bruno" && r.sessions == 1 && r.facts.contains("judo"),
        "{r:?}"
    );
    let met_by_a = session(&b, &url, &ada, false).output().unwrap();
    let r = recalled(&met_by_a)
        .unwrap_or_else(|| panic!("robot B does not know Ada: {}", ok(&met_by_a)));
    assert!(r.user == "Ada" && r.facts.contains("rowing"), "{r:?}");
    // Forgotten on one robot, forgotten for both.
    ok(&run(&["--graph", &url, "forget", "Bruno"], &a));
    for home in [&a, &b] {
        assert_eq!(
            rows(
                home,
                &url,
                "MATCH (p:Person) RETURN p.name AS who ORDER BY who"
            ),
            json!([{"who": "Ada"}])
        );
    }
    let after = session(&b, &url, &bruno, false).output().unwrap();
    ok(&after);
    assert!(recalled(&after).is_none(), "Bruno is still recalled");
    // Bruno comes back to robot B and is remembered again from then on: B's
    // copy of his forgotten session is removed at its next ingest, never
    // put back; what he said since goes in.
    let first = std::path::PathBuf::from(last_json(&ob)["session_dir"].as_str().unwrap());
    assert!(first.exists());
    let judo_facts = last_line(&bruno.1);
    let back = person(&b, "Bruno", "sailing");
    // The scripted model extracts the session B ran after the forgetting
    // (judo) first, then this one.
    insert_before_last(&back.1, judo_facts);
    let o = session(&b, &url, &back, true).output().unwrap();
    ok(&o);
    assert!(!first.exists(), "the forgotten session is still on robot B");
    assert_eq!(
        rows(
            &b,
            &url,
            "MATCH (p:Person {name: 'Bruno'})-[:ATTENDED]->(s:Session) RETURN count(s) AS n"
        ),
        json!([{"n": 2}]),
        "the two sessions since the forgetting"
    );
    assert_eq!(
        rows(&a, &url, "MATCH (p:Person {name: 'Bruno'})-[:PRACTISES]->(s:Sport) RETURN s.name AS sport ORDER BY sport"),
        json!([{"sport": "judo"}, {"sport": "sailing"}])
    );
    drop(server);
}

/// A robot whose graph server is away finishes its session: the memory is
/// on disk, the ingest waits in the home's queue, and the next ingest after
/// the server is back adds it.
#[test]
fn a_session_goes_on_when_the_graph_server_is_away_and_its_ingest_waits() {
    let mut server = FalkorServer::start().unwrap_or_else(|e| panic!("{e}"));
    let url = server.url("away");
    let home = scratch("fleet-away");
    let carla = person(&home, "Carla", "tennis");
    server.stop();
    let o = session(&home, &url, &carla, true).output().unwrap();
    ok(&o);
    let err = events(&o)
        .into_iter()
        .find_map(|e| match e {
            SessionEvent::IngestError { error, .. } => Some(error),
            _ => None,
        })
        .expect("an ingest error event");
    assert!(err.contains("cannot be reached"), "{err}");
    assert!(home.join("memories/carla").exists());
    let queued = std::fs::read_to_string(home.join("graph/pending-ingest.txt")).unwrap();
    assert!(queued.contains("memories/carla"), "{queued}");
    // The server is back (empty: it kept nothing); Dario's session ingests
    // Carla's first.
    let server = FalkorServer::start().unwrap_or_else(|e| panic!("{e}"));
    let url = server.url("away");
    let dario = person(&home, "Dario", "golf");
    // The scripted model extracts Carla's waiting session first (older).
    insert_before_last(&dario.1, last_line(&carla.1));
    ok(&session(&home, &url, &dario, true).output().unwrap());
    assert_eq!(
        rows(&home, &url, "MATCH (p:Person)-[:PRACTISES]->(s:Sport) RETURN p.name AS who, s.name AS sport ORDER BY who"),
        json!([{"who": "Carla", "sport": "tennis"}, {"who": "Dario", "sport": "golf"}])
    );
    assert!(!home.join("graph/pending-ingest.txt").exists());
}

fn last_line(path: &str) -> String {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .last()
        .unwrap()
        .to_string()
}

/// Another reply for the scripted model, before its last (the extraction
/// of the session it scripts).
fn insert_before_last(path: &str, line: String) {
    let mut lines: Vec<String> = std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    lines.insert(lines.len() - 1, line);
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
}

trait Async {
    fn output_async(self) -> std::thread::JoinHandle<Output>;
}

impl Async for Command {
    fn output_async(mut self) -> std::thread::JoinHandle<Output> {
        std::thread::spawn(move || self.output().expect("tutor runs"))
    }
}
