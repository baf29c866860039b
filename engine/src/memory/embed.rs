//! The seam to a sentence embedder. The real one, MiniLM on candle, lives in
//! the models crate; the FAKE one is [`crate::testing::FakeEmbedder`]; what
//! every embedder promises is [`crate::testing::contract::embedder`].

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

pub fn normalise(v: &mut [f32]) {
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    if n > 0.0 {
        v.iter_mut().for_each(|x| *x /= n);
    }
}
