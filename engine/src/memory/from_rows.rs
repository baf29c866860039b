//! The answer a model-written query's rows give by themselves, when the
//! question asks how many, who or which: the count and every name, said by
//! code. The 0.5B model, shown ten swimmers, answered "Valentina Greco";
//! a count with its list is what a lab asked for, and it is exact for the
//! query that ran (which `--show-query` prints).

use crate::memory::graph::cypher::QueryResult;
use crate::memory::planner::and_list;
use serde_json::Value;

/// Whether the question says one of `words`, each padded with spaces.
fn says(question: &str, words: &[&str]) -> bool {
    let q = format!(
        " {} ",
        question.to_lowercase().replace(['?', ',', '.', '!'], " ")
    );
    words.iter().any(|w| q.contains(&format!(" {w} ")))
}

/// Whether `question` asks for a count or a list ("How many …", "Who …",
/// "Which users …", "List …", "Quanti …", "Chi …").
pub fn asks_count_or_list(question: &str) -> bool {
    says(
        question,
        &[
            "how many",
            "number of",
            "who",
            "whom",
            "which",
            "list",
            "quanti",
            "quante",
            "chi",
            "quali",
            "elenca",
        ],
    )
}

/// Whether the question is about people ("who", "people", "users"): then
/// the count is said as people.
fn about_people(question: &str) -> bool {
    says(
        question,
        &[
            "who",
            "whom",
            "people",
            "users",
            "persons",
            "participants",
            "anyone",
            "chi",
            "persone",
            "utenti",
        ],
    )
}

fn strings(v: &Value, out: &mut Vec<String>) -> bool {
    match v {
        Value::String(s) if !s.is_empty() => {
            if !out.contains(s) {
                out.push(s.clone());
            }
            true
        }
        Value::Array(a) => a.iter().all(|x| strings(x, out)),
        _ => false,
    }
}

/// The answer from `r` alone, or `None` when its shape says nothing plain
/// (several text columns, a number per row): the model answers those.
pub fn answer(question: &str, r: &QueryResult) -> Option<String> {
    if !asks_count_or_list(question) || r.truncated {
        return None;
    }
    let people = about_people(question);
    let mut names: Vec<String> = Vec::new();
    let mut count: Option<u64> = None;
    for row in &r.rows {
        let (mut texts, mut numbers, mut lists) = (0, 0, 0);
        for v in row {
            match v {
                Value::Number(n) => {
                    numbers += 1;
                    count = Some(n.as_u64()?);
                }
                Value::Null => {}
                other => {
                    texts += 1;
                    lists += usize::from(other.is_array());
                    if !strings(other, &mut names) {
                        return None;
                    }
                }
            }
        }
        // A number beside one name ("tennis | 2": the most common sport) or
        // a number per row is a table, not a count with its list.
        if texts > 1 || numbers > 1 || (numbers == 1 && (r.rows.len() > 1 || texts > lists)) {
            return None;
        }
    }
    if names.is_empty() && count.is_none() && !r.rows.is_empty() {
        return None;
    }
    let n = count.unwrap_or(names.len() as u64);
    let counted = people || question.to_lowercase().contains("how many") || count.is_some();
    let noun = match (people, n) {
        (true, 1) => "1 person".to_string(),
        (true, n) => format!("{n} people"),
        (false, n) => n.to_string(),
    };
    Some(match (names.is_empty(), counted) {
        (true, _) => format!("{noun}."),
        (false, true) => format!("{noun}: {}.", and_list(&names)),
        (false, false) => format!("{}.", and_list(&names)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn result(columns: &[&str], rows: Vec<Vec<Value>>) -> QueryResult {
        QueryResult {
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows,
            truncated: false,
        }
    }

    #[test]
    fn counts_and_lists_are_said_whole() {
        let r = result(
            &["people", "names"],
            vec![vec![json!(3), json!(["Ada", "Bo", "Cy"])]],
        );
        assert_eq!(
            answer("Who swims?", &r).as_deref(),
            Some("3 people: Ada, Bo and Cy.")
        );
        let r = result(&["name"], vec![vec![json!("Ada")], vec![json!("Bo")]]);
        assert_eq!(
            answer("Which users run?", &r).as_deref(),
            Some("2 people: Ada and Bo.")
        );
        assert_eq!(
            answer("Which sports are played?", &r).as_deref(),
            Some("Ada and Bo.")
        );
        let r = result(&["n"], vec![vec![json!(0)]]);
        assert_eq!(
            answer("How many people ski?", &r).as_deref(),
            Some("0 people.")
        );
        let r = result(&["name"], vec![]);
        assert_eq!(answer("Chi scia?", &r).as_deref(), Some("0 people."));
    }

    #[test]
    fn tables_and_free_questions_are_left_to_the_model() {
        let r = result(&["name"], vec![vec![json!("Ada")]]);
        assert_eq!(answer("What did Ada say about the robot?", &r), None);
        let r = result(
            &["sport", "n"],
            vec![
                vec![json!("tennis"), json!(2)],
                vec![json!("golf"), json!(1)],
            ],
        );
        assert_eq!(answer("Which sport is the most common?", &r), None);
        let r = result(&["name", "sport"], vec![vec![json!("Ada"), json!("golf")]]);
        assert_eq!(answer("Who plays what?", &r), None);
        let r = result(&["sport", "n"], vec![vec![json!("tennis"), json!(2)]]);
        assert_eq!(answer("Which sport is the most common?", &r), None);
    }
}
