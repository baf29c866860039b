//! Text to speech on local models, behind the engine's `voice` traits:
//! Piper (ONNX, phonemes from espeak-ng), espeak-ng itself as the fallback,
//! and the sinks: a WAV file (with the WAV reading and writing) or the sound card.

pub mod card;
pub mod espeak;
pub mod piper;
pub mod wav;
