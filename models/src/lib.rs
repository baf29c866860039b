//! Adapters for local models behind the engine's traits, and the model fetcher.

pub mod fetch;
pub mod llama;
pub mod minilm;
pub mod onnx;
pub mod robot;
pub mod tts;
pub mod vision;
