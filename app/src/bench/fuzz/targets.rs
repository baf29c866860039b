//! The parsers under fuzz, each with its seeds (the checkout's real files,
//! so mutations start from inputs that get deep into the parser) and a
//! dictionary of the tokens its grammar turns on. A target checks the
//! properties that are cheap to state beyond "no panic"; a broken one
//! panics, which the harness reports as a crash.

use super::dict::*;
use super::speech;
use super::Outcome;
use crate::tui::keys::{Action, Key, Keymap};
use serde_json::json;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::time::Duration;
use tutor_engine::memory::dataset::summary;
use tutor_engine::memory::graph::cypher::{self, CypherError, QueryOpts};
use tutor_engine::memory::graph::ingest::{plan, Fact};
use tutor_engine::memory::graph::model::Props;
use tutor_engine::memory::graph::resolve::Resolver;
use tutor_engine::memory::graph::schema::Schema;
use tutor_engine::memory::graph::sources::{self, PoseAttempt, SessionDoc};
use tutor_engine::memory::graph::store::GraphStore;
use tutor_engine::session::script::{Event, FrameSource, Script, ScriptError};
use tutor_engine::trainer::{pose, Joint, PoseLibrary};
use tutor_models::fetch::manifest::{Manifest, DEFAULT_MANIFEST};

/// Runs one input.
pub type Runner = Box<dyn FnMut(&[u8]) -> Outcome>;

/// One parser: its seeds, its tokens, and a runner made once per run (the
/// Cypher target builds its graph there, not per input).
pub struct Target {
    pub name: &'static str,
    pub dict: &'static [&'static [u8]],
    /// Built-in seeds plus what `root` (the checkout) holds.
    pub seeds: fn(&Path) -> Vec<Vec<u8>>,
    pub make: fn() -> Runner,
}

pub fn all() -> Vec<Target> {
    vec![
        Target {
            name: "script",
            dict: SCRIPT_DICT,
            seeds: script_seeds,
            make: || Box::new(|b| script(&text(b))),
        },
        Target {
            name: "cypher",
            dict: CYPHER_DICT,
            seeds: cypher_seeds,
            make: cypher_runner,
        },
        Target {
            name: "summary",
            dict: SUMMARY_DICT,
            seeds: summary_seeds,
            make: || Box::new(|b| summary(&text(b))),
        },
        Target {
            name: "pose",
            dict: POSE_DICT,
            seeds: |_| {
                pose::EMBEDDED
                    .iter()
                    .map(|(_, t)| t.as_bytes().to_vec())
                    .collect()
            },
            make: || Box::new(|b| pose_file(&text(b))),
        },
        Target {
            name: "paper_pose",
            dict: PAPER_POSE_DICT,
            seeds: paper_pose_seeds,
            make: || Box::new(|b| paper_pose(&text(b))),
        },
        Target {
            name: "keys",
            dict: KEYS_DICT,
            seeds: |_| KEYS_SEEDS.iter().map(|s| s.as_bytes().to_vec()).collect(),
            make: || Box::new(|b| keys(&text(b))),
        },
        Target {
            name: "manifest",
            dict: MANIFEST_DICT,
            seeds: |_| vec![DEFAULT_MANIFEST.as_bytes().to_vec()],
            make: || Box::new(|b| manifest(&text(b))),
        },
        Target {
            name: "stt",
            dict: STT_DICT,
            seeds: |_| speech::stt_seeds(),
            make: || Box::new(|b| speech::stt(&text(b))),
        },
        Target {
            name: "wav",
            dict: WAV_DICT,
            seeds: |_| speech::wav_seeds(),
            make: || Box::new(speech::wav),
        },
    ]
}

/// Bytes as the text readers see them: files are read as UTF-8, and a
/// mutation that breaks the encoding still leaves text worth parsing.
fn text(b: &[u8]) -> std::borrow::Cow<'_, str> {
    String::from_utf8_lossy(b)
}

/// A count by order of magnitude: signatures that tell "none", "one" and
/// "many" apart without a new one for every count.
pub fn bucket(n: usize) -> u32 {
    usize::BITS - n.leading_zeros()
}

