//! [`FakeLlm`]: a deterministic FAKE language model for unit tests and for
//! `--fake-llm` runs. It is never used in place of a real model silently.

use crate::llm::{Grammar, LanguageModel, LlmError, Message, ModelInfo, PromptStats, SampleOpts};
use crate::voice::sentences::sentence_end;
use serde_json::Value;
use std::collections::VecDeque;

/// Answers each reply from a queue of scripted JSON objects. A sampled span is
/// the scripted object's value for the key the engine just forced
/// (`..."name":"` → `reply["name"]`).
#[derive(Debug, Default)]
pub struct FakeLlm {
    replies: VecDeque<Value>,
    current: Option<Value>,
    forced: String,
    calls: usize,
    /// Every prompt the fake was given, for assertions on prompt layout.
    pub prompts: Vec<Vec<Message>>,
    last_prompt_len: usize,
}

/// The fake's own failure: its script ran out. Converted at the trait's
/// boundary into [`LlmError::Backend`], so the real error type has no
/// variant only a fake uses.
#[derive(Debug, thiserror::Error)]
#[error("scripted model has no reply left for call {0}")]
pub struct ScriptExhausted(pub usize);

impl From<ScriptExhausted> for LlmError {
    fn from(e: ScriptExhausted) -> Self {
        LlmError::Backend(e.to_string())
    }
}

impl FakeLlm {
    pub fn new(replies: impl IntoIterator<Item = Value>) -> Self {
        Self {
            replies: replies.into_iter().collect(),
            ..Default::default()
        }
    }

    pub fn remaining(&self) -> usize {
        self.replies.len()
    }

    fn current_key(&self) -> Option<String> {
        // The engine forces `"key":"` or `"key":` right before each sampled span.
        let s = self
            .forced
            .trim_end_matches('[')
            .trim_end_matches('"')
            .trim_end_matches(':');
        let s = s.strip_suffix('"')?;
        let start = s.rfind('"')?;
        Some(s[start + 1..].to_string())
    }
}

impl LanguageModel for FakeLlm {
    fn info(&self) -> ModelInfo {
        ModelInfo {
            name: "scripted-fake".into(),
            threads: 0,
            context: 0,
        }
    }

    fn start(&mut self, messages: &[Message]) -> Result<PromptStats, LlmError> {
        // A reply is taken at its first sampled span, so a start with no
        // sampling (warming the cache) consumes nothing.
        self.current = None;
        self.forced.clear();
        self.prompts.push(messages.to_vec());
        let total: usize = messages.iter().map(|m| m.content.len() / 4 + 4).sum();
        let evaluated = total.saturating_sub(self.last_prompt_len.min(total));
        self.last_prompt_len = total;
        Ok(PromptStats { total, evaluated })
    }

    fn push(&mut self, text: &str) -> Result<(), LlmError> {
        self.forced.push_str(text);
        Ok(())
    }

    fn sample(
        &mut self,
        grammar: &Grammar,
        opts: &SampleOpts,
        sink: &mut dyn FnMut(&str),
    ) -> Result<String, LlmError> {
        // As the real adapter: a span asked for one sentence ends there.
        let first = |s: &str| match (opts.one_sentence, sentence_end(s)) {
            (true, Some(i)) => s[..i].to_string(),
            _ => s.to_string(),
        };
        if self.current.is_none() {
            self.calls += 1;
            let next = self
                .replies
                .pop_front()
                .ok_or(ScriptExhausted(self.calls))?;
            self.current = Some(next);
        }
        let reply = self.current.as_ref().expect("just set");
        // A bare string answers whatever span comes next (a free-text turn).
        if let Value::String(s) = reply {
            let s = first(s);
            let out = format!("{s}{}", grammar.end);
            sink(&s);
            self.forced.push_str(&out);
            return Ok(out);
        }
        let key = self.current_key().ok_or_else(|| {
            LlmError::Backend(format!(
                "scripted fake cannot tell which field follows {:?}",
                self.forced
            ))
        })?;
        // A list whose `[` was forced: the items and the closing `]`.
        if let (true, Some(Value::Array(_))) = (self.forced.ends_with('['), reply.get(&key)) {
            let text = reply[&key].to_string();
            let out = text[1..].to_string();
            sink(&out);
            self.forced.push_str(&out);
            return Ok(out);
        }
        let value = match reply.get(&key) {
            Some(Value::String(s)) => first(s),
            Some(Value::Null) | None => {
                return Err(LlmError::Backend(format!(
                    "scripted reply {} has no field {key:?}",
                    self.calls
                )))
            }
            Some(other) => other.to_string(),
        };
        let out = format!("{value}{}", grammar.end);
        sink(&value);
        self.forced.push_str(&out);
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn answers_the_field_that_was_forced() {
        let mut llm = FakeLlm::new([json!({"tool": "chat", "say": "Hello there."})]);
        llm.start(&[Message::new(crate::llm::Role::User, "hi")])
            .unwrap();
        llm.push("{\"tool\":\"").unwrap();
        let t = llm
            .sample(
                &Grammar::one_of(&["chat"], "\""),
                &SampleOpts::greedy(8),
                &mut |_| {},
            )
            .unwrap();
        assert_eq!(t, "chat\"");
        llm.push(",\"say\":\"").unwrap();
        let s = llm
            .sample(
                &Grammar::text(100, "\""),
                &SampleOpts::greedy(8),
                &mut |_| {},
            )
            .unwrap();
        assert_eq!(s, "Hello there.\"");
    }

    #[test]
    fn running_out_of_replies_is_an_error() {
        let mut llm = FakeLlm::new([]);
        llm.start(&[]).unwrap();
        llm.push("{\"tool\":\"").unwrap();
        let e = llm.sample(
            &Grammar::one_of(&["chat"], "\""),
            &SampleOpts::greedy(8),
            &mut |_| {},
        );
        let e = e.unwrap_err().to_string();
        assert!(e.contains(&ScriptExhausted(1).to_string()), "{e}");
    }
}
