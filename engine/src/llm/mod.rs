//! The seam between the interaction manager and a language model.
//!
//! A reply is built as a sequence of steps on one open assistant turn: text the
//! engine forces (JSON punctuation, field names) and spans the model samples under
//! a grammar. Forcing the structure instead of sampling it makes every reply parse
//! by construction and saves decode steps, which dominate latency on two cores.

use std::fmt;

/// One chat message in the prompt.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Message {
    pub role: Role,
    pub content: String,
}

impl Message {
    pub fn new(role: Role, content: impl Into<String>) -> Self {
        Self {
            role,
            content: content.into(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    System,
    User,
    Assistant,
}

impl Role {
    pub fn as_str(self) -> &'static str {
        match self {
            Role::System => "system",
            Role::User => "user",
            Role::Assistant => "assistant",
        }
    }
}

mod grammar;
pub use grammar::{gbnf_literal, Grammar};

/// How to sample one span.
#[derive(Debug, Clone, Default)]
pub struct SampleOpts {
    pub max_tokens: u32,
    /// 0 is greedy.
    pub temperature: f32,
    /// Text whose tokens are penalised: small models like to echo the user's
    /// words back as their own reply.
    pub avoid: Option<String>,
    /// Logit bias for the first token of each text: the state machine's prior
    /// for the tool that advances the session.
    pub prefer: Vec<(String, f32)>,
    /// End the span at its first sentence (the closing literal forced after
    /// it): where only the first sentence is kept, the tokens after it would
    /// be sampled for nothing while the user waits.
    pub one_sentence: bool,
}

impl SampleOpts {
    pub fn greedy(max_tokens: u32) -> Self {
        Self {
            max_tokens,
            ..Default::default()
        }
    }
}

/// Prompt accounting for one reply: how much of the prompt was new.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct PromptStats {
    /// Tokens in the whole prompt.
    pub total: usize,
    /// Tokens that had to be evaluated (not reused from the cache).
    pub evaluated: usize,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct ModelInfo {
    pub name: String,
    pub threads: u32,
    pub context: u32,
}

#[derive(Debug, thiserror::Error)]
pub enum LlmError {
    #[error("prompt of {tokens} tokens does not fit the context of {context} tokens")]
    ContextFull { tokens: usize, context: usize },
    #[error("the model produced no text within {max_tokens} tokens for a span that needs one")]
    Exhausted { max_tokens: u32 },
    #[error("invalid grammar: {0}")]
    Grammar(String),
    #[error("language model backend: {0}")]
    Backend(String),
}

/// A language model that builds a reply step by step on one assistant turn.
pub trait LanguageModel {
    fn info(&self) -> ModelInfo;
    /// Render `messages` with the model's chat template, open an assistant turn,
    /// and evaluate what is not already cached.
    fn start(&mut self, messages: &[Message]) -> Result<PromptStats, LlmError>;
    /// Like `start`, but evaluate the prompt now (an adapter may otherwise
    /// defer evaluation to the next sampled span): warms the cache while the
    /// user has not spoken yet.
    fn prefill(&mut self, messages: &[Message]) -> Result<PromptStats, LlmError> {
        self.start(messages)
    }
    /// Append forced text to the open reply.
    fn push(&mut self, text: &str) -> Result<(), LlmError>;
    /// Sample under `grammar` until it is complete, streaming pieces to `sink`.
    /// Returns the sampled text (the grammar's closing literal included).
    /// If `max_tokens` runs out first, or `opts.one_sentence` and a sentence
    /// ended, the closing literal is forced so that the span still parses.
    fn sample(
        &mut self,
        grammar: &Grammar,
        opts: &SampleOpts,
        sink: &mut dyn FnMut(&str),
    ) -> Result<String, LlmError>;
}

impl fmt::Debug for dyn LanguageModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "LanguageModel({})", self.info().name)
    }
}