/// The regular files in `dir` whose names end in `ext`, in name order.
fn files(dir: &Path, ext: &str, at_most: usize) -> Vec<Vec<u8>> {
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.to_string_lossy().ends_with(ext))
        .collect();
    paths.sort();
    paths
        .iter()
        .take(at_most)
        .filter_map(|p| std::fs::read(p).ok())
        .filter(|b| b.len() <= 256 * 1024)
        .collect()
}

fn script_seeds(root: &Path) -> Vec<Vec<u8>> {
    let mut out = vec![br#"{"meta": {"title": "t", "lang": "en"}}
{"face": "Marco"}
{"say": "Hi, I'm Marco", "expect": "identify"}
{"frames": {"synth": {"seconds": 14, "errors": {"left_knee": 50}, "fix_after_s": 4}}}
{"hear": "hello.wav", "expect": "identify", "stream": true}
{"frames": {"images": "shots/", "fps": 2}}
{"wait": 5}
"#
    .to_vec()];
    out.extend(files(&root.join("data/scripts"), ".jsonl", 32));
    // The dialogue corpus's development half (the held-out half is never read).
    out.extend(files(&root.join("data/dialogues/dev"), ".jsonl", 12));
    out
}

fn script(text: &str) -> Outcome {
    let s = match Script::parse(Path::new("data/scripts/fuzz.jsonl"), text) {
        Ok(s) => s,
        // Without the field: its name is the input's own key.
        Err(ScriptError::Invalid { message, .. }) => return Outcome::Refused(message),
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    let lines = text.lines().count();
    let mut last = 0;
    let mut kinds = BTreeSet::new();
    for l in &s.events {
        assert!(
            l.line > last && l.line <= lines,
            "event line {} after {last} of {lines}",
            l.line
        );
        last = l.line;
        kinds.insert(match &l.event {
            Event::Say { .. } => "say",
            Event::Face { .. } => "face",
            Event::FaceImage { .. } => "face_image",
            Event::FaceStream(_) => "face_stream",
            Event::Hear { .. } => "hear",
            Event::Frames(FrameSource::Inline(_)) => "inline_frames",
            Event::Frames(FrameSource::File(_)) => "frames_file",
            Event::Frames(FrameSource::Synth(_)) => "synth",
            Event::Frames(FrameSource::Visual(_)) => "visual",
            Event::Wait { .. } => "wait",
        });
    }
    assert!(
        s.intents.keys().all(|l| (1..=lines).contains(l)),
        "an intent outside the script's lines"
    );
    Outcome::Accepted(format!(
        "{kinds:?} meta={} events={}",
        s.meta.lang.is_some() as u8 + 2 * s.meta.facts.is_some() as u8,
        bucket(s.events.len())
    ))
}

fn cypher_seeds(root: &Path) -> Vec<Vec<u8>> {
    let mut out: Vec<Vec<u8>> = [
        "MATCH (p:Person)-[:PRACTISES]->(s:Sport {name: 'swimming'}) RETURN count(DISTINCT p) AS n",
        "MATCH (l:TrainingLevel)<-[:HAS_LEVEL]-(p:Person)-[r:PERFORMED]->(y:YogaPose) WHERE r.success = false \
         RETURN l.level AS level, y.name AS pose, count(*) AS failures ORDER BY failures DESC LIMIT 3",
        "MATCH (p:Person) OPTIONAL MATCH (p)-[:ENJOYS]->(h:Hobby) WITH p, collect(h.name) AS hs \
         UNWIND range(1, 3) AS i RETURN p.name, hs, i ORDER BY p.name SKIP 1 LIMIT 5",
        "RETURN CASE WHEN 1 < 2 THEN [1, 2.5, 'x', null, true] ELSE {a: 1} END AS v",
    ]
    .iter()
    .map(|s| s.as_bytes().to_vec())
    .collect();
    // The queries the model is taught with, and the hardening tests' own.
    for f in ["prompts/qa/cypher.md", "README.md"] {
        let t = std::fs::read_to_string(root.join(f)).unwrap_or_default();
        out.extend(
            t.lines()
                .map(|l| l.trim().trim_matches('`').trim_start_matches("- "))
                .filter(|l| l.starts_with("MATCH") || l.starts_with("RETURN"))
                .map(|l| l.as_bytes().to_vec()),
        );
    }
    let tests = root.join("engine/src/memory/graph/cypher/tests.rs");
    out.extend(string_literals(
        &std::fs::read_to_string(tests).unwrap_or_default(),
    ));
    out
}

/// The string literals in Rust source that hold a Cypher `RETURN`.
fn string_literals(src: &str) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut cur: Option<String> = None;
    let mut chars = src.chars();
    while let Some(c) = chars.next() {
        match (&mut cur, c) {
            (None, '"') => cur = Some(String::new()),
            (Some(s), '\\') => match chars.next() {
                Some('n') => s.push('\n'),
                Some(e) => s.push(e),
                None => {}
            },
            (Some(s), '"') => {
                if s.contains("RETURN") {
                    out.push(s.as_bytes().to_vec());
                }
                cur = None;
            }
            (Some(s), c) => s.push(c),
            (None, _) => {}
        }
    }
    out
}

