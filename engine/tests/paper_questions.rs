//! Questions over the paper-layout fixtures (`data/fixtures/paper/`), truth
//! computed from their `truth.json`, answered by graph-query with no model
//! where the code understands the question, and scored exactly: the count
//! and the names. `dev/`, `fresh/` and `fresh2/` (development data, the
//! last two since their one measurement) print what went wrong; `held/` and
//! `fresh3/` and `fresh4/` are measured only.

use std::collections::BTreeMap;
use std::path::Path;
use tutor_engine::eval::paper;
use tutor_engine::eval::questions::Question;
use tutor_engine::eval::score;
use tutor_engine::memory::graph::ingest::NoExtractor;
use tutor_engine::memory::qa::{answer_by_code, AskOpts, Method};
use tutor_engine::memory::Memory;
use tutor_engine::trainer::PoseLibrary;

fn run(part: &str, print: bool) -> (f64, f64, usize, usize) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data/fixtures/paper")
        .join(part);
    let home = tempfile::tempdir().unwrap();
    let poses = PoseLibrary::embedded();
    let mut mem = Memory::open(home.path(), None, &poses).unwrap();
    mem.ingest(
        std::slice::from_ref(&dir),
        &mut NoExtractor,
        None,
        &mut |_| {},
    )
    .unwrap();
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).unwrap()).unwrap();
    let people = paper::people(&truth, &mem.resolver);
    let names: Vec<String> = people.iter().map(|p| p.name.clone()).collect();
    let pop = paper::population(&people);
    let users = paper::user(&people);
    let mut result = Vec::new();
    for (scope, qs) in [("population", &pop), ("user", &users)] {
        let mut by_cat: BTreeMap<String, (usize, usize)> = BTreeMap::new();
        for q in qs.iter() {
            let q: &Question = q;
            let opts = opts(Method::GraphQuery);
            let answer = match answer_by_code(&mem, None, &q.question, &opts) {
                Some(Ok(a)) => a.answer,
                Some(Err(e)) => format!("error: {e}"),
                None => "(not understood: the model would write the query)".into(),
            };
            let s = score::score(&answer, &q.truth, &names);
            let right = s.correct == Some(true)
                && s.precision.is_none_or(|p| p == 1.0)
                && s.recall.is_none_or(|r| r == 1.0);
            let e = by_cat.entry(q.category.clone()).or_default();
            e.0 += usize::from(right);
            e.1 += 1;
            if print && !right {
                println!(
                    "{part} {scope} WRONG: {}\n    answer: {answer}\n    truth:  {}",
                    q.question, q.reference
                );
            }
        }
        let (r, n) = by_cat.values().fold((0, 0), |a, x| (a.0 + x.0, a.1 + x.1));
        println!("{part} {scope}: {r}/{n} exact ({:.3})", r as f64 / n as f64);
        for (c, (r, n)) in &by_cat {
            println!("    {c:<16} {r}/{n}");
        }
        result.push((r, n));
    }
    (
        result[0].0 as f64 / result[0].1 as f64,
        result[1].0 as f64 / result[1].1 as f64,
        result[0].1,
        result[1].1,
    )
}

/// The dev fixtures ingested into a home of their own, with no model.
fn opts(method: Method) -> AskOpts {
    AskOpts::defaults(method)
}

fn dev_memory() -> (tempfile::TempDir, Memory) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/fixtures/paper/dev");
    let home = tempfile::tempdir().unwrap();
    let mut mem = Memory::open(home.path(), None, &PoseLibrary::embedded()).unwrap();
    mem.ingest(&[dir], &mut NoExtractor, None, &mut |_| {})
        .unwrap();
    (home, mem)
}

