//! The embedder for the RAG index: MiniLM, or the named fake for tests.

use crate::wiring::home::Home;
use anyhow::Result;
use clap::Args;
use tutor_engine::memory::embed::Embedder;
use tutor_engine::testing::FakeEmbedder;
use tutor_models::minilm::MiniLm;

#[derive(Args, Clone, Default)]
pub struct EmbedArgs {
    /// Use the FAKE hashed-words embedder instead of MiniLM. For tests only.
    #[arg(long)]
    pub fake_embedder: bool,
}

/// The embedder for the RAG index: MiniLM from the models folder.
pub fn load_embedder(home: &Home, args: &EmbedArgs) -> Result<Box<dyn Embedder>> {
    if args.fake_embedder {
        eprintln!("note: using the FAKE hashed-words embedder");
        return Ok(Box::new(FakeEmbedder { dim: 384 }));
    }
    Ok(Box::new(MiniLm::load(&home.models())?))
}
