//! Questions about everyone with one filter turned round ("Who does not
//! practise swimming?", "Chi non parla italiano?"): everyone the graph
//! knows less those the filter holds for, by code and exact. Only a plain
//! "not" is read so: "never" and "didn't" are about the past, "neither …
//! nor" and "except" name more than one thing, and those go to the model.

use super::{any, quote};

/// The one filter the question names, as the planner found it.
pub(super) enum Filter<'a> {
    Sport(&'a str),
    Hobby(&'a str),
    Language(&'a str),
    Level(u8),
}

/// Whether the question's negation is a plain "not" this module reads.
pub(super) fn plain_not(q: &str) -> bool {
    any(
        q,
        &[
            "not", "don't", "doesn't", "isn't", "aren't", "non", "do not", "does not",
        ],
    ) && !any(
        q,
        &[
            "never", "neither", "nor", "except", "without", "didn't", "haven't", "hasn't",
            "wasn't", "weren't", "mai", "nessuno", "nessuna", "tranne", "used to",
        ],
    )
}

/// The query and the words of its answer ("do not practise swimming").
pub(super) fn query(f: Filter<'_>) -> (String, String) {
    let rest = |pattern: String, var: &str| {
        format!(
            "MATCH (p:Person) OPTIONAL MATCH {pattern} WITH p, count({var}) AS n WHERE n = 0 RETURN p.name AS name ORDER BY name"
        )
    };
    match f {
        Filter::Sport(s) => (
            rest(
                format!(
                    "(p)-[r:PRACTISES]->(s:Sport {{name: {}}}) WHERE r.current",
                    quote(s)
                ),
                "s",
            ),
            format!("do not practise {s}"),
        ),
        Filter::Hobby(h) => (
            rest(
                format!("(p)-[:ENJOYS]->(h:Hobby {{name: {}}})", quote(h)),
                "h",
            ),
            format!("do not enjoy {h}"),
        ),
        Filter::Language(l) => (
            rest(
                format!("(p)-[:SPEAKS]->(l:Language {{name: {}}})", quote(l)),
                "l",
            ),
            format!("do not speak {l}"),
        ),
        Filter::Level(l) => {
            let word = ["beginner", "intermediate", "advanced"][l as usize - 1];
            (
                rest(
                    format!("(p)-[:HAS_LEVEL]->(t:TrainingLevel) WHERE t.level = {l}"),
                    "t",
                ),
                format!("are not at the {word} level (level {l})"),
            )
        }
    }
}
