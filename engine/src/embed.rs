//! The seam to a sentence embedder (the real one, MiniLM on candle, lives in
//! the models crate).

#[derive(Debug, thiserror::Error)]
pub enum EmbedError {
    #[error("embedding model: {0}")]
    Backend(String),
}

pub trait Embedder {
    fn name(&self) -> String;
    fn dim(&self) -> usize;
    /// Unit-length vectors, one per text.
    fn embed(&mut self, texts: &[String]) -> Result<Vec<Vec<f32>>, EmbedError>;
}

/// FAKE embedder for tests: hashed bags of lowercase words, normalised. Texts
/// that share words are close, which is enough to test fusion and storage; it
/// knows nothing of meaning.
pub struct FakeEmbedder {
    pub dim: usize,
}

impl Embedder for FakeEmbedder {
    fn name(&self) -> String {
        "fake-hashed-words".into()
    }

    fn dim(&self) -> usize {
        self.dim
    }

    fn embed(&mut self, texts: &[String]) -> Result<Vec<Vec<f32>>, EmbedError> {
        Ok(texts
            .iter()
            .map(|t| {
                let mut v = vec![0f32; self.dim];
                for w in t
                    .to_lowercase()
                    .split(|c: char| !c.is_alphanumeric())
                    .filter(|w| w.len() > 2)
                {
                    let h = w
                        .bytes()
                        .fold(2166136261u32, |h, b| (h ^ b as u32).wrapping_mul(16777619));
                    v[h as usize % self.dim] += 1.0;
                }
                normalise(&mut v);
                v
            })
            .collect())
    }
}

pub fn normalise(v: &mut [f32]) {
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    if n > 0.0 {
        v.iter_mut().for_each(|x| *x /= n);
    }
}

/// One loaded embedder for several owners in turn (see `llm::Shared`).
#[derive(Clone)]
pub struct Shared(pub std::rc::Rc<std::cell::RefCell<Box<dyn Embedder>>>);

impl Shared {
    pub fn new(e: Box<dyn Embedder>) -> Self {
        Shared(std::rc::Rc::new(std::cell::RefCell::new(e)))
    }
}

impl Embedder for Shared {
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