#[test]
fn counting_listing_and_named_person_questions_are_answered_exactly() {
    let (dp, du, np, nu) = run("dev", true);
    let (hp, hu, hnp, hnu) = run("held", false);
    let (fp, fu, fnp, fnu) = run("fresh", true);
    // Written after the rules fresh/ taught; measured once, read on 2026-12-25.
    let (f2p, f2u, f2np, f2nu) = run("fresh2", true);
    // Measured only: written on 2026-12-25 by a helper who read neither
    // the reader nor any other part.
    let (f3p, f3u, f3np, f3nu) = run("fresh3", true);
    // Measured only: written the same way on 2026-12-25, after fresh3.
    let (f4p, f4u, f4np, f4nu) = run("fresh4", false);
    println!("graph-query exact: dev population {dp:.3} ({np} questions), user {du:.3} ({nu}); held population {hp:.3} ({hnp}), user {hu:.3} ({hnu}); fresh population {fp:.3} ({fnp}), user {fu:.3} ({fnu}); fresh2 population {f2p:.3} ({f2np}), user {f2u:.3} ({f2nu}); fresh3 population {f3p:.3} ({f3np}), user {f3u:.3} ({f3nu}); fresh4 population {f4p:.3} ({f4np}), user {f4u:.3} ({f4nu})");
    assert!(np >= 40, "at least 40 population questions on dev: {np}");
    assert!(
        dp >= 0.9 && du >= 0.9,
        "dev: population {dp:.3}, user {du:.3}"
    );
    assert!(
        hp >= 0.85 && hu >= 0.85,
        "held: population {hp:.3}, user {hu:.3}"
    );
}

/// A question about someone memory does not know says so, by every method,
/// with no model; a known person's first name alone, in lowercase, or with
/// a letter wrong is that person.
#[test]
fn people_are_resolved_by_name_and_strangers_are_named() {
    let (_home, mem) = dev_memory();
    for method in Method::ALL {
        let opts = opts(method);
        let a = answer_by_code(
            &mem,
            None,
            "Which sports does Zoe Hartmann practise?",
            &opts,
        )
        .expect("answered by code")
        .unwrap();
        assert!(
            a.answer.contains("no memory of anyone called Zoe Hartmann"),
            "{method:?}: {}",
            a.answer
        );
    }
    let g = mem.graph.graph();
    use tutor_engine::memory::planner::{people_named, Who};
    for q in [
        "What are Sofia Ferraro's hobbies?",
        "what are sofia ferraro's hobbies?",
        "What are Sofia Ferarro's hobbies?",
        "What does Sofia like?",
    ] {
        assert_eq!(
            people_named(g, q),
            vec![Who::Known("Sofia Ferraro".into())],
            "{q}"
        );
    }
    assert!(people_named(g, "How many people practise dancing?").is_empty());
}

#[test]
fn a_full_name_that_shares_only_a_first_name_is_someone_else() {
    let (_home, mem) = dev_memory();
    use tutor_engine::memory::planner::{people_named, Who};
    let g = mem.graph.graph();
    assert_eq!(
        people_named(g, "What are Marco Rossi's hobbies?"),
        vec![Who::Unknown("Marco Rossi".into())]
    );
    assert_eq!(
        people_named(g, "What are Marco's hobbies?"),
        vec![Who::Known("Marco Gallo".into())]
    );
}

/// Shapes the code was not written for go to the model (`None`), never to a
/// confident wrong answer; a first name that differs is someone else.
#[test]
fn unwritten_shapes_are_left_to_the_model() {
    let (_home, mem) = dev_memory();
    use tutor_engine::memory::planner::{people_named, plan, Understood, Who};
    let g = mem.graph.graph();
    for q in [
        "Who doesn't play football anymore?",
        "Who has never played football?",
        "Who did not do the albero pose correctly?",
        "How many beginners play tennis?",
        "Who else plays tennis besides Sofia Ferraro?",
        "Which poses did Sofia not do correctly?",
        // Two conditions, or a second one the code has no filter for: the
        // first one alone was answered as exact (2026-12-25).
        "Which people never did yoga and are advanced?",
        "Which people play tennis and also run?",
        "Who is neither a beginner nor advanced?",
        "Who enjoys reading and cooking?",
        "Is anyone who is interested in reading also interested in cooking?",
        "Who is a beginner but speaks Italian?",
    ] {
        assert_eq!(plan(g, &mem.resolver, q, None), None, "{q}");
    }
    for q in [
        "Who speaks French?",
        "Who enjoys Reading?",
        "Which users practise Nordic Walking?",
    ] {
        assert!(
            !matches!(
                plan(g, &mem.resolver, q, None),
                Some(Understood::Unknown(_))
            ),
            "{q}"
        );
    }
    assert_eq!(
        people_named(g, "Which sports does Sofio Ferraro practise?"),
        vec![Who::Unknown("Sofio Ferraro".into())]
    );
    match plan(g, &mem.resolver, "Which sports does Sofia like?", None) {
        Some(Understood::Planned(p)) => assert!(p.cypher.contains("PRACTISES"), "{}", p.cypher),
        other => panic!("{other:?}"),
    }
}

