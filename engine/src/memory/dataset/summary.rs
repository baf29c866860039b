//! `Summary.txt`: the structured summary of the architecture note, written
//! and read here. What goes in it is the agent's business
//! (`crate::agent::summary`); its layout, headings and the words that mean
//! "nothing" are defined once, here.

use std::collections::BTreeMap;

/// The free-text fields, in order, with their headings.
pub const FIELDS: [(&str, &str); 7] = [
    ("hobbies", "Hobbies"),
    ("current_sports", "Current sports"),
    ("past_sports", "Past sports"),
    ("yoga_experience", "Yoga experience"),
    ("difficulties", "Difficulties"),
    ("feedback", "Feedback"),
    ("other", "Other"),
];

/// The fields a user states facts for (the free-text fields but `other`):
/// the keys of a dialogue's `meta.facts` besides `name`.
pub const FACT_FIELDS: [&str; 6] = [
    "current_sports",
    "hobbies",
    "past_sports",
    "yoga_experience",
    "difficulties",
    "feedback",
];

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
    let real: Vec<String> = items.iter().filter(|i| !is_none(i)).cloned().collect();
    if real.is_empty() {
        "none".to_string()
    } else {
        real.join(", ")
    }
}

/// The general section: what the session knows for sure.
#[derive(Debug, Clone, Default)]
pub struct Head {
    pub name: Option<String>,
    pub session: String,
    /// The session language's code (`en`, `it`).
    pub language: String,
    pub level: Option<u8>,
    pub done: Vec<String>,
    pub failed: Vec<String>,
    pub not_reached: Vec<String>,
}

/// The whole summary text.
pub fn render(head: &Head, fields: &[(String, String)]) -> String {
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
        head.name.as_deref().unwrap_or("unknown")
    ));
    s.push_str(&format!("Session: {}\n", head.session));
    s.push_str(&format!("Language: {}\n", head.language));
    s.push_str(&format!(
        "Training level: {}\n",
        head.level
            .map(|l| l.to_string())
            .unwrap_or_else(|| "not chosen".into())
    ));
    s.push_str(&format!("Poses done: {}\n", list(&head.done)));
    s.push_str(&format!("Poses failed: {}\n", list(&head.failed)));
    s.push_str(&format!("Poses not reached: {}\n", list(&head.not_reached)));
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

/// The `Key: value` lines of a summary, keys lowercased (any layout: the
/// dataset's own, or a plain per-user summary file).
pub fn parse(text: &str) -> BTreeMap<String, String> {
    text.lines()
        .filter_map(|l| l.split_once(':'))
        .filter(|(k, _)| !k.trim().is_empty() && k.len() < 40 && !k.contains('#'))
        .map(|(k, v)| (k.trim().to_lowercase(), v.trim().to_string()))
        .collect()
}

/// The free-text fields of a summary by key ([`FIELDS`]), as written.
pub fn fields(text: &str) -> BTreeMap<String, String> {
    let lines = parse(text);
    FIELDS
        .iter()
        .filter_map(|(key, heading)| {
            lines
                .get(&heading.to_lowercase())
                .map(|v| (key.to_string(), v.clone()))
        })
        .collect()
}

/// Words that mean "nothing" in the summary's fields and the model's answers.
pub fn is_none(s: &str) -> bool {
    matches!(
        s.trim()
            .to_lowercase()
            .trim_matches(|c: char| !c.is_alphanumeric()),
        "" | "none"
            | "nessuno"
            | "nessuna"
            | "niente"
            | "n/a"
            | "na"
            | "unknown"
            | "nothing"
            | "no"
            | "null"
    )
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
