//! Silero VAD through ONNX Runtime: speech probability per 32 ms chunk, and
//! the end of an utterance as a run of silence after speech.

use ort::session::Session;
use ort::value::Tensor;
use std::path::Path;

pub const CHUNK: usize = 512;
const CONTEXT: usize = 64;

pub struct Vad {
    session: Session,
    state: Vec<f32>,
    context: Vec<f32>,
}

impl Vad {
    pub fn load(env: &ort::environment::Environment, path: &Path) -> Result<Self, String> {
        let session = Session::builder(env)
            .map_err(|e| e.to_string())?
            .with_intra_threads(1)
            .map_err(|e| e.to_string())?
            .commit_from_file(path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Vad {
            session,
            state: vec![0.0; 2 * 128],
            context: vec![0.0; CONTEXT],
        })
    }

    pub fn reset(&mut self) {
        self.state.iter_mut().for_each(|v| *v = 0.0);
        self.context.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Speech probability of one 512-sample chunk at 16 kHz. Silero v5+
    /// wants the last 64 samples of the previous chunk in front of it.
    pub fn prob(&mut self, chunk: &[f32]) -> Result<f32, String> {
        debug_assert_eq!(chunk.len(), CHUNK);
        let mut input = self.context.clone();
        input.extend_from_slice(chunk);
        self.context.copy_from_slice(&chunk[CHUNK - CONTEXT..]);
        let x =
            Tensor::from_array(([1usize, CONTEXT + CHUNK], input)).map_err(|e| e.to_string())?;
        let st = Tensor::from_array(([2usize, 1, 128], self.state.clone()))
            .map_err(|e| e.to_string())?;
        let sr = Tensor::from_array(((), vec![16_000i64])).map_err(|e| e.to_string())?;
        let out = self
            .session
            .run(ort::inputs!["input" => x, "state" => st, "sr" => sr])
            .map_err(|e| e.to_string())?;
        let (_, p) = out["output"]
            .try_extract_tensor::<f32>()
            .map_err(|e| e.to_string())?;
        let p = p[0];
        let (_, s) = out["stateN"]
            .try_extract_tensor::<f32>()
            .map_err(|e| e.to_string())?;
        self.state.copy_from_slice(s);
        Ok(p)
    }
}

/// Turns per-chunk probabilities into utterance boundaries, with hysteresis
/// so a breath inside a sentence does not end the turn.
pub struct Endpointer {
    pub threshold: f32,
    /// Silence that ends an utterance.
    pub end_silence_s: f64,
    /// Speech shorter than this is a click, not an utterance.
    pub min_speech_s: f64,
    speaking: bool,
    speech_s: f64,
    silence_s: f64,
}

#[derive(Debug, PartialEq)]
pub enum Edge {
    None,
    Start,
    End,
}

impl Endpointer {
    pub fn new() -> Self {
        Endpointer {
            threshold: 0.5,
            end_silence_s: 0.7,
            min_speech_s: 0.25,
            speaking: false,
            speech_s: 0.0,
            silence_s: 0.0,
        }
    }

    pub fn speaking(&self) -> bool {
        self.speaking
    }

    /// Silence since the last speech, while an utterance is open.
    pub fn silence_s(&self) -> f64 {
        self.silence_s
    }

    pub fn push(&mut self, prob: f32) -> Edge {
        let dt = CHUNK as f64 / 16_000.0;
        if prob >= self.threshold {
            self.silence_s = 0.0;
            self.speech_s += dt;
            if !self.speaking && self.speech_s >= self.min_speech_s {
                self.speaking = true;
                return Edge::Start;
            }
        } else if prob < self.threshold - 0.15 {
            if self.speaking {
                self.silence_s += dt;
                if self.silence_s >= self.end_silence_s {
                    self.speaking = false;
                    self.speech_s = 0.0;
                    self.silence_s = 0.0;
                    return Edge::End;
                }
            } else {
                self.speech_s = 0.0;
            }
        }
        Edge::None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpointer_needs_sustained_speech_and_silence() {
        let mut e = Endpointer::new();
        // A click: two speech chunks, then silence.
        assert_eq!(e.push(0.9), Edge::None);
        assert_eq!(e.push(0.1), Edge::None);
        // Real speech: 0.3 s.
        let mut edges = vec![];
        for _ in 0..10 {
            edges.push(e.push(0.9));
        }
        assert!(edges.contains(&Edge::Start));
        // A short pause does not end it; a long one does.
        for _ in 0..5 {
            assert_eq!(e.push(0.05), Edge::None);
        }
        assert_eq!(e.push(0.9), Edge::None);
        let ends = (0..30)
            .map(|_| e.push(0.05))
            .filter(|x| *x == Edge::End)
            .count();
        assert_eq!(ends, 1);
    }
}