/// "Who does not practise swimming?" is everyone but the swimmers, by code:
/// the complement of the positive question's rows, for a sport, a pastime, a
/// language and a level, in both languages.
#[test]
fn a_filter_turned_round_lists_everyone_else() {
    let (_home, mem) = dev_memory();
    let opts = opts(Method::GraphQuery);
    let names = |q: &str| -> Vec<String> {
        let a = answer_by_code(&mem, None, q, &opts)
            .unwrap_or_else(|| panic!("{q}: not understood"))
            .unwrap();
        let mut v: Vec<String> = a
            .rows
            .unwrap()
            .iter()
            .filter_map(|r| r["name"].as_str().map(str::to_string))
            .collect();
        v.sort();
        v
    };
    let everyone: Vec<String> = {
        let r = mem
            .graph
            .query(
                "MATCH (p:Person) RETURN p.name AS name",
                &Default::default(),
            )
            .unwrap();
        let mut v: Vec<String> = r
            .objects()
            .iter()
            .filter_map(|r| r["name"].as_str().map(str::to_string))
            .collect();
        v.sort();
        v
    };
    for (yes, no) in [
        ("Who practises swimming?", "Who does not practise swimming?"),
        ("Who enjoys reading?", "Which people don't enjoy reading?"),
        (
            "How many people speak Italian?",
            "How many people do not speak Italian?",
        ),
        ("Who is a beginner?", "Who is not a beginner?"),
        ("Chi pratica il nuoto?", "Chi non pratica il nuoto?"),
    ] {
        let (y, n) = (names(yes), names(no));
        assert!(!y.is_empty() && !n.is_empty(), "{yes}: {y:?}; {no}: {n:?}");
        let mut both: Vec<String> = y.iter().chain(&n).cloned().collect();
        both.sort();
        assert_eq!(both, everyone, "{yes} / {no}");
    }
}

/// A model-written query: two patterns joined by AND become one MATCH and
/// its rows say the count and the names; an invalid query is written once
/// by default and said to have failed, without a model's answer.
#[test]
fn model_queries_are_repaired_answered_from_rows_or_said_to_fail() {
    use serde_json::json;
    use tutor_engine::memory::qa::ask_by_model;
    use tutor_engine::testing::llm::FakeLlm;
    let (_home, mem) = dev_memory();
    let q = "Who swims and has a hobby?";
    let mut llm = FakeLlm::new([
        json!("(p:Person)-[:PRACTISES]->(s:Sport {name: 'swimming'}) AND (p)-[:ENJOYS]->(h:Hobby) RETURN count(DISTINCT p) AS people, collect(DISTINCT p.name) AS names"),
    ]);
    let a = ask_by_model(&mut llm, &mem, None, q, &opts(Method::GraphQuery)).unwrap();
    assert_eq!(a.query_attempts, 1, "{a:?}");
    assert!(
        a.query.as_deref().unwrap().contains("}), (p)-[:ENJOYS]"),
        "{a:?}"
    );
    let n = a.rows.as_ref().unwrap()[0]["people"].as_u64().unwrap();
    assert!(
        n > 0 && a.answer.starts_with(&format!("{n} people: ")),
        "{}",
        a.answer
    );
    let bad = json!("(p:Person) WHERE p.name NOT IN (SELECT 1) RETURN p");
    let mut llm = FakeLlm::new([bad.clone(), bad.clone()]);
    let a = ask_by_model(&mut llm, &mem, None, q, &opts(Method::GraphQuery)).unwrap();
    assert!(a.query_error.is_some() && a.query_attempts == 1, "{a:?}");
    assert!(
        a.answer.starts_with("I could not turn that question"),
        "{}",
        a.answer
    );
    assert_eq!(llm.remaining(), 1, "one query written, no answer sampled");
    let mut two = opts(Method::GraphQuery);
    two.query_attempts = 2;
    let mut llm = FakeLlm::new([bad.clone(), bad]);
    let a = ask_by_model(&mut llm, &mem, None, q, &two).unwrap();
    assert_eq!((a.query_attempts, llm.remaining()), (2, 0), "{a:?}");
}
