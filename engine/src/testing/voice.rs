//! A FAKE voice and a FAKE loudspeaker, for the speaker's tests and the
//! voice contracts.

use crate::voice::{AudioSink, Synthesizer, VoiceError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// FAKE voice: one sample (0.5) per byte of the sentence at 1 kHz, after an
/// optional delay (to overlap synthesis with playing); sentences containing
/// `fail_on` fail.
#[derive(Debug, Clone)]
pub struct FakeVoice {
    pub delay: Duration,
    pub fail_on: Option<String>,
}

impl Default for FakeVoice {
    fn default() -> Self {
        Self::new()
    }
}

impl FakeVoice {
    pub const RATE: u32 = 1000;

    pub fn new() -> Self {
        Self {
            delay: Duration::ZERO,
            fail_on: None,
        }
    }

    /// Each sentence takes `delay` to synthesise.
    pub fn slow(mut self, delay: Duration) -> Self {
        self.delay = delay;
        self
    }

    /// Sentences that contain `word` fail.
    pub fn failing_on(mut self, word: &str) -> Self {
        self.fail_on = Some(word.into());
        self
    }
}

impl Synthesizer for FakeVoice {
    fn name(&self) -> String {
        "fake-voice (FAKE)".into()
    }
    fn sample_rate(&self) -> u32 {
        Self::RATE
    }
    fn synthesize(&mut self, sentence: &str) -> Result<Vec<f32>, VoiceError> {
        std::thread::sleep(self.delay);
        if self
            .fail_on
            .as_deref()
            .is_some_and(|w| sentence.contains(w))
        {
            return Err(VoiceError::Synth {
                voice: self.name(),
                message: "cannot".into(),
            });
        }
        Ok(vec![0.5; sentence.len()])
    }
}

/// What a [`FakeSink`] was given.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Heard {
    /// Each `play`'s audio, in order.
    pub clips: Vec<Vec<f32>>,
    /// The rate of the last `play`.
    pub rate: Option<u32>,
    /// How many utterances were ended.
    pub utterances: usize,
}

impl Heard {
    /// All the audio, in order.
    pub fn audio(&self) -> Vec<f32> {
        self.clips.concat()
    }

    /// The length of each clip.
    pub fn lengths(&self) -> Vec<usize> {
        self.clips.iter().map(Vec::len).collect()
    }
}

/// FAKE loudspeaker: keeps everything it is given. Clones share what was
/// heard, so a test keeps one and boxes the other.
#[derive(Debug, Clone, Default)]
pub struct FakeSink {
    heard: Arc<Mutex<Heard>>,
    /// How long each `play` takes (a sound card returns when it was heard).
    pub delay: Duration,
    /// Take as long as the audio lasts, as a sound card does, and stop
    /// short when interrupted (then only what was "played" is kept).
    pub realtime: bool,
    cut: Arc<std::sync::atomic::AtomicBool>,
}

impl FakeSink {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn slow(mut self, delay: Duration) -> Self {
        self.delay = delay;
        self
    }

    pub fn realtime(mut self) -> Self {
        self.realtime = true;
        self
    }

    pub fn heard(&self) -> Heard {
        self.heard.lock().expect("fake sink lock").clone()
    }
}

impl AudioSink for FakeSink {
    fn name(&self) -> String {
        "fake-sink (FAKE)".into()
    }
    fn play(&mut self, audio: &[f32], rate: u32) -> Result<(), VoiceError> {
        std::thread::sleep(self.delay);
        let mut played = audio.len();
        if self.realtime {
            use std::sync::atomic::Ordering;
            self.cut.store(false, Ordering::SeqCst);
            let t0 = std::time::Instant::now();
            let lasts = Duration::from_secs_f64(audio.len() as f64 / rate as f64);
            while t0.elapsed() < lasts {
                if self.cut.load(Ordering::SeqCst) {
                    played = ((t0.elapsed().as_secs_f64() * rate as f64) as usize).min(played);
                    break;
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        let mut h = self.heard.lock().expect("fake sink lock");
        h.clips.push(audio[..played].to_vec());
        h.rate = Some(rate);
        Ok(())
    }
    fn end_utterance(&mut self) -> Result<(), VoiceError> {
        self.heard.lock().expect("fake sink lock").utterances += 1;
        Ok(())
    }
    fn interrupter(&self) -> Option<crate::voice::Interrupter> {
        let cut = self.cut.clone();
        Some(Arc::new(move || {
            cut.store(true, std::sync::atomic::Ordering::SeqCst)
        }))
    }
}
