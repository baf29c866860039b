//! [`Shared`]: one loaded model lent to several owners in turn (the study's
//! sessions each take a `Box<dyn LanguageModel>`, the RAG index and the
//! questions each an embedder), without loading it again. Single-threaded:
//! each call borrows it for its own length.

use crate::llm::{Grammar, LanguageModel, LlmError, Message, ModelInfo, PromptStats, SampleOpts};
use crate::memory::embed::{EmbedError, Embedder};
use std::cell::RefCell;
use std::rc::Rc;

pub struct Shared<T: ?Sized>(pub Rc<RefCell<Box<T>>>);

impl<T: ?Sized> Shared<T> {
    pub fn new(inner: Box<T>) -> Self {
        Shared(Rc::new(RefCell::new(inner)))
    }
}

impl<T: ?Sized> Clone for Shared<T> {
    fn clone(&self) -> Self {
        Shared(self.0.clone())
    }
}

impl<T: LanguageModel + ?Sized> LanguageModel for Shared<T> {
    fn info(&self) -> ModelInfo {
        self.0.borrow().info()
    }
    fn start(&mut self, messages: &[Message]) -> Result<PromptStats, LlmError> {
        self.0.borrow_mut().start(messages)
    }
    fn prefill(&mut self, messages: &[Message]) -> Result<PromptStats, LlmError> {
        self.0.borrow_mut().prefill(messages)
    }
    fn push(&mut self, text: &str) -> Result<(), LlmError> {
        self.0.borrow_mut().push(text)
    }
    fn sample(
        &mut self,
        grammar: &Grammar,
        opts: &SampleOpts,
        sink: &mut dyn FnMut(&str),
    ) -> Result<String, LlmError> {
        self.0.borrow_mut().sample(grammar, opts, sink)
    }
}

impl<T: Embedder + ?Sized> Embedder for Shared<T> {
    fn name(&self) -> String {
        self.0.borrow().name()
    }
    fn dim(&self) -> usize {
        self.0.borrow().dim()
    }
    fn embed(&mut self, texts: &[String]) -> Result<Vec<Vec<f32>>, EmbedError> {
        self.0.borrow_mut().embed(texts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::FakeEmbedder;

    #[test]
    fn every_owner_uses_the_one_model() {
        let one: Shared<dyn Embedder> = Shared::new(Box::new(FakeEmbedder { dim: 8 }));
        let mut a = one.clone();
        let mut b = one.clone();
        let t = ["tree pose".to_string()];
        assert_eq!(a.embed(&t).unwrap(), b.embed(&t).unwrap());
        assert_eq!(Rc::strong_count(&one.0), 3);
    }
}