fn fact(rel: &str, label: &str, name: &str) -> Fact {
    Fact {
        rel_type: rel.into(),
        label: label.into(),
        name: name.into(),
        props: Props::new(),
        custom: false,
    }
}

/// A small population written the way ingest writes sessions, so that
/// queries find people, sports, levels and pose attempts to walk.
fn graph() -> GraphStore {
    let poses = PoseLibrary::embedded();
    let resolver = Resolver::new(&poses);
    let schema = Schema::embedded();
    let mut store = GraphStore::in_memory();
    let people = [
        ("Anna", "swimming", "painting", "music", "teacher", 1u8),
        ("Luca", "football", "chess", "travel", "nurse", 2),
        ("Sara", "tennis", "cooking", "history", "engineer", 3),
        ("Marco", "swimming", "reading", "music", "teacher", 1),
    ];
    for (u, (name, sport, hobby, interest, job, level)) in people.into_iter().enumerate() {
        for s in 0..2 {
            let attempts = poses
                .level(level)
                .iter()
                .enumerate()
                .map(|(i, p)| PoseAttempt {
                    pose: p.name.clone(),
                    success: (i + s + u) % 2 == 0,
                    mean_errors: BTreeMap::from([("left_knee".to_string(), 5.0 * i as f64)]),
                    time_to_success_s: Some(3.0 + i as f64),
                    time_held_s: Some(10.0),
                    frames: Some(300),
                })
                .collect();
            let session = format!("202611{:02}-10000{s}-{u:07}", 1 + u);
            let doc = SessionDoc {
                user: name.into(),
                session: session.clone(),
                language: Some("en".into()),
                level: Some(level),
                summary: format!(
                    "Name: {name}\nSession: {session}\nCurrent sports: {sport}\nHobbies: {hobby}\n"
                ),
                attempts,
                source: "fuzz".into(),
                digest: format!("{u}-{s}"),
                paper: None,
            };
            let mut practises = fact("PRACTISES", "Sport", sport);
            practises.props.insert("frequency".into(), json!("weekly"));
            let facts = [
                practises,
                fact("ENJOYS", "Hobby", hobby),
                fact("INTERESTED_IN", "Interest", interest),
                fact("WORKS_AS", "Job", job),
                fact("FINDS_HARD", "Difficulty", "balance"),
            ];
            let cs = plan(store.graph(), schema, &resolver, &doc, &facts);
            store.apply(&cs).expect("the fuzz graph is written");
        }
    }
    store
}

fn cypher_runner() -> Runner {
    let store = graph();
    // Shorter than the default: a slow query is a finding only when it
    // outruns its own limit, and the watchdog allows 10 s.
    let opts = QueryOpts {
        time_limit: Duration::from_secs(2),
        ..QueryOpts::default()
    };
    Box::new(move |b| {
        let src = text(b);
        let g = store.graph();
        let prepared = cypher::prepare(g, &src).map(|_| ());
        let result = cypher::query(g, &src, &opts);
        match (prepared, result) {
            (Err(p), Err(q)) => {
                assert_eq!(p, q, "prepare and query refuse alike");
                Outcome::Refused(q.to_string())
            }
            (Err(p), Ok(_)) => panic!("prepare refused ({p}) but the query ran"),
            (Ok(()), Err(e)) => {
                assert!(
                    matches!(
                        e,
                        CypherError::Runtime(_)
                            | CypherError::Timeout(_)
                            | CypherError::TooManyRows(_)
                    ),
                    "prepared, yet the query failed before it ran: {e}"
                );
                Outcome::Refused(e.to_string())
            }
            (Ok(()), Ok(r)) => {
                assert!(r.rows.len() <= opts.row_limit, "more rows than the limit");
                assert!(
                    r.rows.iter().all(|row| row.len() == r.columns.len()),
                    "a row's width differs from the columns"
                );
                let _ = (r.table(), r.objects());
                Outcome::Accepted(format!(
                    "cols={} rows={}",
                    r.columns.len(),
                    bucket(r.rows.len())
                ))
            }
        }
    })
}

