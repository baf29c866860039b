//! The virtual study end to end on the real default models: `tutor eval
//! study --quick` then `tutor eval qa --quick`, and `tutor eval users`.

mod common;
use common::*;
use serde_json::Value;
use std::path::Path;

fn ok(o: &std::process::Output) -> Value {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        stderr(o)
    );
    last_json(o)
}

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    // Only for counting rows and reading simple cells: quoted cells may hold commas.
    let text = std::fs::read_to_string(path).unwrap();
    let mut rows = Vec::new();
    let mut cell = String::new();
    let mut row = Vec::new();
    let mut quoted = false;
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                cell.push('"');
            }
            ('"', _) => quoted = !quoted,
            (',', false) => row.push(std::mem::take(&mut cell)),
            ('\n', false) => {
                row.push(std::mem::take(&mut cell));
                rows.push(std::mem::take(&mut row));
            }
            _ => cell.push(c),
        }
    }
    rows
}

#[test]
fn a_quick_study_then_its_report_on_the_default_models() {
    let _g = real_model_lock();
    let home = scratch("eval");
    link_models(&home);
    let study = home.join("study");
    let o = run(
        &[
            "eval",
            "study",
            "--quick",
            "--seed",
            "3",
            "--out",
            study.to_str().unwrap(),
        ],
        &home,
    );
    let v = ok(&o);
    let s = &v["summary"];
    assert_eq!(s["users"], 2, "{v}");
    let record: Value =
        serde_json::from_str(&std::fs::read_to_string(study.join("study.json")).unwrap()).unwrap();
    let users = record["users"].as_array().unwrap();
    assert_eq!(users.len(), 2);
    let mut attempts = 0;
    for u in users {
        let dir = u["session_dir"]
            .as_str()
            .unwrap_or_else(|| panic!("no session: {u}"));
        let dir = Path::new(dir);
        assert!(dir.join("Raw_Chat.txt").is_file() && dir.join("session.log").is_file());
        // Every drawn outcome is what the real trainer recorded from the frames.
        let draws = u["draws"].as_array().unwrap();
        if draws.is_empty() {
            continue;
        }
        let meta = std::fs::read_to_string(dir.join("Meta_Performance.csv")).unwrap();
        for (d, line) in draws.iter().zip(meta.lines().skip(1)) {
            let cells: Vec<&str> = line.split(',').collect();
            assert_eq!(cells[0], d["pose"].as_str().unwrap(), "{meta}");
            let success = cells[1] == "1";
            assert_eq!(success, d["success"].as_bool().unwrap(), "{d} vs {line}");
            attempts += 1;
        }
        // The oracle judged every tutor turn.
        assert_eq!(u["report"]["oracle_judged"], u["report"]["turns"], "{u}");
    }
    assert!(
        attempts > 0,
        "no pose was attempted in either session: {record}"
    );
    let turns: u64 = users
        .iter()
        .map(|u| u["report"]["turns"].as_u64().unwrap())
        .sum();
    assert!(s["turns_judged"].as_u64().unwrap() == turns);
    assert!(std::fs::read_to_string(study.join("study.md"))
        .unwrap()
        .contains("interaction success"));
    // The graph was built from the sessions.
    let people = run(
        &[
            "graph",
            "query",
            "MATCH (p:Person) RETURN p.name AS name",
            "--json",
        ],
        &study.join("home"),
    );
    let people = ok(&people);
    assert!(people.as_array().is_some_and(|a| !a.is_empty()), "{people}");

    let qa = home.join("qa");
    let o = run(
        &[
            "eval",
            "qa",
            "--study",
            study.to_str().unwrap(),
            "--quick",
            "--methods",
            "all",
            "--out",
            qa.to_str().unwrap(),
            "--judge-model-id",
            "qwen2.5-coder-0.5b-instruct",
        ],
        &home,
    );
    let v = ok(&o);
    let rows = csv_rows(&qa.join("results.csv"));
    let header = &rows[0];
    let questions: Value =
        serde_json::from_str(&std::fs::read_to_string(qa.join("questions.json")).unwrap()).unwrap();
    let nq = questions.as_array().unwrap().len();
    assert!(nq >= 4, "{questions}");
    assert_eq!(rows.len() - 1, nq * 4, "one row per question and method");
    assert_eq!(v["rows"].as_u64().unwrap() as usize, nq * 4);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let judged = rows[1..]
        .iter()
        .filter(|r| !r[col("faithfulness_grounded")].is_empty())
        .count();
    assert!(judged > 0, "the judge scored nothing: {rows:?}");
    let exact = rows[1..]
        .iter()
        .filter(|r| !r[col("correct")].is_empty())
        .count();
    assert!(exact > 0, "no countable question was scored");
    let md = std::fs::read_to_string(qa.join("report.md")).unwrap();
    for want in [
        "| RAG | 0.82 |",
        "Exact accuracy",
        "The study run",
        "QA wall time",
    ] {
        assert!(md.contains(want), "report lacks {want:?}:\n{md}");
    }
    for chart in [
        "faithfulness_user.svg",
        "faithfulness_population.svg",
        "accuracy.svg",
    ] {
        let svg = std::fs::read_to_string(qa.join(chart)).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("<rect"), "{chart}");
    }
    let _ = std::fs::remove_dir_all(&home);
}

#[test]
fn eval_users_writes_valid_new_bios_and_errors_are_clear() {
    let _g = real_model_lock();
    let home = scratch("eval-users");
    link_models(&home);
    let out = home.join("users");
    let o = run(
        &[
            "eval",
            "users",
            "--n",
            "1",
            "--seed",
            "2",
            "--out",
            out.to_str().unwrap(),
        ],
        &home,
    );
    let v = ok(&o);
    let written = v["written"].as_array().unwrap();
    assert_eq!(written.len(), 1);
    // What was written loads as a bio (validated) beside the shipped ones.
    let o = run(
        &[
            "eval",
            "study",
            "--users",
            out.to_str().unwrap(),
            "--limit",
            "0",
            "--out",
            home.join("s").to_str().unwrap(),
        ],
        &home,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let bad = home.join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("x.toml"), "name = \"Solo\"\nage = 7\n").unwrap();
    let o = run(
        &[
            "eval",
            "study",
            "--users",
            bad.to_str().unwrap(),
            "--out",
            home.join("s2").to_str().unwrap(),
        ],
        &home,
    );
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("x.toml") && e.contains("missing field"), "{e}");
    let _ = std::fs::remove_dir_all(&home);
}
