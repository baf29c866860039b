//! The knowledge graph end to end on a fixture: ingest through the real
//! extraction code on a scripted fake model, entity resolution, time, the
//! Cypher executor, exports, forgetting, and the store's failure modes.
//!
//! One contract suite, two backends: every test that is not about the
//! embedded store's files runs on the embedded store (`embedded::…`) and on
//! a real FalkorDB server started for it (`falkordb::…`, queries run
//! natively there). `setup-falkordb.sh` (run by `setup.sh`) fetches the server.

use serde_json::{json, Value};
use std::path::Path;
use tutor_engine::memory::graph::backend::GraphTarget;
use tutor_engine::memory::graph::cypher::{CypherError, QueryOpts};
use tutor_engine::memory::graph::export::{export, Format};
use tutor_engine::memory::graph::extract::LlmExtractor;
use tutor_engine::memory::graph::ingest::Outcome;
use tutor_engine::memory::graph::schema::Schema;
use tutor_engine::memory::graph::store::GraphStore;
use tutor_engine::memory::{graph_path, Memory};
use tutor_engine::testing::falkor::FalkorServer;
use tutor_engine::testing::{FakeEmbedder, FakeLlm, Scratch};
use tutor_engine::trainer::PoseLibrary;

fn tmp(name: &str) -> Scratch {
    Scratch::new(&format!("graph-{name}"))
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Backend {
    Embedded,
    Falkor,
}

/// A test's home, and where its graph lives: the home's own store, or a
/// graph of its own on a FalkorDB server that lives as long as the test.
struct Home {
    dir: Scratch,
    target: GraphTarget,
    _server: Option<FalkorServer>,
}

impl std::ops::Deref for Home {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.dir
    }
}

fn home(name: &str, b: Backend) -> Home {
    let dir = tmp(name);
    match b {
        Backend::Embedded => Home {
            target: GraphTarget::Embedded(graph_path(&dir)),
            dir,
            _server: None,
        },
        Backend::Falkor => {
            let server = FalkorServer::start().unwrap_or_else(|e| panic!("{e}"));
            Home {
                target: GraphTarget::parse(&server.url(name), &dir).unwrap(),
                dir,
                _server: Some(server),
            }
        }
    }
}

fn open(h: &Home, emb: Option<&FakeEmbedder>) -> Memory {
    let emb = emb.map(|e| e as &dyn tutor_engine::memory::embed::Embedder);
    Memory::open_on(h, &h.target, emb, &PoseLibrary::embedded()).unwrap()
}

