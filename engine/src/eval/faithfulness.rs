//! Faithfulness as Ragas defines it: the judge model splits the answer into
//! statements, then gives each a verdict (supported by the context or not);
//! the score is supported / total. Both steps run under grammars so a small
//! local judge always produces something that parses, and the parsers below
//! are what read the judge's text.

use crate::llm::{Grammar, LanguageModel, LlmError, Message, Role, SampleOpts};
use serde::Serialize;

const STATEMENTS_PROMPT: &str = include_str!("../../../prompts/eval/statements.md");
const VERDICTS_PROMPT: &str = include_str!("../../../prompts/eval/verdicts.md");
/// Statements per answer at most: the answers are one or two sentences.
pub const MAX_STATEMENTS: usize = 6;
/// Context shown to the judge, in characters.
pub const MAX_JUDGE_CONTEXT: usize = 10_000;

#[derive(Debug, thiserror::Error)]
pub enum JudgeError {
    #[error(transparent)]
    Llm(#[from] LlmError),
    #[error("cannot read the judge's {what}: {message} in {raw:?}")]
    Parse {
        what: &'static str,
        message: String,
        raw: String,
    },
}

#[derive(Debug, Clone, Serialize)]
pub struct Faithfulness {
    pub statements: Vec<String>,
    pub verdicts: Vec<bool>,
    /// supported / total; `None` when the answer makes no statement.
    pub score: Option<f64>,
}

/// Read `{"statements": [...]}` (or a bare list) from the judge's text.
pub fn parse_statements(raw: &str) -> Result<Vec<String>, JudgeError> {
    let err = |message: String| JudgeError::Parse {
        what: "statements",
        message,
        raw: raw.to_string(),
    };
    let v: serde_json::Value = serde_json::from_str(raw.trim()).map_err(|e| err(e.to_string()))?;
    let list = match &v {
        serde_json::Value::Array(a) => a,
        serde_json::Value::Object(o) => o
            .get("statements")
            .and_then(|s| s.as_array())
            .ok_or_else(|| err("no \"statements\" list".into()))?,
        _ => return Err(err("expected a list or an object".into())),
    };
    let out: Vec<String> = list
        .iter()
        .filter_map(|s| s.as_str())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    Ok(out)
}

/// Read `[{"statement": ..., "verdict": 0|1}, ...]` (Ragas' shape; also
/// `"yes"`/`"no"` and booleans) from the judge's text, expecting `n` verdicts.
pub fn parse_verdicts(raw: &str, n: usize) -> Result<Vec<bool>, JudgeError> {
    let err = |message: String| JudgeError::Parse {
        what: "verdicts",
        message,
        raw: raw.to_string(),
    };
    let v: serde_json::Value = serde_json::from_str(raw.trim()).map_err(|e| err(e.to_string()))?;
    let list = match &v {
        serde_json::Value::Array(a) => a.clone(),
        serde_json::Value::Object(o) => o
            .get("verdicts")
            .and_then(|s| s.as_array())
            .cloned()
            .ok_or_else(|| err("no \"verdicts\" list".into()))?,
        _ => return Err(err("expected a list or an object".into())),
    };
    let mut out = Vec::new();
    for item in &list {
        let verdict = item.get("verdict").unwrap_or(item);
        out.push(match verdict {
            serde_json::Value::Number(x) if x.as_f64() == Some(1.0) => true,
            serde_json::Value::Number(x) if x.as_f64() == Some(0.0) => false,
            serde_json::Value::Bool(b) => *b,
            serde_json::Value::String(s) if ["1", "yes", "true"].contains(&s.as_str()) => true,
            serde_json::Value::String(s) if ["0", "no", "false"].contains(&s.as_str()) => false,
            other => return Err(err(format!("verdict {other} is not 0 or 1"))),
        });
    }
    if out.len() != n {
        return Err(err(format!("{} verdicts for {n} statements", out.len())));
    }
    Ok(out)
}

fn statements_grammar() -> Grammar {
    let ch = "[ !#-\\[\\]-~¡-ž’‘–—…]";
    Grammar {
        gbnf: format!(
            "root ::= item (\"\\\", \\\"\" item){{0,{}}} \"\\\"]}}\"\nitem ::= {ch}{{1,200}}\n",
            MAX_STATEMENTS - 1
        ),
        end: "\"]}".into(),
    }
}

/// Step one: the answer as statements.
pub fn statements(
    judge: &mut dyn LanguageModel,
    question: &str,
    answer: &str,
) -> Result<Vec<String>, JudgeError> {
    judge.start(&[
        Message::new(Role::System, STATEMENTS_PROMPT.trim().to_string()),
        Message::new(
            Role::User,
            format!("Question: {question}\nAnswer: {}", answer.replace('"', "'")),
        ),
    ])?;
    let lead = "{\"statements\": [\"";
    judge.push(lead)?;
    let raw = judge.sample(&statements_grammar(), &SampleOpts::greedy(160), &mut |_| {})?;
    let mut v = parse_statements(&format!("{lead}{raw}"))?;
    v.truncate(MAX_STATEMENTS);
    Ok(v)
}

/// Step two: a verdict per statement against `context`. The statement is
/// forced right before its verdict, so the judge reads what it decides on.
pub fn verdicts(
    judge: &mut dyn LanguageModel,
    context: &str,
    statements: &[String],
) -> Result<Vec<bool>, JudgeError> {
    if statements.is_empty() {
        return Ok(Vec::new());
    }
    let context: String = context.chars().take(MAX_JUDGE_CONTEXT).collect();
    let listed: Vec<String> = statements
        .iter()
        .enumerate()
        .map(|(i, s)| format!("{}. {s}", i + 1))
        .collect();
    judge.start(&[
        Message::new(Role::System, VERDICTS_PROMPT.replace("{context}", &context)),
        Message::new(
            Role::User,
            format!(
                "Statements:\n{}\nReply with JSON: [{{\"statement\": ..., \"verdict\": 0 or 1}}, ...]",
                listed.join("\n")
            ),
        ),
    ])?;
    let mut text = String::from("[");
    judge.push("[")?;
    for (i, s) in statements.iter().enumerate() {
        let lead = format!(
            "{}{{\"statement\": {}, \"verdict\": ",
            if i == 0 { "" } else { ", " },
            serde_json::to_string(s).expect("a string serialises")
        );
        judge.push(&lead)?;
        text.push_str(&lead);
        let v = judge.sample(
            &Grammar::one_of(&["1", "0"], "}"),
            &SampleOpts::greedy(3),
            &mut |_| {},
        )?;
        text.push_str(&v);
    }
    judge.push("]")?;
    text.push(']');
    parse_verdicts(&text, statements.len())
}

pub fn score(verdicts: &[bool]) -> Option<f64> {
    if verdicts.is_empty() {
        None
    } else {
        Some(verdicts.iter().filter(|v| **v).count() as f64 / verdicts.len() as f64)
    }
}

/// Both steps for one context.
pub fn faithfulness(
    judge: &mut dyn LanguageModel,
    question: &str,
    answer: &str,
    context: &str,
) -> Result<Faithfulness, JudgeError> {
    let statements = statements(judge, question, answer)?;
    let verdicts = verdicts(judge, context, &statements)?;
    Ok(Faithfulness {
        score: score(&verdicts),
        statements,
        verdicts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::FakeLlm;
    use serde_json::json;

    #[test]
    fn parses_statements_in_both_shapes() {
        assert_eq!(
            parse_statements(r#"{"statements": ["Giulia swims.", " Giulia paints. "]}"#).unwrap(),
            vec!["Giulia swims.", "Giulia paints."]
        );
        assert_eq!(parse_statements(r#"["a", ""]"#).unwrap(), vec!["a"]);
        let e = parse_statements(r#"{"claims": []}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no \"statements\" list"), "{e}");
        assert!(parse_statements("not json").is_err());
    }

    #[test]
    fn parses_verdicts_and_counts_them() {
        let raw = r#"[{"statement": "a", "verdict": 1}, {"statement": "b", "verdict": 0}]"#;
        assert_eq!(parse_verdicts(raw, 2).unwrap(), vec![true, false]);
        assert_eq!(
            parse_verdicts(r#"{"verdicts": ["yes", false]}"#, 2).unwrap(),
            vec![true, false]
        );
        let e = parse_verdicts(raw, 3).unwrap_err().to_string();
        assert!(e.contains("2 verdicts for 3 statements"), "{e}");
        assert!(parse_verdicts(r#"[{"verdict": 7}]"#, 1).is_err());
        assert_eq!(score(&[true, false, false, true]), Some(0.5));
        assert_eq!(score(&[]), None);
    }

    #[test]
    fn an_unsupported_answer_scores_low() {
        // The judge splits the answer in two and supports neither (a bare
        // scripted string answers every span of its turn).
        let mut judge = FakeLlm::new([json!(r#"Tom swims", "Tom paints"#), json!("0")]);
        let f = faithfulness(
            &mut judge,
            "What does Tom do?",
            "Tom swims and paints.",
            "Tom runs.",
        )
        .unwrap();
        assert_eq!(f.statements, vec!["Tom swims", "Tom paints"]);
        assert_eq!(f.score, Some(0.0));
    }
}
