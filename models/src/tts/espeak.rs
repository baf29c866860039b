//! espeak-ng as a voice: robotic but always there (setup.sh installs it), so
//! the tutor still speaks when Piper cannot.

use super::wav::parse_wav;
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
