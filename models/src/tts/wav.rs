//! A WAV file as the tutor's loudspeaker. The file is rewritten (atomically)
//! at the end of each utterance, so everything said so far is on disk.

use std::path::PathBuf;
use tutor_engine::voice::{AudioSink, VoiceError};

pub struct WavSink {
    pub path: PathBuf,
    audio: Vec<f32>,
    rate: u32,
}

impl WavSink {
    pub fn new(path: PathBuf) -> Self {
        Self {
            path,
            audio: Vec::new(),
            rate: 22_050,
        }
    }
}

impl AudioSink for WavSink {
    fn name(&self) -> String {
        format!("WAV {}", self.path.display())
    }

    fn play(&mut self, audio: &[f32], rate: u32) -> Result<(), VoiceError> {
        self.rate = rate;
        self.audio.extend_from_slice(audio);
        Ok(())
    }

    fn end_utterance(&mut self) -> Result<(), VoiceError> {
        let tmp = self.path.with_extension("wav.tmp");
        super::piper::write_wav(&tmp, &self.audio, self.rate)
            .and_then(|_| {
                std::fs::rename(&tmp, &self.path).map_err(|e| {
                    tutor_engine::perception::PerceptionError::bad(self.path.display(), e)
                })
            })
            .map_err(|e| VoiceError::Sink {
                sink: self.name(),
                message: e.to_string(),
            })
    }
}
