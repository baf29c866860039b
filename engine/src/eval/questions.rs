//! The study's questions: the paper's six per-user templates and population
//! questions (counts with lists, co-occurrence, comparisons, per-level success
//! and failure, hardest pose, best performer), each with computed ground truth;
//! and external question files.

pub use super::population::population_questions;
use super::truth::{Record, Truth};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scope {
    User,
    Population,
}

impl Scope {
    pub fn as_str(self) -> &'static str {
        match self {
            Scope::User => "user",
            Scope::Population => "population",
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Question {
    pub id: String,
    pub scope: Scope,
    /// The template it came from (`sports`, `count_sport`, ...) or the file's category.
    pub category: String,
    #[serde(default)]
    pub user: Option<String>,
    pub question: String,
    pub truth: Truth,
    /// The context the paper's scoring used: the user's summary for user
    /// questions, the ground truth for population ones.
    pub reference: String,
}

pub(crate) fn list(
    items: impl IntoIterator<Item = String>,
    vocabulary: &BTreeSet<String>,
) -> Truth {
    let items: Vec<String> = items.into_iter().collect();
    Truth::List {
        items,
        vocabulary: vocabulary.iter().cloned().collect(),
    }
}

/// The six user questions for every participant.
pub fn user_questions(records: &[Record]) -> Vec<Question> {
    let poses: BTreeSet<String> = records
        .iter()
        .flat_map(|r| r.attempts.iter().map(|a| a.pose.clone()))
        .chain(
            [
                "mountain",
                "chair",
                "tree",
                "warrior",
                "triangle",
                "goddess",
                "dancer",
                "half_moon",
                "side_angle",
            ]
            .map(String::from),
        )
        .collect();
    let sports: BTreeSet<String> = records
        .iter()
        .flat_map(|r| r.bio.sports.iter().map(|s| s.name.clone()))
        .collect();
    let interests: BTreeSet<String> = records
        .iter()
        .flat_map(|r| r.bio.interests.iter().cloned())
        .collect();
    let mut out = Vec::new();
    for r in records {
        let n = &r.name;
        let reference = r.summary.clone().unwrap_or_default();
        let mut q = |category: &str, question: String, truth: Truth| {
            let reference = if reference.is_empty() {
                truth.render()
            } else {
                reference.clone()
            };
            out.push(Question {
                id: format!("user:{}:{category}", n.to_lowercase()),
                scope: Scope::User,
                category: category.into(),
                user: Some(n.clone()),
                question,
                truth,
                reference,
            });
        };
        q(
            "sports",
            format!("Which sports does {n} practise?"),
            list(r.bio.sports.iter().map(|s| s.name.clone()), &sports),
        );
        q(
            "interests",
            format!("What are {n}'s interests?"),
            list(r.bio.interests.iter().cloned(), &interests),
        );
        let how_often = if r.bio.sports.is_empty() {
            format!("{n} does not practise any sport.")
        } else {
            r.bio
                .sports
                .iter()
                .map(|s| format!("{n} practises {} {}.", s.name, s.frequency))
                .collect::<Vec<_>>()
                .join(" ")
        };
        q(
            "sport_frequency",
            format!("How often does {n} practise sport?"),
            Truth::Text { text: how_often },
        );
        if let Some(l) = r.level {
            q(
                "training_level",
                format!("What is {n}'s training level?"),
                Truth::Number {
                    value: l as f64,
                    tolerance: 0.0,
                },
            );
        }
        q(
            "poses_completed",
            format!("Which poses did {n} complete?"),
            list(r.completed(), &poses),
        );
        if let Some(f) = &r.feedback {
            q(
                "feedback",
                format!("What feedback did {n} give about the training?"),
                Truth::Text {
                    text: format!("{n} said: {f}"),
                },
            );
        }
    }
    out
}

/// An external question: `{"question", "ground_truth", "category", "user"?, "type"?}`.
#[derive(Debug, Deserialize)]
struct External {
    question: String,
    ground_truth: serde_json::Value,
    #[serde(default)]
    category: Option<String>,
    #[serde(default)]
    user: Option<String>,
    #[serde(default, rename = "type")]
    kind: Option<String>,
}

#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct QuestionsError {
    pub path: std::path::PathBuf,
    pub message: String,
}

/// A JSON list of external questions. `type` is text (default), count,
/// number, yes_no or list; a user question names its `user`.
pub fn load_external(path: &Path) -> Result<Vec<Question>, QuestionsError> {
    let err = |message: String| QuestionsError {
        path: path.into(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
    let items: Vec<External> = serde_json::from_str(&text).map_err(|e| {
        err(format!(
            "expected a JSON list of {{question, ground_truth, category}}: {e}"
        ))
    })?;
    let mut out = Vec::new();
    for (i, x) in items.into_iter().enumerate() {
        let at = |m: String| err(format!("item {}: {m}", i + 1));
        let gt = &x.ground_truth;
        let truth = match x.kind.as_deref().unwrap_or("text") {
            "text" => Truth::Text {
                text: gt
                    .as_str()
                    .map(String::from)
                    .unwrap_or_else(|| gt.to_string()),
            },
            "count" => Truth::Count {
                n: gt
                    .as_u64()
                    .ok_or_else(|| at("count needs a whole number".into()))?
                    as usize,
                names: Vec::new(),
            },
            "number" => Truth::Number {
                value: gt
                    .as_f64()
                    .ok_or_else(|| at("number needs a number".into()))?,
                tolerance: 0.0,
            },
            "yes_no" => Truth::YesNo {
                yes: match gt {
                    serde_json::Value::Bool(b) => *b,
                    serde_json::Value::String(s) if s.eq_ignore_ascii_case("yes") => true,
                    serde_json::Value::String(s) if s.eq_ignore_ascii_case("no") => false,
                    _ => return Err(at("yes_no needs true/false or \"yes\"/\"no\"".into())),
                },
            },
            "list" => {
                let items: Vec<String> = gt
                    .as_array()
                    .ok_or_else(|| at("list needs an array".into()))?
                    .iter()
                    .map(|v| {
                        v.as_str()
                            .map(String::from)
                            .unwrap_or_else(|| v.to_string())
                    })
                    .collect();
                Truth::List {
                    vocabulary: items.clone(),
                    items,
                }
            }
            other => {
                return Err(at(format!(
                    "unknown type {other:?}; types: text, count, number, yes_no, list"
                )))
            }
        };
        let scope = if x.user.is_some() {
            Scope::User
        } else {
            Scope::Population
        };
        out.push(Question {
            id: format!("external:{}", i + 1),
            scope,
            category: x.category.unwrap_or_else(|| "external".into()),
            user: x.user,
            question: x.question,
            reference: truth.render(),
            truth,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::bio::load_dir;
    use crate::memory::graph::sources::PoseAttempt;
    use std::collections::BTreeMap;

    fn attempt(pose: &str, success: bool) -> PoseAttempt {
        PoseAttempt {
            pose: pose.into(),
            success,
            mean_errors: BTreeMap::new(),
            time_to_success_s: success.then_some(5.0),
            time_held_s: None,
            frames: None,
        }
    }

    /// The shipped bios, each with a level and attempts made up from its index.
    fn records() -> Vec<Record> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/users");
        load_dir(&dir)
            .unwrap()
            .into_iter()
            .enumerate()
            .map(|(i, bio)| {
                let level = (i % 3) as u8 + 1;
                let poses = [
                    ["mountain", "chair", "tree"],
                    ["warrior", "triangle", "goddess"],
                    ["dancer", "half_moon", "side_angle"],
                ][level as usize - 1];
                Record {
                    name: bio.first_name().to_string(),
                    level: Some(level),
                    attempts: poses
                        .iter()
                        .enumerate()
                        .map(|(k, p)| attempt(p, (i + k) % 4 != 0))
                        .collect(),
                    feedback: Some("it was fun".into()),
                    summary: Some(format!("Name: {}", bio.first_name())),
                    session_dir: "x".into(),
                    bio,
                }
            })
            .collect()
    }

    fn find<'a>(qs: &'a [Question], text: &str) -> &'a Question {
        qs.iter()
            .find(|q| q.question == text)
            .unwrap_or_else(|| panic!("no question {text:?}"))
    }

    #[test]
    fn the_shipped_users_give_every_template_and_thirty_population_questions() {
        let recs = records();
        assert!(recs.len() >= 28);
        let u = user_questions(&recs);
        assert_eq!(u.len(), recs.len() * 6);
        let p = population_questions(&recs, 1);
        assert!(p.len() >= 30, "{} population questions", p.len());
        let ids: BTreeSet<&str> = p.iter().map(|q| q.id.as_str()).collect();
        assert_eq!(ids.len(), p.len(), "ids are unique");
        // Same seed, same questions.
        let again: Vec<String> = population_questions(&recs, 1)
            .into_iter()
            .map(|q| q.question)
            .collect();
        assert_eq!(
            again,
            p.iter().map(|q| q.question.clone()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn ground_truth_is_computed_from_bios_and_records() {
        let recs = records();
        let p = population_questions(&recs, 1);
        // Swimmers in data/users: Giulia, Hana, Chiara, Nora, Clara.
        let q = find(&p, "How many people practise swimming? List them.");
        let Truth::Count { n, names } = &q.truth else {
            panic!()
        };
        assert_eq!(*n, 5);
        for who in ["Giulia", "Hana", "Chiara", "Nora", "Clara"] {
            assert!(names.contains(&who.to_string()), "{names:?}");
        }
        let q = find(&p, "How many people do not practise any sport? List them.");
        assert_eq!(
            q.truth,
            Truth::Count {
                n: 3,
                names: vec!["Elena".into(), "Fatima".into(), "Tom".into()]
            }
        );
        for q in p.iter().filter(|q| q.category == "co_interest") {
            let words: Vec<&str> = q
                .question
                .trim_end_matches('?')
                .split(" interested in ")
                .collect();
            let x = words[1].trim_end_matches(" also");
            let y = words[2];
            let both = recs.iter().any(|r| {
                r.bio.interests.iter().any(|i| i == x) && r.bio.interests.iter().any(|i| i == y)
            });
            assert_eq!(q.truth, Truth::YesNo { yes: both }, "{}", q.question);
        }
        let u = user_questions(&recs);
        let giulia = u
            .iter()
            .find(|q| q.id == "user:giulia:poses_completed")
            .unwrap();
        let rec = recs.iter().find(|r| r.name == "Giulia").unwrap();
        let Truth::List { items, vocabulary } = &giulia.truth else {
            panic!()
        };
        assert_eq!(items, &rec.completed());
        assert!(vocabulary.len() >= 9);
        let level = u
            .iter()
            .find(|q| q.id == "user:giulia:training_level")
            .unwrap();
        assert_eq!(
            level.truth,
            Truth::Number {
                value: rec.level.unwrap() as f64,
                tolerance: 0.0
            }
        );
    }

    #[test]
    fn external_files_are_read_with_types_and_errors_say_where() {
        let dir = tempfile::TempDir::new().unwrap();
        let f = dir.path().join("q.json");
        std::fs::write(&f, r#"[{"question": "How many swim?", "ground_truth": 3, "category": "count", "type": "count"},
            {"question": "What does Ada like?", "ground_truth": "Ada likes chess.", "category": "user", "user": "Ada"}]"#).unwrap();
        let qs = load_external(&f).unwrap();
        assert_eq!(
            qs[0].truth,
            Truth::Count {
                n: 3,
                names: vec![]
            }
        );
        assert_eq!(qs[1].scope, Scope::User);
        std::fs::write(
            &f,
            r#"[{"question": "x", "ground_truth": "y", "type": "graph"}]"#,
        )
        .unwrap();
        let e = load_external(&f).unwrap_err().to_string();
        assert!(e.contains("item 1: unknown type \"graph\""), "{e}");
    }
}
