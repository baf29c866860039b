//! Adapters for local models behind the engine's traits, and the model fetcher.

pub mod convert;
pub mod fetch;
pub mod llama;
pub mod manifest;
pub mod minilm;
pub mod robot;
pub mod tts;
pub mod vision;