/// Each named test, once per backend.
macro_rules! on_both {
    ($($name:ident),* $(,)?) => {
        mod embedded {
            $(#[test] fn $name() { super::$name(super::Backend::Embedded) })*
        }
        mod falkordb {
            $(#[test] fn $name() { super::$name(super::Backend::Falkor) })*
        }
    };
}

on_both!(
    shared_concepts_link_users_and_resolution_merges_spellings,
    later_sessions_invalidate_contradicted_facts,
    the_executor_answers_counting_and_grouping_queries,
    bad_queries_say_what_and_where,
    reingest_changes_nothing_and_the_store_survives_reopening,
    sessions_named_alike_for_everyone_stay_apart_per_person,
    a_legacy_shared_session_node_is_split_per_person,
    a_failed_extraction_leaves_the_graph_as_it_was,
    forget_removes_a_person_everywhere,
    exports_parse_in_their_formats,
    recall_by_identity_renders_the_two_hop_subgraph_and_the_current_level,
);

fn session(root: &Path, user: &str, id: &str, level: u8, body: &str, meta: Option<&str>) {
    let d = root.join(user).join(id);
    std::fs::create_dir_all(&d).unwrap();
    let name = format!("{}{}", user[..1].to_uppercase(), &user[1..]);
    std::fs::write(
        d.join("Summary.txt"),
        format!("# General information\nName: {name}\nSession: {id}\nLanguage: en\nTraining level: {level}\n\n{body}"),
    )
    .unwrap();
    if let Some(m) = meta {
        std::fs::write(d.join("Meta_Performance.csv"), m).unwrap();
    }
}

const META_HEAD: &str =
    "pose,success,mean_neck,mean_left_knee,time_to_success_s,time_held_s,frames\n";

/// The memories folder of the fixture, and the fake model's extraction
/// replies in ingest order (sessions sort by id).
fn fixture(root: &Path) -> Vec<Value> {
    session(root, "giulia", "20261101-100000-0000000", 1, "Current sports: swimming three times a week\nPast sports: volleyball\nHobbies: painting and pottery\nOther: works as a nurse",
        Some(&format!("{META_HEAD}mountain,1,5.0,8.0,4.0,10.0,100\nchair,1,9.0,12.0,6.0,10.0,120\ntree,0,20.0,45.0,,3.0,600\n")));
    session(
        root,
        "marco",
        "20261105-100000-0000000",
        1,
        "Current sports: swimming and football\nHobbies: painting\nOther: teacher",
        Some(&format!("{META_HEAD}tree,0,25.0,50.0,,2.0,600\n")),
    );
    session(
        root,
        "giulia",
        "20261201-100000-0000000",
        2,
        "Current sports: cycling\nPast sports: swimming, she stopped\nFeedback: wants harder poses",
        Some(&format!(
            "{META_HEAD}albero,1,6.0,10.0,12.0,10.0,200\nwarrior,0,15.0,30.0,,4.0,600\n"
        )),
    );
    std::fs::write(
        root.join("anna.txt"),
        "Name: Anna\nTraining level: 3\nAnna loves hiking and has a dog.\nPoses done: dancer\n",
    )
    .unwrap();
    let reply = |v: Value| {
        let mut o = json!({"current_sports": [], "past_sports": [], "hobbies": [], "interests": [], "job": [], "feedback": [], "emotions": [], "difficulties": [], "other": []});
        for (k, x) in v.as_object().unwrap() {
            o[k] = x.clone();
        }
        o
    };
    vec![
        reply(
            json!({"current_sports": [{"name": "Swimming", "frequency": "three times a week"}], "past_sports": ["volleyball"], "hobbies": ["painting", "Pottery"], "job": ["nurse"]}),
        ),
        reply(
            json!({"current_sports": [{"name": "swimming", "frequency": "weekly"}, {"name": "football", "frequency": "none"}], "hobbies": ["paintings"], "job": ["teacher"]}),
        ),
        reply(
            json!({"current_sports": [{"name": "cycling", "frequency": "daily"}], "past_sports": ["swimming"], "feedback": ["wants harder poses"], "emotions": ["happy"]}),
        ),
        reply(
            json!({"hobbies": ["hiking"], "other": [{"label": "Pet", "relation": "OWNS", "name": "dog"}, {"label": "Sprot", "relation": "PLAYS", "name": "tennis"}]}),
        ),
    ]
}

fn build(name: &str, b: Backend) -> (Home, Memory) {
    let home = home(name, b);
    let mem_dir = home.join("memories");
    let replies = fixture(&mem_dir);
    let emb = FakeEmbedder { dim: 64 };
    let mut m = open(&home, Some(&emb));
    let mut llm = FakeLlm::new(replies);
    let mut ex = LlmExtractor { llm: &mut llm };
    let mut emb = FakeEmbedder { dim: 64 };
    let r = m
        .ingest(&[mem_dir], &mut ex, Some(&mut emb), &mut |_| {})
        .unwrap();
    assert_eq!(r.failed(), 0, "{r:?}");
    assert_eq!(r.outcomes.len(), 4);
    assert_eq!(llm.remaining(), 0);
    (home, m)
}

fn q(m: &Memory, src: &str) -> Vec<Value> {
    m.graph
        .query(src, &QueryOpts::default())
        .unwrap_or_else(|e| panic!("{src}: {e}"))
        .objects()
        .into_iter()
        .map(by_value)
        .collect()
}

/// Numbers compared by value: FalkorDB's `sum()` is a float even over
/// integers, where the embedded executor keeps an integer.
fn by_value(v: Value) -> Value {
    match v {
        Value::Number(n) => match n.as_f64() {
            Some(f) if f.fract() == 0.0 && f.abs() < 1e15 => json!(f as i64),
            _ => Value::Number(n),
        },
        Value::Array(a) => Value::Array(a.into_iter().map(by_value).collect()),
        Value::Object(o) => Value::Object(o.into_iter().map(|(k, v)| (k, by_value(v))).collect()),
        other => other,
    }
}

fn shared_concepts_link_users_and_resolution_merges_spellings(b: Backend) {
    let (_h, m) = build("shared", b);
    let g = m.graph.graph();
    assert_eq!(g.with_label("Person").len(), 3);
    // "painting" and "paintings" are one hobby linking Giulia and Marco.
    let rows = q(&m, "MATCH (p:Person)-[:ENJOYS]->(h:Hobby) RETURN h.name AS hobby, count(DISTINCT p) AS people ORDER BY people DESC, hobby LIMIT 1");
    assert_eq!(rows, vec![json!({"hobby": "painting", "people": 2})]);
    // Italian "albero" is the tree pose: Giulia has two attempts at one node.
    let rows = q(&m, "MATCH (:Person {name: 'giulia'})-[r:PERFORMED]->(y:YogaPose {name: 'Tree'}) RETURN r.success AS ok ORDER BY ok");
    assert_eq!(rows, vec![json!({"ok": false}), json!({"ok": true})]);
    assert_eq!(
        g.with_label("YogaPose").len(),
        5,
        "mountain chair tree warrior dancer"
    );
    // A misspelt built-in label from the model is the built-in one; a new one is marked custom.
    let rows = q(
        &m,
        "MATCH (p:Person {name: 'Anna'})-[:PRACTISES]->(s:Sport) RETURN s.name AS s",
    );
    assert_eq!(rows, vec![json!({"s": "tennis"})]);
    let rows = q(&m, "MATCH (:Person {name: 'Anna'})-[r:RELATED_TO]->(x:Pet) RETURN x.name AS pet, x.custom AS custom, r.relation AS how");
    assert_eq!(
        rows,
        vec![json!({"pet": "dog", "custom": true, "how": "OWNS"})]
    );
    assert!(Schema::embedded().label("Pet").is_none());
}

fn later_sessions_invalidate_contradicted_facts(b: Backend) {
    let (_h, m) = build("time", b);
    // Giulia stopped swimming: only Marco swims now; history shows both.
    let now = q(
        &m,
        "MATCH (p:Person)-[:PRACTISES]->(:Sport {name: 'swimming'}) RETURN collect(p.name) AS who",
    );
    assert_eq!(now, vec![json!({"who": ["Marco"]})]);
    let hist = m.graph.query("MATCH (p:Person)-[:PRACTISES]->(:Sport {name: 'swimming'}) RETURN p.name AS who ORDER BY who", &QueryOpts { history: true, ..Default::default() }).unwrap().objects();
    assert_eq!(
        hist,
        vec![json!({"who": "Giulia"}), json!({"who": "Marco"})]
    );
    let ended = q(&m, "MATCH (:Person {name: 'Giulia'})-[r:PRACTISES]->(s:Sport) WHERE r.valid = false RETURN s.name AS s, r.ended_in AS e, r.first_seen AS f");
    assert_eq!(
        ended,
        vec![
            json!({"s": "swimming", "e": "20261201-100000-0000000", "f": "20261101-100000-0000000"})
        ]
    );
    // One current level: the new one replaced the old.
    let lvl = q(
        &m,
        "MATCH (:Person {name: 'Giulia'})-[:HAS_LEVEL]->(l:TrainingLevel) RETURN l.level AS level",
    );
    assert_eq!(lvl, vec![json!({"level": 2})]);
    // Missing frequency ("none") does not overwrite or invent one.
    let f = q(&m, "MATCH (:Person {name: 'Marco'})-[r:PRACTISES]->(:Sport {name: 'football'}) RETURN r.frequency AS f");
    assert_eq!(f, vec![json!({"f": null})]);
}

fn the_executor_answers_counting_and_grouping_queries(b: Backend) {
    let (_h, m) = build("exec", b);
    let fails = q(&m, "MATCH (p:Person)-[r:PERFORMED]->(y:YogaPose) WHERE r.success = false RETURN y.name AS pose, count(*) AS fails ORDER BY fails DESC, pose LIMIT 2");
    assert_eq!(
        fails,
        vec![
            json!({"pose": "tree", "fails": 2}),
            json!({"pose": "warrior", "fails": 1})
        ]
    );
    let two = q(&m, "MATCH (p:Person)-[:PRACTISES]->(s:Sport) WITH p, count(s) AS n WHERE n >= 2 RETURN p.name AS name ORDER BY name");
    assert_eq!(
        two,
        vec![json!({"name": "Giulia"}), json!({"name": "Marco"})]
    );
    let jobs = q(&m, "MATCH (p:Person) OPTIONAL MATCH (p)-[:WORKS_AS]->(j:Job) RETURN p.name AS name, j.name AS job ORDER BY name");
    assert_eq!(
        jobs,
        vec![
            json!({"name": "Anna", "job": null}),
            json!({"name": "Giulia", "job": "nurse"}),
            json!({"name": "Marco", "job": "teacher"})
        ]
    );
    // `b <> a`: openCypher never walks one relationship twice in a pattern,
    // FalkorDB does (Giulia would find herself through her own hobby).
    let hop2 = q(&m, "MATCH (a:Person {name: 'Giulia'})-[:ENJOYS]->(:Hobby)<-[:ENJOYS]-(b:Person) WHERE b <> a RETURN DISTINCT b.name AS other");
    assert_eq!(hop2, vec![json!({"other": "Marco"})]);
    let by_level = q(&m, "MATCH (l:TrainingLevel)<-[:HAS_LEVEL]-(p:Person)-[r:PERFORMED]->(y:YogaPose) RETURN l.level AS level, sum(CASE WHEN r.success THEN 1 ELSE 0 END) AS ok, count(r) AS tries ORDER BY level");
    assert_eq!(
        by_level,
        vec![
            json!({"level": 1, "ok": 0, "tries": 1}),
            json!({"level": 2, "ok": 3, "tries": 5}),
            json!({"level": 3, "ok": 1, "tries": 1})
        ]
    );
    let avg = q(&m, "MATCH (p:Person {name: 'Giulia'})-[r:PERFORMED]->(y:YogaPose) WHERE r.mean_error IS NOT NULL RETURN round(avg(r.mean_error), 1) AS e, min(r.time_held_s) AS lo, max(r.frames) AS hi");
    assert_eq!(avg, vec![json!({"e": 16, "lo": 3, "hi": 600})]);
    let none = q(
        &m,
        "MATCH (p:Person)-[:PRACTISES]->(:Sport {name: 'rowing'}) RETURN count(p) AS n",
    );
    assert_eq!(none, vec![json!({"n": 0})]);
    let listed = q(&m, "UNWIND ['tree', 'chair'] AS pose MATCH (y:YogaPose {name: pose}) RETURN y.level AS l ORDER BY l");
    assert_eq!(listed, vec![json!({"l": 1}), json!({"l": 1})]);
}

fn bad_queries_say_what_and_where(b: Backend) {
    let (_h, m) = build("errors", b);
    let g = m.graph.as_ref();
    let query = |src: &str, o: &QueryOpts| g.query(src, o);
    let o = QueryOpts::default();
    match query("MATCH (p:Person RETURN p", &o) {
        Err(CypherError::Syntax { line, col, .. }) => assert_eq!((line, col), (1, 7)),
        other => panic!("{other:?}"),
    }
    match query(
        "MATCH (p:Person)\nCREATE (p)-[:ENJOYS]->(:Hobby {name: 'x'}) RETURN p",
        &o,
    ) {
        Err(CypherError::Write { clause, line, .. }) => {
            assert_eq!((clause.as_str(), line), ("CREATE", 2))
        }
        other => panic!("{other:?}"),
    }
    let e = query("MATCH (p:Sprot) RETURN p", &o).unwrap_err();
    assert!(
        matches!(&e, CypherError::Unknown { kind, name, col: 10, .. } if kind == "label" && name == "Sprot"),
        "{e}"
    );
    assert!(
        e.to_string().contains("Sport"),
        "lists the known labels: {e}"
    );
    let e = query(
        "MATCH (p:Person)-[r:PERFORMED]->(y) WHERE r.sucess RETURN y",
        &o,
    )
    .unwrap_err();
    assert!(
        matches!(&e, CypherError::Unknown { kind, name, .. } if kind == "property" && name == "sucess"),
        "{e}"
    );
    let e = query("MATCH (p:Person)-[:LIKES]->(y) RETURN y", &o).unwrap_err();
    assert!(
        matches!(&e, CypherError::Unknown { kind, .. } if kind == "relationship type"),
        "{e}"
    );
    let e = query("MATCH (p:Person) RETURN q.name", &o).unwrap_err();
    assert!(
        matches!(&e, CypherError::Unknown { kind, .. } if kind == "variable"),
        "{e}"
    );
    let e = query("MATCH (p:Person) DETACH DELETE p", &o).unwrap_err();
    assert!(matches!(e, CypherError::Write { .. }), "{e}");
    let limited = query(
        "MATCH (n) RETURN n",
        &QueryOpts {
            row_limit: 3,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(limited.truncated && limited.rows.len() == 3);
    if b == Backend::Falkor {
        // A server has no cap on the rows a clause makes on the way; its
        // time limit stops a runaway query instead.
        return;
    }
    let e = query(
        "MATCH (a), (b), (c) RETURN count(*)",
        &QueryOpts {
            max_rows: 1000,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(matches!(e, CypherError::TooManyRows(1000)), "{e}");
}

fn reingest_changes_nothing_and_the_store_survives_reopening(b: Backend) {
    let (home, mut m) = build("idem", b);
    let before = canonical(m.graph.graph());
    let file = || std::fs::read(graph_path(&home)).ok();
    let bytes = file();
    let mut llm = FakeLlm::new([]);
    let mut ex = LlmExtractor { llm: &mut llm };
    let mut emb = FakeEmbedder { dim: 64 };
    let r = m
        .ingest(
            &[home.join("memories")],
            &mut ex,
            Some(&mut emb),
            &mut |_| {},
        )
        .unwrap();
    assert!(
        r.outcomes
            .iter()
            .all(|o| matches!(o, Outcome::Unchanged { .. })),
        "{r:?}"
    );
    assert_eq!(r.chunks_added, 0);
    assert_eq!(file(), bytes);
    assert_eq!(canonical(m.graph.graph()), before);
    // The view kept up in place equals the one read again from the store
    // (snapshot + journal, or the server).
    let reopened = home.target.open().unwrap();
    assert_eq!(canonical(reopened.graph()), before);
    if b == Backend::Embedded {
        assert!(
            home.join("graph/graph.journal").exists(),
            "later sessions are journal records"
        );
    }
}

/// A lab's folders: everyone's first session is `s1`. Each person attends a
/// session of their own, and an unchanged re-ingest extracts nothing.
fn sessions_named_alike_for_everyone_stay_apart_per_person(b: Backend) {
    let home = home("s1-everyone", b);
    let mem_dir = home.join("memories");
    for (user, sport) in [("ada", "swimming"), ("bruno", "rowing"), ("carla", "judo")] {
        session(
            &mem_dir,
            user,
            "s1",
            1,
            &format!("Current sports: {sport}"),
            None,
        );
    }
    let reply = |sport: &str| json!({"current_sports": [{"name": sport, "frequency": "weekly"}], "past_sports": [], "hobbies": [], "interests": [], "job": [], "feedback": [], "emotions": [], "difficulties": [], "other": []});
    let mut m = open(&home, None);
    let mut llm = FakeLlm::new([reply("swimming"), reply("rowing"), reply("judo")]);
    let r = m
        .ingest(
            std::slice::from_ref(&mem_dir),
            &mut LlmExtractor { llm: &mut llm },
            None,
            &mut |_| {},
        )
        .unwrap();
    assert_eq!(r.failed(), 0, "{r:?}");
    assert_eq!(
        q(&m, "MATCH (s:Session) RETURN count(s) AS n"),
        vec![json!({"n": 3})],
        "one session node each"
    );
    assert_eq!(
        q(
            &m,
            "MATCH (p:Person)-[:ATTENDED]->(s:Session) WITH s, count(p) AS n RETURN max(n) AS most, min(s.name) AS name"
        ),
        vec![json!({"most": 1, "name": "s1"})]
    );
    let mut none = FakeLlm::new([]);
    let r = m
        .ingest(
            &[mem_dir],
            &mut LlmExtractor { llm: &mut none },
            None,
            &mut |_| {},
        )
        .unwrap();
    assert!(
        r.outcomes
            .iter()
            .all(|o| matches!(o, Outcome::Unchanged { .. })),
        "{r:?}"
    );
}

/// A store written before sessions were keyed per person: Ada's and Bruno's
/// `s1` were one node. Ingesting them again gives each a session of their
/// own, moves their attendance there, and counts each one session.
fn a_legacy_shared_session_node_is_split_per_person(b: Backend) {
    use tutor_engine::memory::graph::model::{Node, Props, StoredEdge};
    use tutor_engine::memory::graph::store::{node_id, ChangeSet};
    let home = home("legacy-s1", b);
    let mem_dir = home.join("memories");
    for (user, sport) in [("ada", "swimming"), ("bruno", "rowing")] {
        session(
            &mem_dir,
            user,
            "s1",
            1,
            &format!("Current sports: {sport}"),
            None,
        );
    }
    let node = |label: &str, key: &str, name: &str| Node {
        id: node_id(label, key),
        label: label.into(),
        props: Props::from_iter([
            ("name".to_string(), json!(name)),
            ("key".to_string(), json!(key)),
        ]),
    };
    let mut m = open(&home, None);
    let attended = |who: &str| StoredEdge {
        from: node_id("Person", who),
        to: node_id("Session", "s1"),
        rel_type: "ATTENDED".into(),
        props: Props::new(),
    };
    m.graph
        .apply(&ChangeSet {
            nodes: vec![
                node("Person", "ada", "Ada"),
                node("Person", "bruno", "Bruno"),
                node("Session", "s1", "s1"),
            ],
            edges: vec![attended("ada"), attended("bruno")],
            ..Default::default()
        })
        .unwrap();
    let reply = |sport: &str| json!({"current_sports": [{"name": sport, "frequency": "weekly"}], "past_sports": [], "hobbies": [], "interests": [], "job": [], "feedback": [], "emotions": [], "difficulties": [], "other": []});
    let mut llm = FakeLlm::new([reply("swimming"), reply("rowing")]);
    let r = m
        .ingest(
            std::slice::from_ref(&mem_dir),
            &mut LlmExtractor { llm: &mut llm },
            None,
            &mut |_| {},
        )
        .unwrap();
    assert_eq!(r.failed(), 0, "{r:?}");
    assert_eq!(
        q(&m, "MATCH (p:Person)-[:ATTENDED]->(s:Session) WITH s, count(p) AS n RETURN max(n) AS most, count(s) AS sessions"),
        vec![json!({"most": 1, "sessions": 2})]
    );
    assert_eq!(
        q(
            &m,
            "MATCH (p:Person) RETURN p.name AS name, p.sessions AS n ORDER BY name"
        ),
        vec![
            json!({"name": "Ada", "n": 1}),
            json!({"name": "Bruno", "n": 1})
        ]
    );
}

fn canonical(g: &tutor_engine::memory::graph::model::Graph) -> (Vec<String>, Vec<String>) {
    let mut n: Vec<String> = g
        .nodes
        .iter()
        .map(|n| format!("{:?} {} {:?}", n.id, n.label, n.props))
        .collect();
    let mut r: Vec<String> = g
        .rels
        .iter()
        .map(|r| {
            format!(
                "{:?} {} {:?} {:?}",
                g.nodes[r.from].id, r.rel_type, g.nodes[r.to].id, r.props
            )
        })
        .collect();
    n.sort();
    r.sort();
    (n, r)
}

#[test]
fn a_journal_record_torn_by_a_crash_is_a_change_that_never_happened() {
    let (home, m) = build("torn", Backend::Embedded);
    let jp = home.join("graph/graph.journal");
    let full = std::fs::read(&jp).unwrap();
    let records = full.iter().filter(|&&b| b == b'\n').count();
    assert!(records >= 2, "{records}");
    // Cut the last record in half.
    let last_start = full[..full.len() - 1]
        .iter()
        .rposition(|&b| b == b'\n')
        .unwrap()
        + 1;
    std::fs::write(&jp, &full[..last_start + (full.len() - last_start) / 2]).unwrap();
    let torn = GraphStore::open(&graph_path(&home)).unwrap();
    assert!(
        torn.graph().person("anna").is_none(),
        "the last session (Anna) is gone"
    );
    assert!(torn.graph().person("marco").is_some());
    let cut = &full[..last_start + (full.len() - last_start) / 2];
    assert_eq!(std::fs::read(&jp).unwrap(), cut, "a reader changes nothing");
    assert_eq!(torn.torn_bytes(), (cut.len() - last_start) as u64);
    // The next write keeps the tail aside and starts on a clean line.
    let mut w = GraphStore::open(&graph_path(&home)).unwrap();
    let one = tutor_engine::memory::graph::store::ChangeSet {
        nodes: vec![tutor_engine::memory::graph::model::Node {
            id: tutor_engine::memory::graph::store::node_id("Sport", "curling"),
            label: "Sport".into(),
            props: Default::default(),
        }],
        ..Default::default()
    };
    w.apply(&one).unwrap();
    let kept: Vec<_> = std::fs::read_dir(home.join("graph"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("graph.journal.torn-"))
        .collect();
    assert_eq!(kept.len(), 1, "{kept:?}");
    assert_eq!(
        std::fs::read(home.join("graph").join(&kept[0])).unwrap(),
        &cut[last_start..]
    );
    assert!(std::fs::read(&jp).unwrap().starts_with(&full[..last_start]));
    drop(w);
    drop(m);
    // A bad record in the middle is corruption, not a crash.
    let mut bad = full.clone();
    bad[10] ^= 1;
    std::fs::write(&jp, &bad).unwrap();
    let e = GraphStore::open(&graph_path(&home))
        .err()
        .expect("corrupt")
        .to_string();
    assert!(
        e.contains("graph.journal is corrupt (record 1 has a bad checksum)"),
        "{e}"
    );
}

fn a_failed_extraction_leaves_the_graph_as_it_was(b: Backend) {
    let (home, mut m) = build("fail", b);
    let file = || std::fs::read(graph_path(&home)).ok();
    let (before, bytes) = (canonical(m.graph.graph()), file());
    let extra = home.join("more");
    session(
        &extra,
        "luca",
        "20261210-100000-0000000",
        1,
        "Hobbies: chess",
        None,
    );
    // The fake has no reply left: extraction fails for this session.
    let mut llm = FakeLlm::new([]);
    let mut ex = LlmExtractor { llm: &mut llm };
    let r = m.ingest(&[extra], &mut ex, None, &mut |_| {}).unwrap();
    assert!(
        matches!(&r.outcomes[0], Outcome::Failed { user, .. } if user == "Luca"),
        "{r:?}"
    );
    assert_eq!(file(), bytes);
    assert_eq!(canonical(home.target.open().unwrap().graph()), before);
    assert!(m.graph.graph().person("luca").is_none());
}

#[test]
fn a_corrupt_store_is_detected_at_open() {
    let (home, _m) = build("corrupt", Backend::Embedded);
    let p = graph_path(&home);
    let mut bytes = std::fs::read(&p).unwrap();
    let n = bytes.len();
    bytes[n - 10] ^= 0x20;
    std::fs::write(&p, &bytes).unwrap();
    let e = GraphStore::open(&p).err().expect("corrupt").to_string();
    assert!(
        e.contains("corrupt") && e.contains("checksum") && e.contains("graph.kg"),
        "{e}"
    );
}

fn forget_removes_a_person_everywhere(b: Backend) {
    let (home, mut m) = build("forget", b);
    let r = m.forget("giulia", &home.join("memories")).unwrap();
    assert!(r.found());
    assert_eq!(r.graph.sessions, 2);
    assert!(r.chunks >= 2);
    assert!(!home.join("memories/giulia").exists());
    assert!(m.graph.graph().person("Giulia").is_none());
    // Marco still shares the painting hobby; Giulia's own concepts are gone.
    assert_eq!(
        q(
            &m,
            "MATCH (h:Hobby {name: 'painting'}) RETURN count(h) AS n"
        ),
        vec![json!({"n": 1})]
    );
    assert_eq!(
        q(&m, "MATCH (h:Hobby {name: 'pottery'}) RETURN count(h) AS n"),
        vec![json!({"n": 0})]
    );
    assert_eq!(
        q(&m, "MATCH (s:Session) RETURN count(s) AS n"),
        vec![json!({"n": 2})]
    );
    let rag = m.rag.as_ref().unwrap();
    assert!(rag.chunks().iter().all(|c| c.user != "Giulia"));
    let reopened = home.target.open().unwrap();
    assert!(reopened.graph().person("giulia").is_none());
    assert_eq!(
        reopened
            .query(
                "MATCH (p:Person) RETURN count(p) AS n",
                &QueryOpts::default()
            )
            .unwrap()
            .objects(),
        vec![json!({"n": 2})]
    );
    assert!(!m.forget("giulia", &home.join("memories")).unwrap().found());
}

#[test]
fn rag_fuses_bm25_and_dense_ranks_and_filters_by_user() {
    let (_h, m) = build("rag", Backend::Embedded);
    let rag = m.rag.as_ref().unwrap();
    let mut emb = FakeEmbedder { dim: 64 };
    use tutor_engine::memory::embed::Embedder;
    let qv = emb
        .embed(&["who likes pottery".to_string()])
        .unwrap()
        .remove(0);
    let hits = rag.search("who likes pottery", &qv, None, 2).unwrap();
    assert_eq!(hits[0].chunk.user, "Giulia");
    assert!(hits[0].bm25_rank.is_some() && hits[0].dense_rank.is_some());
    let only = rag.search("swimming", &qv, Some("marco"), 5).unwrap();
    assert!(!only.is_empty() && only.iter().all(|h| h.chunk.user == "Marco"));
}

fn exports_parse_in_their_formats(b: Backend) {
    let (_h, m) = build("export", b);
    let g = m.graph.graph();
    let cy = export(g, Format::Cypher);
    let statements: Vec<&str> = cy
        .lines()
        .filter(|l| !l.starts_with("//") && !l.trim().is_empty())
        .collect();
    assert_eq!(statements.len(), g.nodes.len() + g.rels.len() + 1);
    for s in &statements {
        open_cypher::parse(s).unwrap_or_else(|e| panic!("{s}: {}", e.render(s)));
    }
    let gm = export(g, Format::Graphml);
    let doc = roxmltree::Document::parse(&gm).unwrap();
    let nodes = doc.descendants().filter(|n| n.has_tag_name("node")).count();
    let edges = doc.descendants().filter(|n| n.has_tag_name("edge")).count();
    assert_eq!((nodes, edges), (g.nodes.len(), g.rels.len()));
    let dot = export(g, Format::Dot);
    let parsed = graphviz_rust::parse(&dot).unwrap_or_else(|e| panic!("{e}"));
    assert!(format!("{parsed:?}").contains("PRACTISES"));
    let js: Value = serde_json::from_str(&export(g, Format::Json)).unwrap();
    assert_eq!(js["nodes"].as_array().unwrap().len(), g.nodes.len());
}

fn recall_by_identity_renders_the_two_hop_subgraph_and_the_current_level(b: Backend) {
    use tutor_engine::memory::graph::recall::GraphRecall;
    use tutor_engine::memory::recall::MemoryRecall;
    let (home, _m) = build("recall", b);
    let r = GraphRecall::new(home.target.clone())
        .recall("giulia")
        .unwrap()
        .unwrap();
    assert_eq!(r.user, "Giulia");
    assert_eq!(r.sessions, 2);
    assert_eq!(r.level, Some(2), "the later session's level");
    assert!(
        r.facts.contains("pottery") && r.facts.contains("cycling"),
        "{}",
        r.facts
    );
    assert!(
        !r.facts.contains("sports now: swimming"),
        "stopped swimming is not current: {}",
        r.facts
    );
    assert!(
        r.facts.contains("enjoys painting: also Marco"),
        "{}",
        r.facts
    );
    assert!(GraphRecall::new(home.target.clone())
        .recall("nobody")
        .unwrap()
        .is_none());
}

/// The server holds what the embedded store holds: the same fixture read
/// back from FalkorDB (attempts, maps, times, custom labels) is the same
/// graph, and the same questions get the same answers natively.
#[test]
fn falkordb_holds_and_answers_what_the_embedded_store_does() {
    use tutor_engine::memory::graph::model::{Node, Props};
    use tutor_engine::memory::graph::store::{node_id, ChangeSet};
    let (_e, mut e) = build("same-e", Backend::Embedded);
    let (fh, mut f) = build("same-f", Backend::Falkor);
    // Text that would end a Cypher string, and text that is not ASCII.
    let odd = "O'Brien \\ \"quoted\"\nnew line ünïcödé 😀 `tick`";
    let cs = ChangeSet {
        nodes: vec![Node {
            id: node_id("Hobby", "odd"),
            label: "Hobby".into(),
            props: Props::from_iter([
                ("name".to_string(), json!(odd)),
                ("key".to_string(), json!("odd")),
                ("list".to_string(), json!(["a", "b'c"])),
                ("f".to_string(), json!(0.1)),
            ]),
        }],
        ..Default::default()
    };
    e.graph.apply(&cs).unwrap();
    f.graph.apply(&cs).unwrap();
    let reread = fh.target.open().unwrap();
    assert_eq!(canonical(reread.graph()), canonical(e.graph.graph()));
    for src in [
        "MATCH (p:Person)-[r:PERFORMED]->(y:YogaPose) RETURN p.name AS who, y.name AS pose, r.success AS ok, r.joint_errors AS j ORDER BY who, pose, ok",
        "MATCH (p:Person {name: 'GIULIA'})-[:PRACTISES]->(s:Sport) RETURN s.name AS s ORDER BY s",
        "MATCH (p:Person)-[:ENJOYS]->(h:Hobby) WHERE h.name = 'Paintings' RETURN p.name AS p ORDER BY p",
        "MATCH (h:Hobby) WHERE h.name STARTS WITH 'O' RETURN h.name AS n, h.custom AS c",
        "MATCH (p:Person)-[r:PRACTISES]->(s) RETURN p, r, s ORDER BY p.name, s.name",
    ] {
        assert_eq!(q(&f, src), q(&e, src), "{src}");
    }
}

/// A server that goes away is a named error, never an empty memory.
#[test]
fn a_lost_graph_server_is_named_and_the_memory_dataset_stays() {
    let (home, m) = build("lost", Backend::Falkor);
    drop(m);
    let Home {
        dir,
        target,
        _server,
    } = home;
    let mut server = _server.unwrap();
    server.stop();
    let e = Memory::open_on(&dir, &target, None, &PoseLibrary::embedded())
        .err()
        .expect("no server");
    assert!(e.is_unreachable(), "{e}");
    let text = e.to_string();
    assert!(
        text.contains("cannot be reached") && text.contains("tutor memory ingest"),
        "{text}"
    );
    assert!(dir.join("memories/giulia").exists());
}

/// A lab's graph nobody has written yet answers as an empty one: counts are
/// 0, not missing rows.
#[test]
fn an_empty_graph_counts_zero_on_both_backends() {
    for b in [Backend::Embedded, Backend::Falkor] {
        let h = home("empty", b);
        let m = open(&h, None);
        assert_eq!(
            q(&m, "MATCH (p:Person) RETURN count(p) AS n"),
            vec![json!({"n": 0})],
            "{b:?}"
        );
        assert_eq!(
            q(&m, "MATCH (p:Person)-[:PRACTISES]->(s:Sport) WITH s, count(p) AS n RETURN max(n) AS most, count(s) AS sports"),
            vec![json!({"most": null, "sports": 0})],
            "{b:?}"
        );
    }
}
