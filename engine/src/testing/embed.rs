//! [`FakeEmbedder`]: a FAKE sentence embedder.

use crate::memory::embed::{normalise, EmbedError, Embedder};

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
