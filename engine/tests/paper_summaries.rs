//! The original system's summaries (`data/fixtures/paper/`, invented people
//! in the paper's two layouts, written apart from the reader) read by code,
//! scored field by field against the fixtures' `truth.json`. `dev/` prints
//! what was missed or invented; `held/` and `fresh/` (written later, by a
//! helper who had read neither the reader nor `held/`) are for measuring
//! only and print totals.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tutor_engine::memory::graph::ingest::Fact;
use tutor_engine::memory::graph::lexicon::{find_all, HOBBIES, SPORTS};
use tutor_engine::memory::graph::prose;
use tutor_engine::memory::graph::resolve::Resolver;
use tutor_engine::memory::graph::sources;
use tutor_engine::trainer::PoseLibrary;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/fixtures/paper")
}

#[derive(Default, Debug)]
struct Tally {
    tp: usize,
    fp: usize,
    fn_: usize,
}

impl Tally {
    fn recall(&self) -> f64 {
        self.tp as f64 / (self.tp + self.fn_).max(1) as f64
    }
    fn precision(&self) -> f64 {
        self.tp as f64 / (self.tp + self.fp).max(1) as f64
    }
}

/// A sport's or hobby's stored name, as the reader would store it.
fn canonical(table: &[(&'static str, &[&str])], s: &str) -> String {
    let l = s.to_lowercase();
    match find_all(table, &l).as_slice() {
        [(_, _, n)] => n.to_string(),
        _ => l,
    }
}

fn words(s: &str) -> Vec<String> {
    s.to_lowercase()
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| w.len() > 3)
        .map(|w| w.chars().take(5).collect())
        .collect()
}

fn same_hobby(truth: &str, got: &str) -> bool {
    let (t, g) = (canonical(HOBBIES, truth), canonical(HOBBIES, got));
    t == g || {
        let tw = words(&t);
        words(&g).iter().any(|w| tw.contains(w))
    }
}

/// Count matches of `truth` in `got` with `same`, each item used once.
fn score<T, G>(
    tally: &mut Tally,
    truth: &[T],
    got: &[G],
    same: impl Fn(&T, &G) -> bool,
) -> Vec<usize> {
    let mut used = vec![false; got.len()];
    let mut missed = Vec::new();
    for (i, t) in truth.iter().enumerate() {
        match (0..got.len()).find(|&j| !used[j] && same(t, &got[j])) {
            Some(j) => {
                used[j] = true;
                tally.tp += 1;
            }
            None => {
                tally.fn_ += 1;
                missed.push(i);
            }
        }
    }
    tally.fp += used.iter().filter(|u| !**u).count();
    missed
}

fn strs(v: &Value) -> Vec<String> {
    v.as_array()
        .map(|a| {
            a.iter()
                .filter_map(|x| x.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

fn by<'f>(facts: &'f [Fact], label: &str, current: Option<bool>) -> Vec<&'f Fact> {
    facts
        .iter()
        .filter(|f| f.label == label)
        .filter(|f| current.is_none_or(|c| f.props.get("current") == Some(&Value::Bool(c))))
        .collect()
}

fn missed(say: &mut Vec<String>, field: &str, n: Vec<String>, extra: Vec<String>) {
    for m in n {
        say.push(format!("{field} missed: {m}"));
    }
    for x in extra {
        say.push(format!("{field} invented: {x}"));
    }
}

fn run(part: &str, print_misses: bool) -> BTreeMap<&'static str, Tally> {
    let dir = root().join(part);
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).unwrap()).unwrap();
    let (docs, errors) = sources::collect(std::slice::from_ref(&dir));
    assert!(errors.is_empty(), "{errors:?}");
    let resolver = Resolver::new(&PoseLibrary::embedded());
    let mut t: BTreeMap<&'static str, Tally> = BTreeMap::new();
    let mut sessions = 0;
    for person in truth["people"].as_array().unwrap() {
        let folder = person["folder"].as_str().unwrap();
        for s in person["sessions"].as_array().unwrap() {
            sessions += 1;
            let sid = s["session"].as_str().unwrap();
            let doc = docs
                .iter()
                .find(|d| {
                    d.source
                        .parent()
                        .unwrap()
                        .ends_with(format!("{folder}/{sid}"))
                })
                .unwrap_or_else(|| panic!("{folder}/{sid} not read"));
            let mut say = Vec::new();
            let p = doc
                .paper
                .as_ref()
                .unwrap_or_else(|| panic!("{folder}/{sid}: not read as a paper summary"));
            let mut exact = |field: &'static str, ok: bool, what: String| {
                let e = t.entry(field).or_default();
                if ok {
                    e.tp += 1
                } else {
                    e.fn_ += 1;
                    say.push(format!("{field}: {what}"));
                }
            };
            exact(
                "name",
                doc.user == person["name"].as_str().unwrap(),
                doc.user.clone(),
            );
            exact(
                "language",
                doc.language.as_deref() == s["language"].as_str(),
                format!("{:?}", doc.language),
            );
            exact(
                "level",
                doc.level.map(u64::from) == s["level"].as_u64(),
                format!("{:?}", doc.level),
            );
            let practiced = strs(&s["poses_practiced"]);
            let correct = strs(&s["poses_correct"]);
            let got: Vec<(String, bool)> = doc
                .attempts
                .iter()
                .map(|a| (a.pose.clone(), a.success))
                .collect();
            let want: Vec<(String, bool)> = practiced
                .iter()
                .map(|p| (p.clone(), correct.contains(p)))
                .collect();
            exact("poses", got == want, format!("{got:?}"));

            let facts = prose::facts(p, &resolver);
            // Sports, current and past, by stored name; the frequency of each
            // current one found.
            for (field, key, current) in [
                ("current_sports", "current_sports", true),
                ("past_sports", "past_sports", false),
            ] {
                let want: Vec<String> = match key {
                    "current_sports" => s[key]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|x| x["name"].as_str().unwrap().to_string())
                        .collect(),
                    _ => strs(&s[key]),
                };
                let got = by(&facts, "Sport", Some(current));
                let e = t.entry(field).or_default();
                let m = score(e, &want, &got, |w, g| canonical(SPORTS, w) == g.name);
                let extra: Vec<String> = got
                    .iter()
                    .filter(|g| !want.iter().any(|w| canonical(SPORTS, w) == g.name))
                    .map(|g| g.name.clone())
                    .collect();
                missed(
                    &mut say,
                    field,
                    m.iter().map(|&i| want[i].clone()).collect(),
                    extra,
                );
            }
            for w in s["current_sports"].as_array().unwrap() {
                let name = canonical(SPORTS, w["name"].as_str().unwrap());
                let Some(f) = w["frequency"].as_str() else {
                    continue;
                };
                let Some(g) = by(&facts, "Sport", Some(true))
                    .into_iter()
                    .find(|g| g.name == name)
                else {
                    continue;
                };
                let got = g
                    .props
                    .get("frequency")
                    .and_then(Value::as_str)
                    .unwrap_or("");
                let e = t.entry("frequency").or_default();
                let same = |a: &str| a.to_lowercase().replace("every day", "daily");
                if same(got) == same(f)
                    || (!got.is_empty() && f.to_lowercase().contains(&got.to_lowercase()))
                {
                    e.tp += 1;
                } else {
                    e.fn_ += 1;
                    if !got.is_empty() {
                        e.fp += 1;
                    }
                    say.push(format!("frequency of {name}: {got:?}, said {f:?}"));
                }
            }
            let want = strs(&s["hobbies"]);
            let got = by(&facts, "Hobby", None);
            let m = score(t.entry("hobbies").or_default(), &want, &got, |w, g| {
                same_hobby(w, &g.name)
            });
            let extra = got
                .iter()
                .filter(|g| !want.iter().any(|w| same_hobby(w, &g.name)))
                .map(|g| g.name.clone())
                .collect();
            missed(
                &mut say,
                "hobbies",
                m.iter().map(|&i| want[i].clone()).collect(),
                extra,
            );

            let want: Vec<String> = s["yoga_experience"]
                .as_str()
                .map(str::to_string)
                .into_iter()
                .collect();
            let got = by(&facts, "YogaExperience", None);
            let m = score(
                t.entry("yoga_experience").or_default(),
                &want,
                &got,
                |_, _| true,
            );
            let extra = if want.is_empty() {
                got.iter().map(|g| g.name.clone()).collect()
            } else {
                vec![]
            };
            missed(
                &mut say,
                "yoga_experience",
                m.iter().map(|&i| want[i].clone()).collect(),
                extra,
            );

            let want = s["difficulties"].as_array().unwrap().clone();
            let got = by(&facts, "Difficulty", None);
            let m = score(t.entry("difficulties").or_default(), &want, &got, |_, _| {
                true
            });
            missed(
                &mut say,
                "difficulties",
                m.iter().map(|&i| want[i]["text"].to_string()).collect(),
                vec![],
            );
            for (w, g) in want.iter().zip(got.iter()) {
                for key in ["pose", "joint"] {
                    let Some(wv) = w[key].as_str() else { continue };
                    let gv = g.props.get(key).and_then(Value::as_str).unwrap_or("");
                    let wv_resolved = resolver
                        .pose(wv)
                        .map(|p| p.0.to_string())
                        .unwrap_or(wv.to_string());
                    let e = t
                        .entry(if key == "pose" {
                            "difficulty_pose"
                        } else {
                            "difficulty_joint"
                        })
                        .or_default();
                    if gv == wv || gv == wv_resolved {
                        e.tp += 1;
                    } else {
                        e.fn_ += 1;
                        say.push(format!("difficulty {key}: {gv:?}, said {wv:?}"));
                    }
                }
            }
            let want = strs(&s["feedback"]);
            let got = by(&facts, "Feedback", None);
            let m = score(t.entry("feedback").or_default(), &want, &got, |_, _| true);
            let extra = if got.len() > want.len() {
                got[want.len()..].iter().map(|g| g.name.clone()).collect()
            } else {
                vec![]
            };
            missed(
                &mut say,
                "feedback",
                m.iter().map(|&i| want[i].clone()).collect(),
                extra,
            );

            if print_misses && !say.is_empty() {
                println!("{part}/{folder}/{sid}:");
                for l in say {
                    println!("    {l}");
                }
            }
        }
    }
    println!("\n{part}: {sessions} sessions");
    for (field, x) in &t {
        println!(
            "  {field:<18} recall {:.3} ({}/{})  precision {:.3}",
            x.recall(),
            x.tp,
            x.tp + x.fn_,
            x.precision()
        );
    }
    t
}

