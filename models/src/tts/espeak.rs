//! espeak-ng as a voice: robotic but always there (setup.sh installs it), so
//! the tutor still speaks when Piper cannot.

use std::process::Command;
use tutor_engine::voice::{Synthesizer, VoiceError};

pub struct Espeak {
    pub voice: String,
    pub rate: u32,
}

impl Espeak {
    pub fn new(voice: &str) -> Self {
        Self {
            voice: voice.into(),
            rate: 22_050,
        }
    }
}

fn err(message: String) -> VoiceError {
    VoiceError::Synth {
        voice: "espeak-ng".into(),
        message,
    }
}

/// Samples of a 16-bit mono WAV (espeak writes the data size as unknown, so
/// everything after the `data` tag is taken).
pub fn parse_wav(b: &[u8]) -> Result<(Vec<f32>, u32), String> {
    if b.len() < 44 || &b[..4] != b"RIFF" || &b[8..12] != b"WAVE" {
        return Err("not a WAV file".into());
    }
    let rate = u32::from_le_bytes([b[24], b[25], b[26], b[27]]);
    let bits = u16::from_le_bytes([b[34], b[35]]);
    let channels = u16::from_le_bytes([b[22], b[23]]);
    if bits != 16 || channels != 1 {
        return Err(format!(
            "{channels} channels of {bits} bits; want 16-bit mono"
        ));
    }
    let mut i = 12;
    while i + 8 <= b.len() {
        let id = &b[i..i + 4];
        let len = u32::from_le_bytes([b[i + 4], b[i + 5], b[i + 6], b[i + 7]]) as usize;
        if id == b"data" {
            let data = &b[i + 8..];
            let data = &data[..data.len().min(len) & !1];
            let s = data
                .chunks_exact(2)
                .map(|c| i16::from_le_bytes([c[0], c[1]]) as f32 / 32768.0)
                .collect();
            return Ok((s, rate));
        }
        i += 8 + len;
    }
    Err("no data chunk".into())
}

impl Synthesizer for Espeak {
    fn name(&self) -> String {
        format!("espeak-ng {}", self.voice)
    }

    fn sample_rate(&self) -> u32 {
        self.rate
    }

    fn synthesize(&mut self, sentence: &str) -> Result<Vec<f32>, VoiceError> {
        let o = Command::new("espeak-ng")
            .args(["--stdout", "-v", &self.voice])
            .arg(sentence)
            .output()
            .map_err(|e| err(format!("{e} (./setup.sh installs espeak-ng)")))?;
        if !o.status.success() {
            return Err(err(String::from_utf8_lossy(&o.stderr).into_owned()));
        }
        let (audio, rate) = parse_wav(&o.stdout).map_err(err)?;
        self.rate = rate;
        Ok(audio)
    }
}
