//! Questions the code understands, answered from the graph's rows without a
//! model: who is asked about (names resolved against the graph's people,
//! partial and misspelt ones included), what about (a sport, a hobby, a
//! level, a pose done correctly, no sport at all …), and whether the answer
//! is a count, a list of people or a person's items. The query is written by
//! code, and the answer states the count *and* the names from the rows,
//! always: the 0.5B model wrote a wrong query for most of these, took 15–60 s
//! to do it, and answered "10 people" with no names.
//!
//! A question outside these shapes is left to the model (`None`).

mod negated;

use crate::memory::graph::lexicon::{self, find_all, has_words, HOBBIES, SPORTS};
use crate::memory::graph::model::Graph;
use crate::memory::graph::resolve::Resolver;
use serde_json::Value;

/// A person a question names, as the graph knows them.
#[derive(Debug, Clone, PartialEq)]
pub enum Who {
    Known(String),
    /// A name that looks like a person's and matches nobody in memory.
    Unknown(String),
}

/// How the rows become the answer.
#[derive(Debug, Clone, PartialEq)]
pub enum Render {
    /// Rows of `name`: the people, counted and listed.
    People { what: String },
    /// Rows of `item` (and `detail`): one person's items.
    Items { person: String, what: String },
    /// One row of `level`.
    Level { person: String },
    /// Rows of `item` shared by two people.
    Shared { a: String, b: String },
}

/// A question the code can answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    pub cypher: String,
    pub render: Render,
}

/// What [`plan`] found.
#[derive(Debug, Clone, PartialEq)]
pub enum Understood {
    Planned(Planned),
    /// The question is about someone memory does not know.
    Unknown(String),
}

fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\\', "\\\\").replace('\'', "\\'"))
}

