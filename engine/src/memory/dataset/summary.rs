//! `Summary.txt`: the structured summary of the architecture note. The general
//! section comes from the working memory (facts the code knows); the model
//! fills the interests and training sections field by field from the chat.

use crate::agent::lang::Lang;
use crate::agent::prompts::Prompts;
use crate::agent::working_memory::WorkingMemory;
use crate::llm::{Grammar, LanguageModel, LlmError, Message, Role, SampleOpts};

/// Fields the model writes, in order, with their headings.
pub const FIELDS: [(&str, &str); 7] = [
    ("hobbies", "Hobbies"),
    ("current_sports", "Current sports"),
    ("past_sports", "Past sports"),
    ("yoga_experience", "Yoga experience"),
    ("difficulties", "Difficulties"),
    ("feedback", "Feedback"),
    ("other", "Other"),
];

/// The summary's fields from the facts the user stated, as code filed them
/// during the session ([`crate::agent::facts`]): nothing here is written by a
/// model, so nothing is invented or copied from a prompt's example.
pub fn fields_from_facts(wm: &WorkingMemory) -> Vec<(String, String)> {
    FIELDS
        .iter()
        .map(|(key, _)| {
            let items = wm.facts.field(key);
            let v = if items.is_empty() {
                "none".to_string()
            } else {
                items.join(", ")
            };
            (key.to_string(), v)
        })
        .collect()
}

/// Ask the model for the summary fields (the design before facts were
/// captured by code; kept for comparison runs). The chat is the whole transcript.
pub fn write_fields(
    llm: &mut dyn LanguageModel,
    prompts: &Prompts,
    lang: Lang,
    transcript: &str,
) -> Result<Vec<(String, String)>, LlmError> {
    let p = prompts.lang(lang);
    let messages = [
        Message::new(Role::System, p.summary.clone()),
        Message::new(Role::User, transcript.to_string()),
    ];
    llm.start(&messages)?;
    let mut out = Vec::new();
    for (i, (key, _)) in FIELDS.iter().enumerate() {
        let lead = if i == 0 { "{" } else { "," };
        llm.push(&format!("{lead}\"{key}\":\""))?;
        // Short spans: greedy decoding of a small model loops ("none, none, ...")
        // when given room. A mild bias against "none" makes the model look for the
        // fact first; it still writes "none" when nothing fits.
        let mut opts = SampleOpts::greedy(20);
        opts.prefer.push(("none".to_string(), -1.5));
        let raw = llm.sample(&Grammar::text(80, "\""), &opts, &mut |_| {})?;
        out.push((key.to_string(), tidy(raw.trim_end_matches('"'))));
    }
    llm.push("}")?;
    Ok(out)
}

/// A small model loops within a short span ("none, none, none," or the same
/// clause three times): keep each comma-separated item once, drop empty ones
/// and a "none" beside real items.
pub fn tidy(raw: &str) -> String {
    let mut items: Vec<String> = Vec::new();
    for part in raw.split(',') {
        let p = part.trim().trim_end_matches('.').trim();
        if p.is_empty() || items.iter().any(|i| i.eq_ignore_ascii_case(p)) {
            continue;
        }
        items.push(p.to_string());
    }
    let real: Vec<String> = items
        .iter()
        .filter(|i| !crate::memory::graph::sources::is_none(i))
        .cloned()
        .collect();
    if real.is_empty() {
        "none".to_string()
    } else {
        real.join(", ")
    }
}

/// The whole summary text.
pub fn render(wm: &WorkingMemory, session_id: &str, fields: &[(String, String)]) -> String {
    let none = "none";
    let list = |v: &Vec<String>| {
        if v.is_empty() {
            none.to_string()
        } else {
            v.join(", ")
        }
    };
    let mut s = String::new();
    s.push_str("# General information\n");
    s.push_str(&format!(
        "Name: {}\n",
        wm.user_name.as_deref().unwrap_or("unknown")
    ));
    s.push_str(&format!("Session: {session_id}\n"));
    s.push_str(&format!("Language: {}\n", wm.language));
    s.push_str(&format!(
        "Training level: {}\n",
        wm.training_level
            .map(|l| l.to_string())
            .unwrap_or_else(|| "not chosen".into())
    ));
    let done: Vec<String> = wm
        .poses_shown
        .iter()
        .filter(|p| !wm.poses_failed.contains(p))
        .cloned()
        .collect();
    s.push_str(&format!("Poses done: {}\n", list(&done)));
    s.push_str(&format!("Poses failed: {}\n", list(&wm.poses_failed)));
    s.push_str(&format!(
        "Poses not reached: {}\n",
        list(
            &wm.poses_remaining
                .iter()
                .chain(&wm.poses_skipped)
                .cloned()
                .collect()
        )
    ));
    let field = |k: &str| {
        fields
            .iter()
            .find(|(f, _)| f == k)
            .map(|(_, v)| v.as_str())
            .filter(|v| !v.is_empty())
            .unwrap_or(none)
    };
    s.push_str("\n# Interests and activities\n");
    for (k, h) in &FIELDS[..4] {
        s.push_str(&format!("{h}: {}\n", field(k)));
    }
    s.push_str("\n# Training\n");
    for (k, h) in &FIELDS[4..] {
        s.push_str(&format!("{h}: {}\n", field(k)));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tidy_drops_loops_and_stray_nones() {
        assert_eq!(tidy("none, none, none,"), "none");
        assert_eq!(
            tidy("a little, years ago, a little, years ago"),
            "a little, years ago"
        );
        assert_eq!(tidy("swimming, none"), "swimming");
        assert_eq!(tidy(" painting and pottery "), "painting and pottery");
    }
}
