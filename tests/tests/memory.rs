//! End-to-end tests of long-term memory through the `tutor` binary: ingest,
//! `graph query`, exports, `forget`, bad input, and a real-model extraction
//! and question answering with every method.

mod common;

use common::*;
use serde_json::{json, Value};
use std::path::Path;

fn ok(o: &std::process::Output) -> String {
    assert!(
        o.status.success(),
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&o.stdout),
        stderr(o)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn rows(home: &Path, cypher: &str) -> Value {
    let out = ok(&run(&["graph", "query", cypher, "--json"], home));
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

/// Ingest the fixture memories and plain summaries with the scripted fake
/// extractor and the fake embedder.
fn ingest_fixtures(home: &Path) -> String {
    ok(&run(
        &[
            "memory",
            "ingest",
            "data/fixtures/memories",
            "data/fixtures/summaries",
            "--fake-llm",
            "data/fixtures/extraction_replies.jsonl",
            "--fake-embedder",
        ],
        home,
    ))
}

#[test]
fn ingest_builds_a_graph_that_answers_counting_queries() {
    let home = scratch("mem-count");
    let out = ingest_fixtures(&home);
    assert!(
        out.contains("4 sessions: 4 added, 0 unchanged, 0 failed"),
        "{out}"
    );
    assert_eq!(
        rows(&home, "MATCH (p:Person)-[:PRACTISES]->(s:Sport {name: 'swimming'}) RETURN count(DISTINCT p) AS n, collect(p.name) AS who"),
        json!([{"n": 2, "who": ["Giulia", "Anna"]}])
    );
    assert_eq!(
        rows(&home, "MATCH (p:Person)-[:WORKS_AS]->(:Job {name: 'nurse'}) RETURN p.name AS name ORDER BY name"),
        json!([{"name": "Giulia"}, {"name": "Sara"}])
    );
    // Population: who is interested in music, and do they also paint?
    assert_eq!(
        rows(&home, "MATCH (p:Person)-[:INTERESTED_IN]->(:Interest {name: 'music'}) OPTIONAL MATCH (p)-[:ENJOYS]->(h:Hobby {name: 'painting'}) RETURN count(DISTINCT p) AS music, count(h) AS also_painting"),
        json!([{"music": 2, "also_painting": 1}])
    );
    // Poses from a plain summary count too, by level of the person.
    assert_eq!(
        rows(&home, "MATCH (l:TrainingLevel)<-[:HAS_LEVEL]-(p:Person)-[r:PERFORMED]->(y:YogaPose) WHERE r.success = false RETURN l.level AS level, count(*) AS failures ORDER BY level"),
        json!([{"level": 1, "failures": 3}, {"level": 2, "failures": 1}])
    );
    // Ingesting the same folders again changes nothing.
    let again = ok(&run(
        &[
            "memory",
            "ingest",
            "data/fixtures/memories",
            "data/fixtures/summaries",
            "--no-llm",
            "--fake-embedder",
        ],
        &home,
    ));
    assert!(
        again.contains("4 sessions: 0 added, 4 unchanged, 0 failed"),
        "{again}"
    );
    let table = ok(&run(
        &[
            "graph",
            "query",
            "MATCH (p:Person) RETURN p.name AS name ORDER BY name",
        ],
        &home,
    ));
    assert!(
        table.starts_with("name\n") && table.contains("Luca") && table.contains("(4 rows)"),
        "{table}"
    );
}

#[test]
fn bad_queries_and_bad_stores_fail_clearly() {
    let home = scratch("mem-bad");
    ingest_fixtures(&home);
    let o = run(
        &[
            "graph",
            "query",
            "MATCH (p:Person) SET p.name = 'x' RETURN p",
        ],
        &home,
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("SET at 1:18 is refused: queries are read-only"),
        "{}",
        stderr(&o)
    );
    let o = run(&["graph", "query", "MATCH (p:Persn) RETURN p"], &home);
    assert!(
        stderr(&o).contains("unknown label \"Persn\" at 1:10"),
        "{}",
        stderr(&o)
    );
    let o = run(&["graph", "query", "MATCH (p:Person RETURN p"], &home);
    assert!(
        stderr(&o).contains("invalid Cypher at 1:7"),
        "{}",
        stderr(&o)
    );
    // A malformed summary: an extraction error for that session, the graph as it was.
    let bad = home.join("bad");
    std::fs::create_dir_all(bad.join("zoe/20261212-100000-0000000")).unwrap();
    std::fs::write(
        bad.join("zoe/20261212-100000-0000000/Summary.txt"),
        "Name: Zoe\nHobbies: knitting\n",
    )
    .unwrap();
    std::fs::write(bad.join("replies.jsonl"), "{\"current_sports\": 3}\n").unwrap();
    let before = std::fs::read(home.join("graph/graph.kg")).unwrap();
    let o = run(
        &[
            "memory",
            "ingest",
            bad.join("zoe").to_str().unwrap(),
            "--fake-llm",
            bad.join("replies.jsonl").to_str().unwrap(),
            "--fake-embedder",
        ],
        &home,
    );
    assert!(!o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("FAILED   Zoe 20261212-100000-0000000: extraction"),
        "{out}"
    );
    assert_eq!(std::fs::read(home.join("graph/graph.kg")).unwrap(), before);
    let log = std::fs::read_to_string(home.join("graph/ingest.log")).unwrap();
    assert!(log.contains("\"failed\"") && log.contains("Zoe"), "{log}");
    // A corrupt store is named at open.
    let p = home.join("graph/graph.kg");
    let mut bytes = std::fs::read(&p).unwrap();
    bytes.truncate(bytes.len() / 2);
    std::fs::write(&p, bytes).unwrap();
    let o = run(&["graph", "query", "MATCH (p:Person) RETURN p"], &home);
    assert!(
        stderr(&o).contains("graph.kg is corrupt (checksum mismatch)"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn exports_and_forget() {
    let home = scratch("mem-export");
    ingest_fixtures(&home);
    for (fmt, needle) in [
        ("cypher", "CREATE (:`Person`"),
        ("graphml", "<graphml"),
        ("dot", "digraph tutor"),
        ("json", "\"relationships\""),
    ] {
        let out = home.join(format!("g.{fmt}"));
        ok(&run(
            &[
                "graph",
                "export",
                "--format",
                fmt,
                "--out",
                out.to_str().unwrap(),
            ],
            &home,
        ));
        let text = std::fs::read_to_string(&out).unwrap();
        assert!(
            text.contains(needle),
            "{fmt}: {}",
            &text[..200.min(text.len())]
        );
    }
    let js: Value =
        serde_json::from_str(&std::fs::read_to_string(home.join("g.json")).unwrap()).unwrap();
    assert!(js["nodes"].as_array().unwrap().len() > 20);
    let out = ok(&run(&["forget", "Anna", "--json"], &home));
    let r: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(r["graph"]["sessions"], 1, "{r}");
    assert!(r["chunks"].as_u64().unwrap() >= 1, "{r}");
    assert_eq!(
        rows(
            &home,
            "MATCH (p:Person {name: 'Anna'}) RETURN count(p) AS n"
        ),
        json!([{"n": 0}])
    );
    // Anna's own concepts went; shared ones stayed.
    assert_eq!(
        rows(
            &home,
            "MATCH (h:Hobby {name: 'gardening'}) RETURN count(h) AS n"
        ),
        json!([{"n": 0}])
    );
    assert_eq!(
        rows(
            &home,
            "MATCH (h:Hobby {name: 'painting'}) RETURN count(h) AS n"
        ),
        json!([{"n": 1}])
    );
    let chunks = std::fs::read_to_string(home.join("rag/chunks.json")).unwrap();
    assert!(!chunks.contains("Anna"), "RAG still has Anna");
    let log = std::fs::read_to_string(home.join("graph/ingest.log")).unwrap();
    assert!(!log.contains("Anna") && log.contains("Luca"));
    let again = ok(&run(&["forget", "Anna"], &home));
    assert!(again.contains("nothing is known about \"Anna\""), "{again}");
}

#[test]
fn the_default_model_extracts_facts_and_answers_with_every_method() {
    let _lock = real_model_lock();
    let home = scratch("mem-real");
    link_models(&home);
    let m = model("qwen2.5-coder-0.5b-instruct-q4_k_m.gguf");
    let m = m.to_str().unwrap();
    let out = ok(&run(
        &[
            "memory",
            "ingest",
            "data/fixtures/memories",
            "data/fixtures/summaries",
            "--model",
            m,
            "--json",
        ],
        &home,
    ));
    let last: Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert_eq!(last["added"], 4, "{out}");
    // Real extraction found Giulia's sport and hobbies in her summary.
    assert_eq!(
        rows(
            &home,
            "MATCH (:Person {name: 'Giulia'})-[:PRACTISES]->(s:Sport) RETURN collect(s.name) AS s"
        ),
        json!([{"s": ["swimming"]}])
    );
    let hobbies = rows(
        &home,
        "MATCH (:Person {name: 'Giulia'})-[:ENJOYS]->(h:Hobby) RETURN h.name AS h ORDER BY h",
    );
    assert!(
        hobbies
            .as_array()
            .unwrap()
            .contains(&json!({"h": "painting"})),
        "{hobbies}"
    );
    for method in ["graph-query", "naive-graph", "rag", "hybrid"] {
        for (q, user) in [
            ("What are Giulia's hobbies?", Some("Giulia")),
            ("How many people practise swimming?", None),
        ] {
            let mut args = vec!["ask", q, "--method", method, "--model", m, "--json"];
            if let Some(u) = user {
                args.extend(["--user", u]);
            }
            let a: Value = serde_json::from_str(&ok(&run(&args, &home))).unwrap();
            assert_eq!(a["method"], method);
            assert!(
                !a["answer"].as_str().unwrap().is_empty(),
                "{method} {q}: {a}"
            );
            assert!(
                !a["context"].as_str().unwrap().is_empty(),
                "{method} {q}: {a}"
            );
            assert!(a["timings_ms"]["total"].as_f64().unwrap() > 0.0);
            if method == "graph-query" || method == "hybrid" {
                assert!(a["query"].as_str().unwrap().starts_with("MATCH"), "{a}");
            }
        }
    }
}

/// A lab's folder of the original system's summaries (invented people, both
/// layouts, everyone's sessions named s1, s2): read by code, with no model
/// installed or loaded; levels, poses and sessions per person in the graph;
/// a second ingest extracts nothing.
#[test]
fn the_papers_summaries_ingest_without_a_model() {
    let home = scratch("mem-paper");
    let dir = "data/fixtures/paper/dev";
    let started = std::time::Instant::now();
    let out = ok(&run(&["memory", "ingest", dir, "--fake-embedder"], &home));
    assert!(
        out.contains("40 sessions: 40 added, 0 unchanged, 0 failed"),
        "{out}"
    );
    println!("40 summaries ingested in {:?}", started.elapsed());
    let truth: Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join(dir).join("truth.json")).unwrap(),
    )
    .unwrap();
    let people = truth["people"].as_array().unwrap();
    // Every person's latest level, counted per level.
    let mut want = [0u64; 3];
    for p in people {
        let last = p["sessions"].as_array().unwrap().last().unwrap();
        want[last["level"].as_u64().unwrap() as usize - 1] += 1;
    }
    let got = rows(
        &home,
        "MATCH (p:Person)-[r:HAS_LEVEL]->(l:TrainingLevel) WHERE r.valid RETURN l.level AS level, count(p) AS n ORDER BY level",
    );
    assert_eq!(
        got,
        json!([{"level": 1, "n": want[0]}, {"level": 2, "n": want[1]}, {"level": 3, "n": want[2]}])
    );
    // Sessions per person: nobody attended anyone else's s1.
    let got = rows(
        &home,
        "MATCH (p:Person)-[:ATTENDED]->(s:Session) RETURN s.key AS s, count(DISTINCT p) AS n ORDER BY n DESC LIMIT 1",
    );
    assert_eq!(got[0]["n"], json!(1), "{got}");
    // The original library's poses are poses (marked as not in this
    // library), never sports.
    let got = rows(
        &home,
        "MATCH (y:YogaPose {name: 'granchio'}) RETURN y.in_library AS lib, y.level AS level",
    );
    assert_eq!(got, json!([{"lib": false, "level": 1}]));
    let got = rows(
        &home,
        "MATCH (s:Sport) WHERE s.name IN ['fenicottero', 'aeroplano', 'lottatore', 'guerriero', 'not extensively'] RETURN count(s) AS n",
    );
    assert_eq!(got, json!([{"n": 0}]));
    // Poses done correctly, per person and session, from the two lists.
    let correct: usize = people
        .iter()
        .flat_map(|p| p["sessions"].as_array().unwrap())
        .map(|s| s["poses_correct"].as_array().unwrap().len())
        .sum();
    let got = rows(
        &home,
        "MATCH (p:Person)-[r:PERFORMED]->(y:YogaPose) WHERE r.success RETURN count(r) AS n",
    );
    assert_eq!(got, json!([{"n": correct}]));
    let out = ok(&run(&["memory", "ingest", dir, "--fake-embedder"], &home));
    assert!(
        out.contains("40 sessions: 0 added, 40 unchanged, 0 failed"),
        "{out}"
    );
}
