//! WAV in one place: the 16-bit mono files the voices read and write, and a
//! WAV file as the tutor's loudspeaker. The sink's file is rewritten
//! (atomically) at the end of each utterance, so everything said so far is
//! on disk.

use std::path::{Path, PathBuf};
use tutor_engine::voice::{AudioSink, VoiceError};

/// A 16-bit PCM mono WAV file of `audio` (about −1..1, clamped) at `rate`.
pub fn wav_bytes(audio: &[f32], rate: u32) -> Vec<u8> {
    let data_len = (audio.len() * 2) as u32;
    let mut b = Vec::with_capacity(44 + data_len as usize);
    b.extend_from_slice(b"RIFF");
    b.extend_from_slice(&(36 + data_len).to_le_bytes());
    b.extend_from_slice(b"WAVEfmt ");
    b.extend_from_slice(&16u32.to_le_bytes());
    b.extend_from_slice(&1u16.to_le_bytes());
    b.extend_from_slice(&1u16.to_le_bytes());
    b.extend_from_slice(&rate.to_le_bytes());
    b.extend_from_slice(&(rate * 2).to_le_bytes());
    b.extend_from_slice(&2u16.to_le_bytes());
    b.extend_from_slice(&16u16.to_le_bytes());
    b.extend_from_slice(b"data");
    b.extend_from_slice(&data_len.to_le_bytes());
    for s in audio {
        b.extend_from_slice(&((s.clamp(-1.0, 1.0) * 32767.0) as i16).to_le_bytes());
    }
    b
}

/// Write a 16-bit PCM mono WAV file through a temporary file and a rename,
/// so a reader never sees half of it.
/// Through the engine's atomic write: a device node or FIFO named as the
/// output is refused, never replaced by a file.
pub fn write_wav(path: &Path, audio: &[f32], rate: u32) -> std::io::Result<()> {
    tutor_engine::util::write_atomic(path, &wav_bytes(audio, rate)).map_err(|e| e.cause)
}

/// Samples and rate of a 16-bit mono WAV (espeak writes the data size as
/// unknown, so everything after the `data` tag is taken).
pub fn parse_wav(b: &[u8]) -> Result<(Vec<f32>, u32), String> {
    let h = tutor_stt_protocol::wav::parse_header(b, b.len() as u64).map_err(|e| e.0)?;
    if h.bits != 16 || h.channels != 1 || h.float {
        return Err(format!(
            "{} channels of {} bits; want 16-bit mono",
            h.channels, h.bits
        ));
    }
    let data = &b[h.data_offset..h.data_offset + h.data_len];
    let s = data
        .chunks_exact(2)
        .map(|c| i16::from_le_bytes([c[0], c[1]]) as f32 / 32768.0)
        .collect();
    Ok((s, h.rate))
}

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
        write_wav(&self.path, &self.audio, self.rate).map_err(|e| VoiceError::Sink {
            sink: self.name(),
            // The sink's name already says which file.
            message: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_is_written_reads_back() {
        let audio: Vec<f32> = (0..100).map(|i| (i as f32 / 50.0) - 1.0).collect();
        let (back, rate) = parse_wav(&wav_bytes(&audio, 16_000)).unwrap();
        assert_eq!(rate, 16_000);
        assert_eq!(back.len(), audio.len());
        assert!(back.iter().zip(&audio).all(|(a, b)| (a - b).abs() < 1e-3));
    }
}
