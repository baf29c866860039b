//! Text to speech on local models. Piper here; the speaking side of the
//! robot (sentence streaming, the sound card, the fallback) is issue 6's.

pub mod piper;
