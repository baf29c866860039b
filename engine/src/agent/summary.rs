//! What the agent writes into `Summary.txt`: the facts code filed as the user
//! spoke (the default), or fields the model writes from the chat (the
//! earlier design, kept for comparison runs); the layout is the dataset's
//! ([`crate::memory::dataset::summary`]).

use crate::agent::prompts::Prompts;
use crate::agent::working_memory::WorkingMemory;
use crate::lang::Lang;
use crate::llm::{Grammar, LanguageModel, LlmError, Message, Role, SampleOpts};
use crate::memory::dataset::summary::{tidy, Head, FIELDS};

/// The general section from what the session knows.
pub fn head(wm: &WorkingMemory, session_id: &str) -> Head {
    Head {
        name: wm.user_name.clone(),
        session: session_id.to_string(),
        language: wm.language.to_string(),
        level: wm.training_level,
        done: wm
            .poses_shown
            .iter()
            .filter(|p| !wm.poses_failed.contains(p))
            .cloned()
            .collect(),
        failed: wm.poses_failed.clone(),
        not_reached: wm
            .poses_remaining
            .iter()
            .chain(&wm.poses_skipped)
            .cloned()
            .collect(),
    }
}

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
                // One item per fact: the commas of the user's own words ("I
                // swim in the sea most mornings, April to October") would
                // read as facts of their own, so a fact's details are kept
                // with it by a dash.
                items
                    .iter()
                    .map(|i| {
                        i.replace(", ", " - ")
                            .replace("; ", " - ")
                            .replace(';', " ")
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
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