fn summary_seeds(root: &Path) -> Vec<Vec<u8>> {
    let mut out = vec![
        b"pose,success,mean_neck,mean_left_knee,time_to_success_s,time_held_s,frames\n\
          tree,1,5.0,12.5,8.2,10.0,120\nchair,0,,40.0,,3.5,200\n"
            .to_vec(),
        b"pose,success\ntree,true\n".to_vec(),
    ];
    out.extend(files(&root.join("data/fixtures/summaries"), ".txt", 16));
    let memories = root.join("data/fixtures/memories");
    for user in std::fs::read_dir(memories).into_iter().flatten().flatten() {
        for session in std::fs::read_dir(user.path())
            .into_iter()
            .flatten()
            .flatten()
        {
            out.extend(files(&session.path(), ".txt", 4));
            out.extend(files(&session.path(), ".csv", 4));
        }
    }
    out
}

/// A summary file and a performance table are both `Key: value` / CSV
/// text from the dataset: one input goes through both readers.
fn summary(text: &str) -> Outcome {
    let lines = summary::parse(text);
    for k in lines.keys() {
        assert!(
            !k.is_empty() && k.trim() == k && !k.contains('#'),
            "key {k:?}"
        );
    }
    let fields = summary::fields(text);
    let shape = format!("keys={} fields={}", bucket(lines.len()), fields.len());
    match sources::parse_meta(Path::new("Meta_Performance.csv"), text) {
        Ok(a) => Outcome::Accepted(format!("{shape} attempts={}", bucket(a.len()))),
        Err(e) => Outcome::Refused(format!("{} {shape}", e.message)),
    }
}

fn pose_file(text: &str) -> Outcome {
    match pose::parse(Path::new("data/poses/fuzz.toml"), text) {
        Ok(p) => {
            assert!((1..=3).contains(&p.level), "level {}", p.level);
            for j in Joint::ALL {
                if let Some(t) = p.target(j) {
                    assert!(pose::TARGET_RANGE_DEG.contains(&t), "{j:?} {t}");
                }
            }
            // What an accepted file scores or plays is what the coach and
            // the robot can use: only scored key joints, sendable names.
            for j in p.key() {
                assert!(p.target(j).is_some(), "key joint {j:?} has no target");
            }
            for g in p.gestures.values().flatten() {
                pose::check_sequence_name("gesture", g).unwrap();
            }
            let moves = p.icub.as_ref().map(|i| i.moves().len()).unwrap_or(0);
            Outcome::Accepted(format!(
                "level={} key={} moves={moves} aliases={}",
                p.level,
                p.key().len(),
                bucket(p.aliases.len())
            ))
        }
        Err(e) => Outcome::Refused(e.to_string()),
    }
}

