//! Questions over a lab's summaries in the paper's layouts (the fixtures in
//! `data/fixtures/paper/`), with the truth computed from their `truth.json`:
//! population questions (counts with names, levels, poses done correctly,
//! sports, hobbies, no sport, shared interests, yoga before) and user
//! questions that name the person as a lab would type it (the full name, the
//! first name, lowercase, a letter wrong), asked without `--user`.

use super::questions::{Question, Scope};
use super::truth::Truth;
use crate::memory::graph::lexicon::{find_all, HOBBIES, SPORTS};
use crate::memory::graph::resolve::Resolver;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};

/// What the fixtures say of one person, all sessions taken together as the
/// graph keeps them (the latest level and yoga experience; sports stopped in
/// a later session no longer current).
#[derive(Debug, Default, Clone)]
pub struct PersonTruth {
    pub name: String,
    pub level: Option<u8>,
    pub language: Option<String>,
    pub sports: BTreeSet<String>,
    /// Past sports that were never current in these sessions.
    pub past_only: BTreeSet<String>,
    pub hobbies: BTreeSet<String>,
    pub practiced: BTreeSet<String>,
    pub correct: BTreeSet<String>,
    pub hard_poses: BTreeSet<String>,
    pub yoga_before: Option<bool>,
}

/// A sport's or hobby's stored name when the whole of `s` is one of its
/// forms ("nuoto" → swimming), else `s` lowercased.
pub fn canonical(table: &[(&'static str, &[&str])], s: &str) -> String {
    let l = s.to_lowercase();
    match find_all(table, &l).as_slice() {
        [(a, b, n)] if *b - *a == l.len() => n.to_string(),
        _ => l,
    }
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

fn no_yoga(text: &str) -> bool {
    let l = text.to_lowercase();
    [
        "never",
        "no experience",
        "first time",
        "mai",
        "no prior",
        "new to yoga",
    ]
    .iter()
    .any(|w| l.contains(w))
}

/// The people of a `truth.json`.
pub fn people(truth: &Value, resolver: &Resolver) -> Vec<PersonTruth> {
    let pose = |p: &str| {
        resolver
            .pose(p)
            .map(|x| x.0.to_string())
            .unwrap_or(p.to_string())
    };
    let mut out = Vec::new();
    for p in truth["people"].as_array().into_iter().flatten() {
        let mut t = PersonTruth {
            name: p["name"].as_str().unwrap_or("").to_string(),
            ..Default::default()
        };
        let sessions = p["sessions"].as_array().cloned().unwrap_or_default();
        let mut ever_current = BTreeSet::new();
        for s in &sessions {
            t.level = s["level"].as_u64().map(|l| l as u8).or(t.level);
            t.language = s["language"].as_str().map(str::to_string).or(t.language);
            let current: BTreeSet<String> = s["current_sports"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(|x| x["name"].as_str())
                .map(|x| canonical(SPORTS, x))
                .collect();
            let past: BTreeSet<String> = strs(&s["past_sports"])
                .iter()
                .map(|x| canonical(SPORTS, x))
                .collect();
            t.sports.retain(|x| !past.contains(x));
            t.sports.extend(current.iter().cloned());
            ever_current.extend(current);
            t.past_only.extend(past);
            t.hobbies
                .extend(strs(&s["hobbies"]).iter().map(|h| canonical(HOBBIES, h)));
            t.practiced
                .extend(strs(&s["poses_practiced"]).iter().map(|x| pose(x)));
            t.correct
                .extend(strs(&s["poses_correct"]).iter().map(|x| pose(x)));
            for d in s["difficulties"].as_array().into_iter().flatten() {
                if let Some(p) = d["pose"].as_str() {
                    t.hard_poses.insert(pose(p));
                }
            }
            if let Some(y) = s["yoga_experience"].as_str() {
                t.yoga_before = Some(!no_yoga(y));
            }
        }
        t.past_only.retain(|x| !ever_current.contains(x));
        out.push(t);
    }
    out
}

fn count(names: Vec<String>) -> Truth {
    Truth::Count {
        n: names.len(),
        names,
    }
}

/// Items held by at least `min` people, most held first.
fn held_by(
    people: &[PersonTruth],
    f: impl Fn(&PersonTruth) -> &BTreeSet<String>,
    min: usize,
) -> Vec<(String, Vec<String>)> {
    let mut who: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for p in people {
        for i in f(p) {
            who.entry(i.clone()).or_default().push(p.name.clone());
        }
    }
    let mut v: Vec<(String, Vec<String>)> =
        who.into_iter().filter(|(_, w)| w.len() >= min).collect();
    v.sort_by(|a, b| b.1.len().cmp(&a.1.len()).then(a.0.cmp(&b.0)));
    v
}

/// Population questions (at least 40 on the dev fixtures).
pub fn population(people: &[PersonTruth]) -> Vec<Question> {
    let mut out: Vec<Question> = Vec::new();
    let mut q = |category: &str, question: String, truth: Truth| {
        let id = format!(
            "paper:{category}:{}",
            out.iter().filter(|x| x.category == category).count() + 1
        );
        out.push(Question {
            id,
            scope: Scope::Population,
            category: category.into(),
            user: None,
            question,
            reference: truth.render(),
            truth,
        });
    };
    let forms = [
        "How many people {}? List them.",
        "Who {}?",
        "Which users {}?",
    ];
    for (i, (s, who)) in held_by(people, |p| &p.sports, 2)
        .into_iter()
        .take(8)
        .enumerate()
    {
        let form = forms[i % forms.len()];
        q(
            "count_sport",
            form.replace("{}", &format!("practise {s}")),
            count(who),
        );
    }
    for (i, (h, who)) in held_by(people, |p| &p.hobbies, 2)
        .into_iter()
        .filter(|(h, _)| !h.contains(' '))
        .take(6)
        .enumerate()
    {
        let form = forms[(i + 1) % forms.len()];
        q(
            "count_hobby",
            form.replace("{}", &format!("enjoy {h}")),
            count(who),
        );
    }
    for (l, word) in [(1, "beginner"), (2, "intermediate"), (3, "advanced")] {
        let who = people
            .iter()
            .filter(|p| p.level == Some(l))
            .map(|p| p.name.clone())
            .collect();
        q(
            "level",
            format!("How many people are at the {word} level? List them."),
            count(who),
        );
    }
    q(
        "no_sport",
        "How many people do not practise any sport? List them.".into(),
        count(
            people
                .iter()
                .filter(|p| p.sports.is_empty())
                .map(|p| p.name.clone())
                .collect(),
        ),
    );
    let poses: BTreeSet<String> = people
        .iter()
        .flat_map(|p| p.practiced.iter().cloned())
        .collect();
    for pose in &poses {
        let who = people
            .iter()
            .filter(|p| p.correct.contains(pose))
            .map(|p| p.name.clone())
            .collect();
        q(
            "pose_correct",
            format!("How many people did the {pose} pose correctly? List them."),
            count(who),
        );
    }
    for pose in poses.iter().take(3) {
        let who = people
            .iter()
            .filter(|p| p.practiced.contains(pose))
            .map(|p| p.name.clone())
            .collect();
        q(
            "pose_practised",
            format!("Who practised the {pose} pose?"),
            count(who),
        );
    }
    q(
        "language",
        "How many people speak Italian with the robot? List them.".into(),
        count(
            people
                .iter()
                .filter(|p| p.language.as_deref() == Some("Italian"))
                .map(|p| p.name.clone())
                .collect(),
        ),
    );
    q(
        "yoga_never",
        "How many people had never practised yoga before? List them.".into(),
        count(
            people
                .iter()
                .filter(|p| p.yoga_before == Some(false))
                .map(|p| p.name.clone())
                .collect(),
        ),
    );
    for (s, who) in held_by(people, |p| &p.past_only, 1).into_iter().take(3) {
        q(
            "past_sport",
            format!("Who used to practise {s}?"),
            count(who),
        );
    }
    for (pose, who) in held_by(people, |p| &p.hard_poses, 1).into_iter().take(3) {
        q(
            "difficulty_pose",
            format!("Who found the {pose} pose difficult?"),
            count(who),
        );
    }
    let vocabulary: BTreeSet<String> = people
        .iter()
        .flat_map(|p| p.hobbies.iter().cloned())
        .collect();
    let mut pairs = 0;
    'outer: for (i, a) in people.iter().enumerate() {
        for b in &people[i + 1..] {
            let shared: Vec<String> = a.hobbies.intersection(&b.hobbies).cloned().collect();
            if !shared.is_empty() && pairs < 3 && (i + pairs) % 3 == 0 {
                q(
                    "shared_hobbies",
                    format!("Which hobbies do {} and {} share?", a.name, b.name),
                    Truth::List {
                        items: shared,
                        vocabulary: vocabulary.iter().cloned().collect(),
                    },
                );
                pairs += 1;
                continue 'outer;
            }
        }
    }
    out
}

/// How a lab member might type a person's name: the full name, the first
/// name alone, lowercase, or with a letter wrong.
fn name_form(name: &str, i: usize, unique_first: bool) -> String {
    let first = name.split_whitespace().next().unwrap_or(name);
    match i % 4 {
        0 => name.to_string(),
        1 if unique_first => first.to_string(),
        2 => name.to_lowercase(),
        3 => {
            // One letter of the last name doubled: "Ferraro" → "Ferrraro".
            let parts: Vec<&str> = name.split_whitespace().collect();
            match parts.as_slice() {
                [f, l, ..] if l.chars().count() > 4 => {
                    let c: Vec<char> = l.chars().collect();
                    let (a, b): (String, String) =
                        (c[..3].iter().collect(), c[3..].iter().collect());
                    format!("{f} {a}{}{b}", c[3])
                }
                _ => name.to_string(),
            }
        }
        _ => name.to_string(),
    }
}

/// User questions: five per person, the name in varied forms.
pub fn user(people: &[PersonTruth]) -> Vec<Question> {
    let sports: BTreeSet<String> = people
        .iter()
        .flat_map(|p| p.sports.iter().cloned())
        .collect();
    let hobbies: BTreeSet<String> = people
        .iter()
        .flat_map(|p| p.hobbies.iter().cloned())
        .collect();
    let poses: BTreeSet<String> = people
        .iter()
        .flat_map(|p| p.practiced.iter().cloned())
        .collect();
    let mut out = Vec::new();
    let mut k = 0;
    for p in people {
        let first = p.name.split_whitespace().next().unwrap_or("");
        let unique_first = people
            .iter()
            .filter(|o| o.name.split_whitespace().next() == Some(first))
            .count()
            == 1;
        let mut ask = |category: &str, template: &str, truth: Truth| {
            let n = name_form(&p.name, k, unique_first);
            k += 1;
            out.push(Question {
                id: format!("paper:user:{category}:{}", p.name),
                scope: Scope::User,
                category: category.into(),
                // Not told: the question names the person, as a lab asks.
                user: None,
                question: template.replace("{}", &n),
                reference: truth.render(),
                truth,
            });
        };
        ask(
            "sports",
            "Which sports does {} practise?",
            Truth::List {
                items: p.sports.iter().cloned().collect(),
                vocabulary: sports.iter().cloned().collect(),
            },
        );
        ask(
            "hobbies",
            "What are {}'s hobbies?",
            Truth::List {
                items: p.hobbies.iter().cloned().collect(),
                vocabulary: hobbies.iter().cloned().collect(),
            },
        );
        if let Some(l) = p.level {
            ask(
                "training_level",
                "What is {}'s training level?",
                Truth::Number {
                    value: l as f64,
                    tolerance: 0.0,
                },
            );
        }
        ask(
            "poses_correct",
            "Which poses did {} do correctly?",
            Truth::List {
                items: p.correct.iter().cloned().collect(),
                vocabulary: poses.iter().cloned().collect(),
            },
        );
        ask(
            "poses_practised",
            "Which poses did {} practise?",
            Truth::List {
                items: p.practiced.iter().cloned().collect(),
                vocabulary: poses.iter().cloned().collect(),
            },
        );
    }
    out
}