/// Levenshtein distance, bounded: enough for "Sofia Ferarro".
fn distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for i in 1..=a.len() {
        let mut cur = vec![i; b.len() + 1];
        for j in 1..=b.len() {
            let sub = prev[j - 1] + usize::from(a[i - 1] != b[j - 1]);
            cur[j] = sub.min(prev[j] + 1).min(cur[j - 1] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

fn close(word: &str, name: &str) -> bool {
    let n = name.chars().count();
    word == name || (n >= 4 && distance(word, name) <= if n >= 7 { 2 } else { 1 })
}

/// Words of a question, lowercased, possessives off ("Sofia's" → sofia).
fn words(q: &str) -> Vec<String> {
    q.split(|c: char| !c.is_alphanumeric() && c != '\'' && c != '’')
        .map(|w| {
            let w = w.to_lowercase().replace('’', "'");
            w.strip_suffix("'s")
                .map(str::to_string)
                .unwrap_or(w)
                .trim_matches('\'')
                .to_string()
        })
        .filter(|w| !w.is_empty())
        .collect()
}

/// The question's words as written, in the same order as [`words`].
fn raw_words(q: &str) -> Vec<String> {
    q.split(|c: char| !c.is_alphanumeric() && c != '\'' && c != '’')
        .filter(|w| !w.trim_matches(|c| c == '\'' || c == '’').is_empty())
        .map(str::to_string)
        .collect()
}

/// Capitalised words that are not at the start of the question and are not
/// a known word of the domain: the name of someone unknown.
fn name_like(q: &str, g: &Graph) -> Option<String> {
    const COMMON: &[&str] = &[
        "I", "Which", "What", "Who", "How", "Does", "Did", "Is", "Has", "Have", "Do", "Can",
        "List", "Name", "Tell", "English", "Italian", "Sunday", "Monday", "Saturday", "The",
        "Quali", "Quale", "Chi", "Quanti", "Quante", "Cosa", "Che",
    ];
    let raw: Vec<&str> = q
        .split(|c: char| !c.is_alphanumeric() && c != '\'')
        .filter(|w| !w.is_empty())
        .collect();
    let mut run: Vec<&str> = Vec::new();
    let mut best: Option<String> = None;
    for (i, w) in raw.iter().enumerate() {
        let w = w.trim_end_matches("'s");
        let cap = w.chars().next().is_some_and(char::is_uppercase)
            && w.chars().skip(1).all(|c| c.is_lowercase())
            && w.len() > 1;
        let lw = w.to_lowercase();
        let domain = lexicon::paper_pose(w).is_some()
            || !find_all(SPORTS, &lw).is_empty()
            || !find_all(HOBBIES, &lw).is_empty()
            || !find_all(lexicon::BODY, &lw).is_empty()
            || KNOWN_WORDS.contains(&lw.as_str())
            || g.with_label("YogaPose")
                .iter()
                .any(|&n| g.nodes[n].name().eq_ignore_ascii_case(w));
        if cap && i > 0 && !COMMON.contains(&w) && !domain {
            run.push(w);
        } else if !run.is_empty() {
            best = best.or(Some(run.join(" ")));
            run.clear();
        }
    }
    if !run.is_empty() {
        best = best.or(Some(run.join(" ")));
    }
    // One capitalised word is a name only where a person goes: "Does
    // Zoe …", "Zoe's …" ("Who speaks French?" names nobody).
    best.filter(|b| {
        b.contains(' ') || {
            let at = q.find(b.as_str()).unwrap_or(0);
            let prev = q[..at]
                .split_whitespace()
                .last()
                .unwrap_or("")
                .to_lowercase();
            let after = &q[at + b.len()..];
            after.starts_with("'s")
                || ["does", "did", "is", "has", "was", "about", "of", "for"]
                    .contains(&prev.as_str())
        }
    })
}

/// Words that are capitalised in questions and name no one.
const KNOWN_WORDS: &[&str] = &[
    "yoga",
    "french",
    "german",
    "spanish",
    "english",
    "italian",
    "january",
    "february",
    "march",
    "april",
    "may",
    "june",
    "july",
    "august",
    "september",
    "october",
    "november",
    "december",
    "tuesday",
    "wednesday",
    "thursday",
    "friday",
    "robot",
    "icub",
    "tutor",
    "milan",
    "rome",
    "genoa",
    "turin",
    "italy",
    "europe",
    "summary",
    "session",
    "sessions",
];

/// The people a question names: full names, first or last names alone when
/// one person has them, in any case, with a letter or two wrong.
pub fn people_named(g: &Graph, question: &str) -> Vec<Who> {
    let ws = words(question);
    let mut found: Vec<(usize, usize, String)> = Vec::new(); // (position, words matched, name)
    let people: Vec<(String, Vec<String>)> = g
        .with_label("Person")
        .iter()
        .map(|&p| {
            let n = g.nodes[p].name().to_string();
            // Split as the question is ("Anna-Maria" is two words there).
            (n.clone(), words(&n))
        })
        .collect();
    for (name, parts) in &people {
        if parts.is_empty() {
            continue;
        }
        // The whole name, word by word.
        for i in 0..ws.len() {
            // The first name as said ("Mario" is not Maria), the others with
            // a letter or two wrong ("Ferarro").
            if i + parts.len() <= ws.len()
                && ws[i] == parts[0]
                && parts
                    .iter()
                    .enumerate()
                    .skip(1)
                    .all(|(k, p)| close(&ws[i + k], p))
            {
                found.push((i, parts.len(), name.clone()));
            }
        }
    }
    if found.is_empty() {
        // One part alone, when no one else has it.
        for (name, parts) in &people {
            for part in parts {
                if part.chars().count() < 3 {
                    continue;
                }
                // Alone, a part must be said as it is, or with one letter
                // wrong and a capital ("Ferarro"): "dancing" is not Mancini.
                let raw = raw_words(question);
                // Said exactly, it needs a capital too unless the question
                // has none ("rosa" is a colour, "Rosa" a person).
                let lower_question = !question.chars().any(char::is_uppercase);
                let capital = |i: usize| {
                    raw.get(i)
                        .is_some_and(|r| r.chars().next().is_some_and(char::is_uppercase))
                };
                let hit = ws.iter().enumerate().position(|(i, w)| {
                    (w == part && (lower_question || capital(i)))
                        || (part.chars().count() >= 6
                            && distance(w, part) <= 1
                            && raw
                                .get(i)
                                .is_some_and(|r| r.chars().next().is_some_and(char::is_uppercase)))
                });
                // Whether anyone else has the part is asked only of a part
                // the question says: asked of every part of every person it
                // is quadratic (30 s a question at 10,000 people).
                let shared = || {
                    people
                        .iter()
                        .any(|(n, ps)| n != name && ps.iter().any(|x| close(part, x)))
                };
                if let Some(i) = hit.filter(|_| !shared()) {
                    // A first name that is also a common word needs a capital.
                    if !found.iter().any(|f| f.2 == *name) {
                        found.push((i, 1, name.clone()));
                    }
                }
            }
        }
    }
    found.sort();
    // "Marco Rossi" when memory knows Marco Gallo only: a full name said is
    // someone else, not the one whose first name it shares.
    if found.iter().all(|f| f.1 == 1) {
        if let Some(said) = name_like(question, g) {
            let said_parts: Vec<String> = words(&said);
            if said_parts.len() >= 2 {
                let fits = |name: &str| {
                    let parts = words(name);
                    said_parts.first() == parts.first()
                        && said_parts
                            .iter()
                            .skip(1)
                            .all(|w| parts.iter().skip(1).any(|p| close(w, p)))
                };
                if !found.iter().any(|f| fits(&f.2)) {
                    return vec![Who::Unknown(said)];
                }
            }
        }
    }
    let mut out: Vec<Who> = Vec::new();
    for (_, _, n) in found {
        if !out.contains(&Who::Known(n.clone())) {
            out.push(Who::Known(n));
        }
    }
    if out.is_empty() {
        if let Some(n) = name_like(question, g) {
            out.push(Who::Unknown(n));
        }
    }
    out
}

fn any(q: &str, list: &[&str]) -> bool {
    list.iter().any(|w| has_words(q, w).is_some())
}

/// The graph's nodes of `label` that `q` names, by name or key.
fn named_nodes(g: &Graph, label: &str, q: &str) -> Vec<String> {
    named_spans(g, label, q)
        .into_iter()
        .map(|(_, _, k)| k)
        .collect()
}

/// Where `q` names the graph's nodes of `label`: (start, end, key), in order.
fn named_spans(g: &Graph, label: &str, q: &str) -> Vec<(usize, usize, String)> {
    let mut out: Vec<(usize, usize, String)> = Vec::new();
    for &n in g.with_label(label) {
        let node = &g.nodes[n];
        for form in [node.name().to_lowercase(), node.key().to_string()] {
            if form.len() < 3 {
                continue;
            }
            if let Some(i) = has_words(q, &form) {
                if !out.iter().any(|(_, _, k)| k == node.key()) {
                    out.push((i, i + form.len(), node.key().to_string()));
                }
            }
        }
    }
    out.sort();
    out
}

/// How many things of one kind `q` names: the lexicon's spans and the
/// graph's, one for each run of overlapping spans ("films" is one pastime
/// whether the lexicon says cinema or the graph says films).
fn things_named(g: &Graph, label: &str, table: &[(&'static str, &[&str])], q: &str) -> usize {
    let mut spans: Vec<(usize, usize)> = find_all(table, q).iter().map(|h| (h.0, h.1)).collect();
    spans.extend(named_spans(g, label, q).into_iter().map(|(a, b, _)| (a, b)));
    spans.sort();
    let (mut n, mut end) = (0, 0);
    for (a, b) in spans {
        if n == 0 || a >= end {
            n += 1;
            end = b;
        } else {
            end = end.max(b);
        }
    }
    n
}

/// The pose a question names, as the graph stores it.
fn pose_in(g: &Graph, resolver: &Resolver, q: &str) -> Option<String> {
    for w in words(q) {
        if let Some((p, _)) = resolver.pose(&w) {
            return Some(p.to_string());
        }
        if let Some((it, en, _)) = lexicon::paper_pose(&w) {
            for name in [it, en] {
                if let Some(n) = g.find("YogaPose", &resolver.key("YogaPose", name)) {
                    return Some(g.nodes[n].key().to_string());
                }
            }
            return Some(it.to_string());
        }
    }
    named_nodes(g, "YogaPose", q).into_iter().next()
}

fn level_in(q: &str) -> Option<u8> {
    if any(
        q,
        &[
            "beginner",
            "beginners",
            "principiante",
            "principianti",
            "level 1",
            "livello 1",
        ],
    ) {
        Some(1)
    } else if any(
        q,
        &[
            "intermediate",
            "intermedio",
            "intermedi",
            "level 2",
            "livello 2",
        ],
    ) {
        Some(2)
    } else if any(
        q,
        &["advanced", "avanzato", "avanzati", "level 3", "livello 3"],
    ) {
        Some(3)
    } else {
        None
    }
}

const PAST: &[&str] = &[
    "used to",
    "past",
    "previously",
    "formerly",
    "no longer",
    "anymore",
    "any more",
    "before",
    "in passato",
    "praticava",
];

/// Understand `question`; `user` is the person it is asked about, when the
/// caller knows.
pub fn plan(
    g: &Graph,
    resolver: &Resolver,
    question: &str,
    user: Option<&str>,
) -> Option<Understood> {
    let q = question.to_lowercase().replace('’', "'");
    let mut who: Vec<String> = Vec::new();
    if let Some(u) = user {
        who.push(
            g.person(u)
                .map(|p| g.nodes[p].name().to_string())
                .unwrap_or(u.to_string()),
        );
    }
    for w in people_named(g, question) {
        match w {
            Who::Known(n) if !who.contains(&n) => who.push(n),
            Who::Known(_) => {}
            Who::Unknown(n) if who.is_empty() => return Some(Understood::Unknown(n)),
            Who::Unknown(_) => {}
        }
    }
    // A negated question ("who doesn't play football?") is answered by
    // code only in the shapes written for it (no sport, never yoga).
    let negated = any(
        &q,
        &[
            "not", "don't", "doesn't", "didn't", "never", "non", "isn't", "aren't", "haven't",
            "hasn't", "cannot", "can't", "without", "except", "neither", "nor",
        ],
    );
    // "Who else plays tennis besides Marco?" is about everyone but Marco.
    if !who.is_empty()
        && user.is_none()
        && any(
            &q,
            &[
                "who",
                "else",
                "besides",
                "other than",
                "apart from",
                "anyone",
                "which people",
                "which users",
            ],
        )
    {
        return None;
    }
    let has_rel = |t: &str, prop: Option<&str>| {
        g.rels
            .iter()
            .any(|r| r.rel_type == t && prop.is_none_or(|p| r.props.contains_key(p)))
    };
    let count = any(&q, &["how many", "number of", "quanti", "quante"]);
    let people_q = count
        || any(
            &q,
            &[
                "who",
                "which people",
                "which users",
                "which participants",
                "list the people",
                "list the users",
                "anyone",
                "anybody",
                "chi",
                "quali utenti",
                "quali persone",
            ],
        );
    let past = any(&q, PAST);
    let sport_words = [
        "sport",
        "sports",
        "practise",
        "practice",
        "practises",
        "practices",
        "play",
        "plays",
        "practising",
        "practicing",
    ];
    let no_sport = any(
        &q,
        &[
            "no sport",
            "not practise any sport",
            "not practice any sport",
            "don't practise any",
            "don't practice any",
            "do not practise any",
            "do not practice any",
            "don't play any",
            "do not play any",
            "without a sport",
            "without any sport",
            "nessuno sport",
            "no sports",
            "not do any sport",
            "don't do any sport",
            "do not do any sport",
        ],
    );
    let sport_hits: Vec<String> = {
        let mut v: Vec<String> = find_all(SPORTS, &q)
            .iter()
            .map(|h| h.2.to_string())
            .collect();
        for n in named_nodes(g, "Sport", &q) {
            if !v.contains(&n) {
                v.push(n);
            }
        }
        v.retain(|s| lexicon::paper_pose(s).is_none());
        v
    };
    let hobby_hits: Vec<String> = {
        let mut v: Vec<String> = find_all(HOBBIES, &q)
            .iter()
            .map(|h| h.2.to_string())
            .collect();
        for n in named_nodes(g, "Hobby", &q) {
            if !v.contains(&n) && !sport_hits.contains(&n) {
                v.push(n);
            }
        }
        v
    };
    let pose = pose_in(g, resolver, &q);
    let correct = any(
        &q,
        &[
            "correctly",
            "successfully",
            "succeed",
            "succeeded",
            "managed",
            "correct",
            "right",
            "correttamente",
        ],
    );
    let difficult = any(
        &q,
        &[
            "difficult",
            "difficulty",
            "difficulties",
            "hard",
            "struggle",
            "struggled",
            "trouble",
            "problems",
            "problem",
            "difficoltà",
        ],
    );
    let level = level_in(&q);
    let people = |cypher: String, what: String| {
        Some(Understood::Planned(Planned {
            cypher,
            render: Render::People { what },
        }))
    };

    // Two people: what they share.
    if who.len() >= 2 && any(&q, &["share", "shared", "in common", "both", "comune"]) {
        let (a, b) = (&who[0], &who[1]);
        let (rel, label) =
            if any(&q, &sport_words) && !any(&q, &["hobby", "hobbies", "interest", "interests"]) {
                ("PRACTISES", "Sport")
            } else {
                ("ENJOYS", "Hobby")
            };
        return Some(Understood::Planned(Planned {
            cypher: format!(
                "MATCH (a:Person {{name: {}}})-[:{rel}]->(x:{label})<-[:{rel}]-(b:Person {{name: {}}}) RETURN DISTINCT x.name AS item ORDER BY item",
                quote(a),
                quote(b)
            ),
            render: Render::Shared { a: a.clone(), b: b.clone() },
        }));
    }

    // Questions about everyone.
    if who.is_empty() && people_q {
        let lang = ["italian", "english"]
            .iter()
            .find(|l| q.contains(*l))
            .map(|l| {
                if *l == "italian" {
                    "Italian"
                } else {
                    "English"
                }
            });
        let language = lang.is_some();
        let never_yoga = q.contains("yoga")
            && any(
                &q,
                &[
                    "never",
                    "no experience",
                    "first time",
                    "mai",
                    "not practised",
                    "not practiced",
                    "new to",
                ],
            );
        let yoga_before = q.contains("yoga")
            && any(&q, &["before", "experience", "already", "previous"])
            && !any(&q, &["pose", "poses"]);
        // Each sport and pastime named is a filter of its own: "who enjoys
        // reading and cooking?" answered with the readers was wrong.
        let filters = [
            level.is_some(),
            pose.is_some(),
            language,
            no_sport,
            never_yoga || yoga_before,
        ]
        .iter()
        .filter(|f| **f)
        .count()
            + things_named(g, "Sport", SPORTS, &q).min(sport_hits.len())
            + things_named(g, "Hobby", HOBBIES, &q).min(hobby_hits.len());
        // "How many beginners play tennis?": two filters, not written here.
        if filters > 1 || joins_another_condition(&q, &sport_hits, &hobby_hits) {
            return None;
        }
        if negated && !no_sport && !never_yoga {
            use negated::Filter;
            if !negated::plain_not(&q) || past || pose.is_some() || filters != 1 {
                return None;
            }
            let f = if let Some(l) = level.filter(|_| !any(&q, &["pose", "poses"])) {
                Filter::Level(l)
            } else if let Some(s) = sport_hits.first() {
                Filter::Sport(s)
            } else if let Some(h) = hobby_hits.first() {
                Filter::Hobby(h)
            } else if let Some(l) = lang {
                Filter::Language(l)
            } else {
                return None;
            };
            let (cypher, what) = negated::query(f);
            return people(cypher, what);
        }
        if let Some(l) = level.filter(|_| !any(&q, &["pose", "poses"])) {
            let word = ["beginner", "intermediate", "advanced"][l as usize - 1];
            return people(
                format!("MATCH (p:Person)-[:HAS_LEVEL]->(l:TrainingLevel) WHERE l.level = {l} RETURN DISTINCT p.name AS name ORDER BY name"),
                format!("at the {word} level (level {l})"),
            );
        }
        if let Some(p) = &pose {
            if difficult && has_rel("FINDS_HARD", Some("pose")) {
                return people(
                    format!("MATCH (p:Person)-[r:FINDS_HARD]->(d:Difficulty) WHERE r.pose = {} RETURN DISTINCT p.name AS name ORDER BY name", quote(p)),
                    format!("found the {p} pose difficult"),
                );
            }
            let (filter, what) = if correct {
                ("WHERE r.success ", format!("did the {p} pose correctly"))
            } else {
                ("", format!("practised the {p} pose"))
            };
            return people(
                format!("MATCH (p:Person)-[r:PERFORMED]->(y:YogaPose {{name: {}}}) {filter}RETURN DISTINCT p.name AS name ORDER BY name", quote(p)),
                what,
            );
        }
        if no_sport {
            return people(
                "MATCH (p:Person) OPTIONAL MATCH (p)-[r:PRACTISES]->(s:Sport) WHERE r.current WITH p, count(s) AS n WHERE n = 0 RETURN p.name AS name ORDER BY name".into(),
                "practise no sport".into(),
            );
        }
        // "Never" is asked first: "who had never done yoga before" says both.
        let before = if never_yoga {
            Some(false)
        } else {
            yoga_before.then_some(true)
        };
        if let Some(b) = before.filter(|_| has_rel("HAS_YOGA_EXPERIENCE", None)) {
            return people(
                format!("MATCH (p:Person)-[r:HAS_YOGA_EXPERIENCE]->(y:YogaExperience) WHERE r.before = {b} RETURN DISTINCT p.name AS name ORDER BY name"),
                format!("had {}practised yoga before", if b { "" } else { "never " }),
            );
        }
        if let Some(name) = lang {
            return people(
                format!("MATCH (p:Person)-[:SPEAKS]->(l:Language {{name: '{name}'}}) RETURN DISTINCT p.name AS name ORDER BY name"),
                format!("speak {name}"),
            );
        }
        if let Some(s) = sport_hits.first() {
            let (cond, what) = if past {
                ("r.current = false", format!("used to practise {s}"))
            } else {
                ("r.current", format!("practise {s}"))
            };
            return people(
                format!("MATCH (p:Person)-[r:PRACTISES]->(s:Sport {{name: {}}}) WHERE {cond} RETURN DISTINCT p.name AS name ORDER BY name", quote(s)),
                what,
            );
        }
        if let Some(h) = hobby_hits.first() {
            return people(
                format!("MATCH (p:Person)-[:ENJOYS]->(h:Hobby {{name: {}}}) RETURN DISTINCT p.name AS name ORDER BY name", quote(h)),
                format!("enjoy {h}"),
            );
        }
        return None;
    }

    // Questions about one person.
    if negated {
        return None;
    }
    let person = who.first()?.clone();
    let p = quote(&person);
    let items = |cypher: String, what: &str| {
        Some(Understood::Planned(Planned {
            cypher,
            render: Render::Items {
                person: person.clone(),
                what: what.to_string(),
            },
        }))
    };
    if any(&q, &["level", "livello"]) {
        return Some(Understood::Planned(Planned {
            cypher: format!("MATCH (p:Person {{name: {p}}})-[:HAS_LEVEL]->(l:TrainingLevel) RETURN l.level AS level"),
            render: Render::Level { person: person.clone() },
        }));
    }
    if any(&q, &["pose", "poses", "posizioni"]) && !difficult {
        let filter = if correct { "WHERE r.success " } else { "" };
        let what = if correct {
            "poses done correctly"
        } else {
            "poses practised"
        };
        return items(
            format!("MATCH (p:Person {{name: {p}}})-[r:PERFORMED]->(y:YogaPose) {filter}RETURN DISTINCT y.name AS item ORDER BY item"),
            what,
        );
    }
    if difficult && has_rel("FINDS_HARD", None) {
        return items(
            format!("MATCH (p:Person {{name: {p}}})-[r:FINDS_HARD]->(d:Difficulty) RETURN d.name AS item, r.pose AS pose, r.joint AS joint"),
            "difficulties",
        );
    }
    if any(
        &q,
        &["feedback", "opinion", "think of", "say about", "thought"],
    ) {
        return items(
            format!("MATCH (p:Person {{name: {p}}})-[:GAVE_FEEDBACK]->(f:Feedback) RETURN f.name AS item"),
            "feedback",
        );
    }
    if has_rel("HAS_YOGA_EXPERIENCE", None)
        && q.contains("yoga")
        && any(
            &q,
            &[
                "experience",
                "before",
                "practised",
                "practiced",
                "done",
                "tried",
            ],
        )
    {
        return items(
            format!("MATCH (p:Person {{name: {p}}})-[r:HAS_YOGA_EXPERIENCE]->(y:YogaExperience) RETURN y.name AS item, r.before AS before"),
            "yoga experience",
        );
    }
    // "Which sports does Sofia like?" is about sports.
    if any(&q, &["sport", "sports"]) || !sport_hits.is_empty() {
        let (cond, what) = if past {
            ("r.current = false", "past sports")
        } else {
            ("r.current", "sports")
        };
        return items(
            format!("MATCH (p:Person {{name: {p}}})-[r:PRACTISES]->(s:Sport) WHERE {cond} RETURN DISTINCT s.name AS item, r.frequency AS detail ORDER BY item"),
            what,
        );
    }
    if any(
        &q,
        &[
            "hobby",
            "hobbies",
            "interest",
            "interests",
            "pastime",
            "pastimes",
            "free time",
            "enjoy",
            "like",
        ],
    ) {
        return items(
            format!("MATCH (p:Person {{name: {p}}})-[:ENJOYS]->(h:Hobby) RETURN DISTINCT h.name AS item ORDER BY item"),
            "hobbies",
        );
    }
    if any(&q, &sport_words) || !sport_hits.is_empty() {
        let (cond, what) = if past {
            ("r.current = false", "past sports")
        } else {
            ("r.current", "sports")
        };
        return items(
            format!("MATCH (p:Person {{name: {p}}})-[r:PRACTISES]->(s:Sport) WHERE {cond} RETURN DISTINCT s.name AS item, r.frequency AS detail ORDER BY item"),
            what,
        );
    }
    None
}

/// Whether a question about everyone joins a second condition that the
/// planner found no filter for ("who plays tennis and also runs?", "who is
/// a beginner but did the tree pose?"): one filter answered alone would be
/// a wrong list given as exact. Words inside a named sport or pastime
/// ("arts and crafts") are not joins.
fn joins_another_condition(q: &str, sports: &[String], hobbies: &[String]) -> bool {
    let mut rest = format!(" {} ", q.replace(['?', ',', '.', '!', ';'], " "));
    for name in sports.iter().chain(hobbies) {
        rest = rest.replace(name.as_str(), " ");
    }
    let rest = rest.split_whitespace().collect::<Vec<_>>().join(" ");
    let rest = format!(" {rest} ");
    [
        " and ",
        " also ",
        " but ",
        " as well as ",
        " or ",
        " e ",
        " ed ",
        " ma ",
        " anche ",
        " oppure ",
        " o ",
    ]
    .iter()
    .any(|j| rest.contains(j))
}

/// "A, B and C".
pub(crate) fn and_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

fn col(row: &Value, key: &str) -> Option<String> {
    match row.get(key)? {
        Value::String(s) if !s.is_empty() => Some(s.clone()),
        Value::Number(n) => Some(n.to_string()),
        Value::Bool(b) => Some(b.to_string()),
        _ => None,
    }
}

/// The answer, from the rows, by code.
pub fn render(r: &Render, rows: &[Value]) -> String {
    match r {
        Render::People { what } => {
            let names: Vec<String> = rows.iter().filter_map(|x| col(x, "name")).collect();
            match names.len() {
                0 => format!("0 people {what}: nobody in memory."),
                1 => format!("1 person {what}: {}.", names[0]),
                n => format!("{n} people {what}: {}.", and_list(&names)),
            }
        }
        Render::Items { person, what } => {
            let items: Vec<String> = rows
                .iter()
                .filter_map(|x| {
                    let item = col(x, "item")?;
                    let mut extra: Vec<String> = Vec::new();
                    for k in ["detail", "pose", "joint"] {
                        if let Some(v) = col(x, k) {
                            extra.push(v);
                        }
                    }
                    Some(if extra.is_empty() {
                        item
                    } else {
                        format!("{item} ({})", extra.join(", "))
                    })
                })
                .collect();
            if items.is_empty() {
                format!("Memory holds no {what} for {person}.")
            } else {
                format!("{person}'s {what} ({}): {}.", items.len(), and_list(&items))
            }
        }
        Render::Level { person } => match rows.first().and_then(|x| col(x, "level")) {
            Some(l) => {
                let word = match l.as_str() {
                    "1" => "beginner",
                    "2" => "intermediate",
                    "3" => "advanced",
                    _ => "",
                };
                format!("{person}'s training level is {l} ({word}).")
            }
            None => format!("Memory holds no training level for {person}."),
        },
        Render::Shared { a, b } => {
            let items: Vec<String> = rows.iter().filter_map(|x| col(x, "item")).collect();
            if items.is_empty() {
                format!("{a} and {b} share nothing in memory.")
            } else {
                format!("{a} and {b} share {} ({}).", and_list(&items), items.len())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_allow_a_typo_or_two() {
        assert!(close("ferarro", "ferraro"));
        assert!(close("sofia", "sofia"));
        assert!(!close("sara", "sofia"));
        assert_eq!(
            and_list(&["a".into(), "b".into(), "c".into()]),
            "a, b and c"
        );
    }
}