fn paper_pose_seeds(root: &Path) -> Vec<Vec<u8>> {
    let lib = root.join("tests/fixtures/paper_poses");
    let mut out = vec![br#"{"value": {"neck": 90}, "ins": {"english": {"neck": ["Up."]}, "italian": {"neck": "Su."}}, "critical_joints": {"neck": ["testa"]}, "show_correction": {"neck": ["x_head"]}}"#.to_vec()];
    for l in 1..=3 {
        let dir = lib.join(format!("level_{l}"));
        out.extend(files(&dir, ".JSON", 8));
        out.extend(files(&dir, ".json", 8));
    }
    out
}

/// One file of the paper's pose library (`tutor poses import`): what it
/// accepts must make a pose file the library accepts, and read back to the
/// same angles, words and gestures (the TOML is written by hand).
fn paper_pose(text: &str) -> Outcome {
    use tutor_engine::trainer::import::{Angles, Draft};
    let path = Path::new("level_1/fuzz_pose.JSON");
    let mut warnings = Vec::new();
    let angles = Angles::Paper;
    match Draft::read(
        path,
        text,
        1,
        "fuzz",
        Some("fuzz test"),
        angles,
        &mut warnings,
    ) {
        Ok(d) => {
            let p = d
                .finish(path, path, 1)
                .unwrap_or_else(|e| panic!("an accepted file makes a refused pose file: {e}"));
            let spec = &p.spec;
            for (j, v) in &d.targets {
                assert!(*v > -180.0 && *v <= 180.0, "{j:?} {v}");
                assert_eq!(angles.to_tutor(d.file_values[j]), *v, "{j:?}");
                assert_eq!(
                    spec.target(*j).map(f64::to_bits),
                    Some(v.to_bits()),
                    "{j:?}"
                );
            }
            for (j, (en, it)) in &d.corrections {
                let c = &spec.corrections[j.name()];
                assert_eq!((&c.en, &c.it), (&en[0], &it[0]), "{j:?}");
            }
            for (j, g) in &d.gestures {
                assert_eq!(spec.gestures(*j), g.as_slice(), "{j:?}");
            }
            assert_eq!(spec.key(), d.critical.keys().copied().collect::<Vec<_>>());
            Outcome::Accepted(format!(
                "scored={} gestures={} warnings={}",
                spec.scored().len(),
                bucket(spec.gestures.len()),
                bucket(warnings.len())
            ))
        }
        Err(e) => Outcome::Refused(e.to_string()),
    }
}

const KEYS_SEEDS: &[&str] = &[
    "pause = \"space\"\nforce = \"ctrl-f\"\n",
    "quit = \"ctrl-alt-q\"\nhelp = \"f1\"\nscroll_up = \"pageup\"\nscroll_down = \"PageDown\"\n",
    "say = \"enter\"\nskip_pose = \"tab\"\nrepeat_pose = \"backspace\"\nend = \"esc\"\n",
    "approve_mode = \"alt-a\"\napprove_next = \"up\"\nreject_next = \"down\"\nmark = \"F12\"\n",
    "pause = \"p\"\nquit = \"p\"\n",
];

fn keys(text: &str) -> Outcome {
    // The bare key reader too: a binding's string goes through it as typed.
    let single = Key::parse(text.lines().next().unwrap_or_default())
        .map(|k| k.label())
        .is_ok();
    match Keymap::parse(text) {
        Ok(m) => {
            let bound: Vec<Key> = Action::ALL.iter().map(|a| m.key(*a)).collect();
            for (i, k) in bound.iter().enumerate() {
                assert!(!bound[i + 1..].contains(k), "two actions on {}", k.label());
                assert!(!k.label().is_empty(), "a key without a label");
            }
            Outcome::Accepted(format!("single={single}"))
        }
        Err(e) => Outcome::Refused(format!("{e} single={single}")),
    }
}

fn manifest(text: &str) -> Outcome {
    match Manifest::parse(text, Path::new("data/models.toml")) {
        Ok(m) => {
            for s in m.model.iter().flat_map(|e| &e.sources) {
                let _ = s.member_parts();
            }
            Outcome::Accepted(format!("models={}", bucket(m.model.len())))
        }
        Err(e) => Outcome::Refused(e.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    #[test]
    fn the_cypher_graph_has_people_sports_and_attempts_to_walk() {
        let store = super::graph();
        let q = "MATCH (p:Person)-[:PRACTISES]->(s:Sport), (p)-[r:PERFORMED]->(y:YogaPose) \
                 RETURN count(DISTINCT p) AS people, count(DISTINCT s) AS sports, count(r) > 0 AS tried";
        let r = super::cypher::query(store.graph(), q, &Default::default()).unwrap();
        assert_eq!(r.rows, [[json!(4), json!(3), json!(true)]], "{r:?}");
    }

    #[test]
    fn string_literals_holding_cypher_are_found() {
        let src = r#"err("RETURN 1 / 0"); let x = "no"; run("RETURN \"a\"\n")"#;
        let found = super::string_literals(src);
        assert_eq!(
            found,
            vec![b"RETURN 1 / 0".to_vec(), b"RETURN \"a\"\n".to_vec()]
        );
    }
}
