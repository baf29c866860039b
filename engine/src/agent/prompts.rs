//! Prompt templates, one file per stage and language under `prompts/`. They are
//! compiled in as defaults; `--prompts DIR` reads a directory of the same layout.

use crate::agent::tools::Tool;
use crate::lang::Lang;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

const FILES: [&str; 10] = [
    "system",
    "identify",
    "profile",
    "plan",
    "show_pose",
    "chat",
    "feedback",
    "goodbye",
    "summary",
    "phrases",
];

macro_rules! embedded {
    ($lang:literal) => {
        [
            include_str!(concat!("../../../prompts/", $lang, "/system.md")),
            include_str!(concat!("../../../prompts/", $lang, "/identify.md")),
            include_str!(concat!("../../../prompts/", $lang, "/profile.md")),
            include_str!(concat!("../../../prompts/", $lang, "/plan.md")),
            include_str!(concat!("../../../prompts/", $lang, "/show_pose.md")),
            include_str!(concat!("../../../prompts/", $lang, "/chat.md")),
            include_str!(concat!("../../../prompts/", $lang, "/feedback.md")),
            include_str!(concat!("../../../prompts/", $lang, "/goodbye.md")),
            include_str!(concat!("../../../prompts/", $lang, "/summary.md")),
            include_str!(concat!("../../../prompts/", $lang, "/phrases.toml")),
        ]
    };
}

#[derive(Debug, thiserror::Error)]
pub enum PromptError {
    #[error("cannot read prompt {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("prompt {path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

/// Fixed sentences the code speaks itself (not the model).
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phrases {
    pub pose_done: String,
    pub pose_failed: String,
    pub fallback: String,
    pub refused: String,
    pub memory_intro: String,
    pub user_says: String,
    pub allowed: String,
    /// The words of a turn the operator forces (`{tool}`): what the model
    /// reads in place of the user's.
    pub operator: String,
    pub ask_name: Vec<String>,
    pub greet_new: Vec<String>,
    pub greet_known: Vec<String>,
    pub ask_sports: Vec<String>,
    pub ask_yoga: Vec<String>,
    pub ack: Vec<String>,
    pub plan: Vec<String>,
    pub show_pose: Vec<String>,
    pub skip_pose: Vec<String>,
    pub feedback: Vec<String>,
    pub stop_feedback: Vec<String>,
    pub goodbye: Vec<String>,
    pub back_identify: String,
    pub back_plan: String,
    pub back_pose: String,
    pub back_holding: String,
    pub back_feedback: String,
    pub back_goodbye: String,
    pub chat_robot: String,
    pub chat_name: String,
    /// The model's whole job when code decides the stages: answering.
    pub answer_rules: String,
    pub chat_unsure: String,
    pub memory_none: String,
    pub memory_last: String,
    pub memory_failed: String,
    pub memory_difficulties: String,
}

#[derive(Debug, Clone)]
pub struct LangPrompts {
    pub system: String,
    pub stages: HashMap<Tool, String>,
    pub summary: String,
    pub phrases: Phrases,
}

#[derive(Debug, Clone)]
pub struct Prompts {
    en: LangPrompts,
    it: LangPrompts,
}

impl Prompts {
    pub fn embedded() -> Self {
        let build = |texts: [&str; 10], lang: &str| {
            let owned: Vec<String> = texts.iter().map(|s| s.to_string()).collect();
            assemble(owned, Path::new(&format!("prompts/{lang}")))
                .expect("embedded prompts are valid")
        };
        Self {
            en: build(embedded!("en"), "en"),
            it: build(embedded!("it"), "it"),
        }
    }

    pub fn load(dir: &Path) -> Result<Self, PromptError> {
        let read = |lang: &str| -> Result<LangPrompts, PromptError> {
            let d = dir.join(lang);
            let mut texts = Vec::new();
            for f in FILES {
                let ext = if f == "phrases" { "toml" } else { "md" };
                let path = d.join(format!("{f}.{ext}"));
                texts.push(
                    std::fs::read_to_string(&path)
                        .map_err(|source| PromptError::Read { path, source })?,
                );
            }
            assemble(texts, &d)
        };
        Ok(Self {
            en: read("en")?,
            it: read("it")?,
        })
    }

    pub fn lang(&self, lang: Lang) -> &LangPrompts {
        match lang {
            Lang::En => &self.en,
            Lang::It => &self.it,
        }
    }
}

fn assemble(mut t: Vec<String>, dir: &Path) -> Result<LangPrompts, PromptError> {
    let phrases: Phrases = toml::from_str(&t[9]).map_err(|e| PromptError::Invalid {
        path: dir.join("phrases.toml"),
        message: e.to_string(),
    })?;
    let mut stages = HashMap::new();
    for (i, tool) in Tool::ALL.into_iter().enumerate() {
        stages.insert(tool, t[i + 1].trim().to_string());
    }
    Ok(LangPrompts {
        system: std::mem::take(&mut t[0]).trim().to_string(),
        stages,
        summary: t[8].trim().to_string(),
        phrases,
    })
}

/// Replace `{key}` placeholders.
pub fn fill(template: &str, vars: &[(&str, &str)]) -> String {
    let mut s = template.to_string();
    for (k, v) in vars {
        s = s.replace(&format!("{{{k}}}"), v);
    }
    s
}
