//! What the study recorded per user, read back from the memory datasets, and
//! the ground-truth answers with their types, computed from bios and records.

use super::bio::Bio;
use crate::agent::tools::Tool;
use crate::memory::dataset::summary::parse as summary_fields;
use crate::memory::graph::sources::{parse_meta, PoseAttempt};
use crate::session::SessionEvent;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The answer a question should get, typed so that countable answers are
/// scored exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Truth {
    /// A number of people (or things), with who they are when that is asked.
    Count {
        n: usize,
        names: Vec<String>,
    },
    /// Items the answer must name, out of a vocabulary of possible ones (to
    /// count wrong names against precision).
    List {
        items: Vec<String>,
        vocabulary: Vec<String>,
    },
    YesNo {
        yes: bool,
    },
    Number {
        value: f64,
        tolerance: f64,
    },
    Text {
        text: String,
    },
}

impl Truth {
    pub fn kind(&self) -> &'static str {
        match self {
            Truth::Count { .. } => "count",
            Truth::List { .. } => "list",
            Truth::YesNo { .. } => "yes_no",
            Truth::Number { .. } => "number",
            Truth::Text { .. } => "text",
        }
    }

    /// The ground truth as a sentence: the reference context the paper's
    /// scoring used, and the `ground_truth` column of the results.
    pub fn render(&self) -> String {
        let list = |v: &[String]| {
            if v.is_empty() {
                "none".to_string()
            } else {
                v.join(", ")
            }
        };
        match self {
            Truth::Count { n, names } if names.is_empty() => format!("{n}."),
            Truth::Count { n, names } => format!("{n}: {}.", list(names)),
            Truth::List { items, .. } => format!("{}.", list(items)),
            Truth::YesNo { yes } => (if *yes { "Yes." } else { "No." }).to_string(),
            Truth::Number { value, .. } => format!("{}.", fmt_num(*value)),
            Truth::Text { text } => text.clone(),
        }
    }
}

pub fn fmt_num(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{}", v.round() as i64)
    } else {
        format!("{v:.1}")
    }
}

/// One study participant: the bio and what their session left on disk.
#[derive(Debug, Clone)]
pub struct Record {
    pub bio: Bio,
    /// The name memory knows them by (what the tutor identified).
    pub name: String,
    pub level: Option<u8>,
    pub attempts: Vec<PoseAttempt>,
    /// What the user answered when the tutor asked for feedback.
    pub feedback: Option<String>,
    pub summary: Option<String>,
    pub session_dir: PathBuf,
}

impl Record {
    pub fn completed(&self) -> Vec<String> {
        self.attempts
            .iter()
            .filter(|a| a.success)
            .map(|a| a.pose.clone())
            .collect()
    }

    pub fn failed(&self) -> Vec<String> {
        self.attempts
            .iter()
            .filter(|a| !a.success)
            .map(|a| a.pose.clone())
            .collect()
    }
}

#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct RecordError {
    pub path: PathBuf,
    pub message: String,
}

/// Read a participant's session folder: `Summary.txt` (name, level),
/// `Meta_Performance.csv` (poses) and `session.log` (the feedback answer).
pub fn read_record(bio: Bio, dir: &Path) -> Result<Record, RecordError> {
    let err = |path: &Path, message: String| RecordError {
        path: path.into(),
        message,
    };
    let summary_path = dir.join(crate::memory::dataset::SUMMARY);
    let summary = std::fs::read_to_string(&summary_path).ok();
    let fields = summary.as_deref().map(summary_fields).unwrap_or_default();
    let from_dir = dir
        .parent()
        .and_then(|p| p.file_name())
        .map(|s| s.to_string_lossy().to_string());
    let name = fields
        .get("name")
        .cloned()
        .or(from_dir)
        .unwrap_or_else(|| bio.first_name().to_string());
    let level = fields
        .get("training level")
        .and_then(|l| l.trim().parse().ok());
    let meta = dir.join(crate::memory::dataset::META_PERFORMANCE);
    let attempts = match std::fs::read_to_string(&meta) {
        Ok(t) => parse_meta(&meta, &t).map_err(|e| err(&meta, e.message))?,
        Err(_) => Vec::new(),
    };
    let log = dir.join(crate::memory::dataset::SESSION_LOG);
    let feedback = std::fs::read_to_string(&log)
        .ok()
        .and_then(|t| feedback_answer(&t));
    Ok(Record {
        bio,
        name,
        level,
        attempts,
        feedback,
        summary,
        session_dir: dir.into(),
    })
}

/// The user's words in the turn after the tutor asked for feedback.
pub fn feedback_answer(log: &str) -> Option<String> {
    let mut asked = false;
    for line in log.lines() {
        let Ok(SessionEvent::Turn { user, stage, .. }) = serde_json::from_str::<SessionEvent>(line)
        else {
            continue;
        };
        if asked {
            return Some(user);
        }
        asked = stage == Tool::Feedback;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A session log's line for a turn on `call` after the user said `user`.
    fn turn(call: crate::agent::tools::ToolCall, user: &str) -> String {
        SessionEvent::Turn {
            turn: 1,
            line: 1,
            user: user.into(),
            stage: call.tool(),
            tool: call,
            intent: None,
            expected: None,
            matched: None,
            oracle: None,
            oracle_match: None,
            utterance: "ok".into(),
            refusals: vec![],
            legal: vec![],
            latency_ms: 1.0,
            first_sentence_ms: None,
            prompt_tokens: 1,
            clock: 0.0,
            prompt_tokens_evaluated: 1,
            working_memory: serde_json::json!({}),
        }
        .to_string()
    }

    #[test]
    fn feedback_is_the_answer_after_the_question() {
        use crate::agent::tools::ToolCall;
        let log = [
            turn(
                ToolCall::ShowPose {
                    pose: "tree".into(),
                },
                "ok",
            ),
            SessionEvent::Warm {
                prompt_tokens: 1,
                ms: 1.0,
            }
            .to_string(),
            turn(ToolCall::Feedback, "done"),
            turn(ToolCall::Goodbye, "I loved the tree pose"),
        ]
        .join("\n");
        assert_eq!(
            feedback_answer(&log).as_deref(),
            Some("I loved the tree pose")
        );
        assert_eq!(feedback_answer(&turn(ToolCall::Chat, "hi")), None);
    }

    #[test]
    fn renders_truths() {
        let t = Truth::Count {
            n: 2,
            names: vec!["Ada".into(), "Bea".into()],
        };
        assert_eq!(t.render(), "2: Ada, Bea.");
        assert_eq!(Truth::YesNo { yes: false }.render(), "No.");
        assert_eq!(
            Truth::Number {
                value: 66.66,
                tolerance: 5.0
            }
            .render(),
            "66.7."
        );
    }
}