fn totals(t: &BTreeMap<&'static str, Tally>) -> (f64, f64) {
    let (tp, fp, fn_) = t
        .values()
        .fold((0, 0, 0), |a, x| (a.0 + x.tp, a.1 + x.fp, a.2 + x.fn_));
    (tp as f64 / (tp + fn_) as f64, tp as f64 / (tp + fp) as f64)
}

#[test]
fn paper_summaries_are_read_faithfully() {
    let dev = run("dev", true);
    let held = run("held", false);
    let fresh = run("fresh", true);
    // Written after the rules that fresh/ taught, by a helper who read
    // neither the reader nor the other parts; measured once, then read on
    // 2026-12-25.
    let fresh2 = run("fresh2", true);
    // Written on 2026-12-25 the same way: measured, never tuned on.
    let fresh3 = run("fresh3", true);
    // Written after fresh3 the same way: measured, never tuned on.
    let fresh4 = run("fresh4", false);
    let (dr, dp) = totals(&dev);
    let (hr, hp) = totals(&held);
    let (fr, fp) = totals(&fresh);
    let (f2r, f2p) = totals(&fresh2);
    let (f3r, f3p) = totals(&fresh3);
    let (f4r, f4p) = totals(&fresh4);
    println!(
        "\nall fields: dev recall {dr:.3} precision {dp:.3}; held recall {hr:.3} precision {hp:.3}; fresh recall {fr:.3} precision {fp:.3}; fresh2 recall {f2r:.3} precision {f2p:.3}; fresh3 recall {f3r:.3} precision {f3p:.3}; fresh4 recall {f4r:.3} precision {f4p:.3}"
    );
    for (field, x) in &dev {
        if ["name", "language", "level", "poses"].contains(field) {
            assert_eq!(
                x.fn_, 0,
                "dev {field}: the code-written facts are read exactly"
            );
        }
    }
    for (part, tally) in [
        ("held", &held),
        ("fresh", &fresh),
        ("fresh2", &fresh2),
        ("fresh3", &fresh3),
        ("fresh4", &fresh4),
    ] {
        for (field, x) in tally {
            if ["name", "language", "level", "poses"].contains(field) {
                assert_eq!(
                    x.fn_, 0,
                    "{part} {field}: the code-written facts are read exactly"
                );
            }
        }
    }
    assert!(
        dr >= 0.9 && dp >= 0.9,
        "dev: recall {dr:.3}, precision {dp:.3}"
    );
    assert!(
        hr >= 0.85 && hp >= 0.85,
        "held: recall {hr:.3}, precision {hp:.3}"
    );
}
