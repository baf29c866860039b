//! The tutor's voice: a [`Synthesizer`] (Piper, espeak-ng) turns one sentence
//! into audio, an [`AudioSink`] (sound card, WAV file) plays it, and the
//! [`Speaker`] runs both on their own threads so sentence N is played while
//! N+1 is synthesised, and while the LLM is still writing N+2.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

pub mod sentences;

#[derive(Debug, thiserror::Error)]
pub enum VoiceError {
    #[error("{voice}: {message}")]
    Synth { voice: String, message: String },
    #[error("{sink}: {message}")]
    Sink { sink: String, message: String },
}

pub trait Synthesizer: Send {
    fn name(&self) -> String;
    fn sample_rate(&self) -> u32;
    /// Mono audio, about -1..1, for one sentence.
    fn synthesize(&mut self, sentence: &str) -> Result<Vec<f32>, VoiceError>;
}

pub trait AudioSink: Send {
    fn name(&self) -> String;
    /// Play (or store) audio; a sound card returns when it has been heard.
    fn play(&mut self, audio: &[f32], rate: u32) -> Result<(), VoiceError>;
    /// The utterance is over (a WAV file is written out here).
    fn end_utterance(&mut self) -> Result<(), VoiceError> {
        Ok(())
    }
    /// Something another thread can call to cut the clip being played short
    /// (`play` then returns at once): how the user's voice stops the
    /// tutor's mid-sentence. A sink without one finishes its clip.
    fn interrupter(&self) -> Option<Interrupter> {
        None
    }
}

pub type Interrupter = Arc<dyn Fn() + Send + Sync>;

/// Who must know what the loudspeaker plays, as it plays: the ear, which
/// takes the tutor's own voice out of what the microphone hears.
pub trait PlaybackTap: Send + Sync {
    /// `audio` goes to the loudspeaker now.
    fn played(&self, audio: &[f32], rate: u32);
    /// What was sent and not yet heard will not be (the voice was cut).
    fn silenced(&self);
}

/// Piper first; when it fails on a sentence, the second voice says it.
pub struct Fallback {
    pub primary: Box<dyn Synthesizer>,
    pub secondary: Box<dyn Synthesizer>,
}

impl Synthesizer for Fallback {
    fn name(&self) -> String {
        format!(
            "{} (fallback {})",
            self.primary.name(),
            self.secondary.name()
        )
    }
    fn sample_rate(&self) -> u32 {
        self.primary.sample_rate()
    }
    fn synthesize(&mut self, sentence: &str) -> Result<Vec<f32>, VoiceError> {
        match self.primary.synthesize(sentence) {
            Ok(a) if !a.is_empty() => Ok(a),
            first => {
                tracing::warn!(error = ?first.err(), "primary voice failed; using the fallback");
                let a = self.secondary.synthesize(sentence)?;
                Ok(resample(
                    &a,
                    self.secondary.sample_rate(),
                    self.primary.sample_rate(),
                ))
            }
        }
    }
}

/// Linear resampling (voices are 16-24 kHz speech; good enough for that).
pub fn resample(a: &[f32], from: u32, to: u32) -> Vec<f32> {
    if from == to || a.is_empty() {
        return a.to_vec();
    }
    let n = (a.len() as u64 * to as u64 / from as u64) as usize;
    let step = from as f64 / to as f64;
    (0..n)
        .map(|i| {
            let x = i as f64 * step;
            let j = x as usize;
            let f = (x - j as f64) as f32;
            let a0 = a[j.min(a.len() - 1)];
            let a1 = a[(j + 1).min(a.len() - 1)];
            a0 + (a1 - a0) * f
        })
        .collect()
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "speech", rename_all = "snake_case")]
pub enum SpeechEvent {
    /// The first audio of an utterance went to the sink.
    Started {
        utterance: u64,
        first_audio_ms: f64,
    },
    Finished {
        utterance: u64,
        sentences: usize,
        audio_s: f64,
        synth_s: f64,
        ms: f64,
    },
    Error {
        utterance: u64,
        error: String,
    },
    /// The voice was stopped (the user talked over it): what was left of
    /// the utterances begun so far is not spoken.
    Cut {
        utterance: u64,
    },
}

enum ToSynth {
    /// The utterance, when it began, and one sentence of it.
    Sentence(u64, Instant, String),
    End(u64),
}

enum ToPlay {
    Audio(u64, Instant, Vec<f32>, f64),
    End(u64),
}

/// Speaks utterances as streams of sentences.
pub struct Speaker {
    voice: String,
    sink: String,
    rate: u32,
    tx: Option<Sender<ToSynth>>,
    events: Receiver<SpeechEvent>,
    next: u64,
    open: Option<(u64, sentences::Splitter, Instant)>,
    busy: std::sync::Arc<std::sync::atomic::AtomicUsize>,
    threads: Vec<std::thread::JoinHandle<()>>,
    first_clause: bool,
    stop: VoiceStop,
}

/// Stops the voice from any thread: a user who talks over the tutor.
/// Utterances begun so far are cut (the clip playing, the sentences queued
/// or still being written); the next one is spoken.
#[derive(Clone)]
pub struct VoiceStop {
    /// The last utterance begun, and the last one cut.
    begun: Arc<AtomicU64>,
    cut: Arc<AtomicU64>,
    /// Utterances not yet finished (the speaker's count).
    busy: Arc<std::sync::atomic::AtomicUsize>,
    interrupt: Option<Interrupter>,
    tap: Arc<Mutex<Option<Arc<dyn PlaybackTap>>>>,
    events: Sender<SpeechEvent>,
}

impl VoiceStop {
    /// Cut the voice now; true when it was still speaking (a user who
    /// starts talking after it finished cuts nothing).
    pub fn stop(&self) -> bool {
        if self.busy.load(Ordering::SeqCst) == 0 {
            return false;
        }
        let begun = self.begun.load(Ordering::SeqCst);
        let before = self.cut.fetch_max(begun, Ordering::SeqCst);
        if before >= begun {
            return false;
        }
        if let Some(i) = &self.interrupt {
            i();
        }
        if let Some(t) = self.tap.lock().expect("tap lock").as_ref() {
            t.silenced();
        }
        let _ = self.events.send(SpeechEvent::Cut { utterance: begun });
        true
    }

    fn is_cut(&self, u: u64) -> bool {
        u <= self.cut.load(Ordering::SeqCst)
    }
}

impl Speaker {
    pub fn new(mut synth: Box<dyn Synthesizer>, mut sink: Box<dyn AudioSink>) -> Self {
        use std::sync::atomic::Ordering;
        let voice = synth.name();
        let sink_name = sink.name();
        let rate = synth.sample_rate();
        let (tx, rx) = mpsc::channel::<ToSynth>();
        let (ptx, prx) = mpsc::channel::<ToPlay>();
        let (etx, events) = mpsc::channel();
        let busy = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let stop = VoiceStop {
            begun: Arc::new(AtomicU64::new(0)),
            cut: Arc::new(AtomicU64::new(0)),
            busy: busy.clone(),
            interrupt: sink.interrupter(),
            tap: Arc::new(Mutex::new(None)),
            events: etx.clone(),
        };
        let (stop_synth, stop_play) = (stop.clone(), stop.clone());
        let etx2 = etx.clone();
        let synth_thread = std::thread::Builder::new()
            .name("tts-synth".into())
            .spawn(move || {
                for m in rx {
                    match m {
                        // A cut utterance is not synthesised either.
                        ToSynth::Sentence(u, _, _) if stop_synth.is_cut(u) => {}
                        ToSynth::Sentence(u, began, s) => {
                            let t0 = Instant::now();
                            match synth.synthesize(&s) {
                                Ok(a) => {
                                    let synth_s = t0.elapsed().as_secs_f64();
                                    let _ = ptx.send(ToPlay::Audio(u, began, a, synth_s));
                                }
                                Err(e) => {
                                    let _ = etx2.send(SpeechEvent::Error {
                                        utterance: u,
                                        error: e.to_string(),
                                    });
                                }
                            }
                        }
                        ToSynth::End(u) => {
                            let _ = ptx.send(ToPlay::End(u));
                        }
                    }
                }
            })
            .expect("spawn tts thread");
        let busy2 = busy.clone();
        let play_thread = std::thread::Builder::new()
            .name("tts-play".into())
            .spawn(move || {
                // Per utterance: when it began, sentences, audio and synth seconds.
                let mut cur: Option<(u64, Instant, usize, f64, f64)> = None;
                for m in prx {
                    match m {
                        ToPlay::Audio(u, ..) if stop_play.is_cut(u) => {}
                        ToPlay::Audio(u, t0, a, synth_s) => {
                            if cur.as_ref().map(|c| c.0) != Some(u) {
                                let _ = etx.send(SpeechEvent::Started {
                                    utterance: u,
                                    first_audio_ms: t0.elapsed().as_secs_f64() * 1000.0,
                                });
                                cur = Some((u, t0, 0, 0.0, 0.0));
                            }
                            let tap = stop_play.tap.lock().expect("tap lock").clone();
                            if let Some(t) = &tap {
                                t.played(&a, rate);
                            }
                            // Cut while the ear was told: not played, and
                            // the ear told so (its `silenced` may have come
                            // before this clip).
                            if stop_play.is_cut(u) {
                                if let Some(t) = &tap {
                                    t.silenced();
                                }
                                continue;
                            }
                            if let Err(e) = sink.play(&a, rate) {
                                let _ = etx.send(SpeechEvent::Error {
                                    utterance: u,
                                    error: e.to_string(),
                                });
                            }
                            let c = cur.as_mut().expect("set");
                            c.2 += 1;
                            c.3 += a.len() as f64 / rate as f64;
                            c.4 += synth_s;
                        }
                        ToPlay::End(u) => {
                            if let Err(e) = sink.end_utterance() {
                                let _ = etx.send(SpeechEvent::Error {
                                    utterance: u,
                                    error: e.to_string(),
                                });
                            }
                            let (sentences, audio_s, synth_s, ms) = match cur.take() {
                                Some(c) if c.0 == u => {
                                    (c.2, c.3, c.4, c.1.elapsed().as_secs_f64() * 1000.0)
                                }
                                _ => (0, 0.0, 0.0, 0.0),
                            };
                            let _ = etx.send(SpeechEvent::Finished {
                                utterance: u,
                                sentences,
                                audio_s,
                                synth_s,
                                ms,
                            });
                            busy2.fetch_sub(1, Ordering::SeqCst);
                        }
                    }
                }
            })
            .expect("spawn tts thread");
        Self {
            voice,
            sink: sink_name,
            rate,
            tx: Some(tx),
            events,
            next: 0,
            open: None,
            busy,
            threads: vec![synth_thread, play_thread],
            first_clause: true,
            stop,
        }
    }

    /// Tell `tap` what the loudspeaker plays from now on.
    pub fn tap(&self, tap: Arc<dyn PlaybackTap>) {
        *self.stop.tap.lock().expect("tap lock") = Some(tap);
    }

    /// A handle that stops the voice from another thread.
    pub fn stopper(&self) -> VoiceStop {
        self.stop.clone()
    }

    /// Speak the first clause of each utterance on its own (the default), so
    /// the first audio comes sooner; off: whole sentences only.
    pub fn first_clause(mut self, on: bool) -> Self {
        self.first_clause = on;
        self
    }

    pub fn describe(&self) -> String {
        format!("{} to {} ({} Hz)", self.voice, self.sink, self.rate)
    }

    fn send(&self, m: ToSynth) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(m);
        }
    }

    /// Start an utterance that arrives in pieces (an LLM reply as it streams).
    pub fn begin(&mut self) -> u64 {
        if self.open.is_some() {
            self.end();
        }
        self.next += 1;
        self.stop.begun.store(self.next, Ordering::SeqCst);
        self.busy.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        let split = sentences::Splitter::default().first_clause(self.first_clause);
        self.open = Some((self.next, split, Instant::now()));
        self.next
    }

    pub fn feed(&mut self, piece: &str) {
        if self.open.is_none() {
            self.begin();
        }
        let (u, s, began) = self.open.as_mut().expect("open");
        let (u, began) = (*u, *began);
        for sentence in s.push(piece) {
            self.send(ToSynth::Sentence(u, began, sentence));
        }
    }

    /// The utterance is complete: its last sentence goes out.
    pub fn end(&mut self) {
        if let Some((u, mut s, began)) = self.open.take() {
            for sentence in s.finish() {
                self.send(ToSynth::Sentence(u, began, sentence));
            }
            self.send(ToSynth::End(u));
        }
    }

    /// A whole text at once.
    pub fn say(&mut self, text: &str) -> u64 {
        let u = self.begin();
        self.feed(text);
        self.end();
        u
    }

    pub fn poll(&mut self) -> Vec<SpeechEvent> {
        self.events.try_iter().collect()
    }

    pub fn speaking(&self) -> bool {
        self.busy.load(std::sync::atomic::Ordering::SeqCst) > 0
    }

    /// Wait until everything queued has been spoken (or `timeout`).
    pub fn wait(&mut self, timeout: Duration) -> Vec<SpeechEvent> {
        self.end();
        let t0 = Instant::now();
        while self.speaking() && t0.elapsed() < timeout {
            std::thread::sleep(Duration::from_millis(5));
        }
        self.poll()
    }
}

impl Drop for Speaker {
    fn drop(&mut self) {
        self.end();
        self.tx = None;
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{FakeSink, FakeVoice};

    /// The fake voice, slow enough to overlap; a sentence with "crash" fails.
    fn beeps() -> Box<FakeVoice> {
        Box::new(
            FakeVoice::new()
                .slow(Duration::from_millis(20))
                .failing_on("crash"),
        )
    }

    fn slow_sink() -> FakeSink {
        FakeSink::new().slow(Duration::from_millis(30))
    }

    #[test]
    fn a_streamed_reply_starts_before_it_is_complete_and_is_spoken_whole() {
        let got = slow_sink();
        let mut sp = Speaker::new(beeps(), Box::new(got.clone()));
        sp.begin();
        sp.feed("Welcome back, Anna. ");
        // The first sentence is already on its way while the LLM writes on.
        std::thread::sleep(Duration::from_millis(80));
        assert!(!got.heard().clips.is_empty());
        sp.feed("Today we try the tree pose. Breathe");
        sp.feed(" in.");
        let ev = sp.wait(Duration::from_secs(5));
        assert_eq!(got.heard().lengths(), [19, 27, 11]);
        assert!(
            matches!(ev.last(), Some(SpeechEvent::Finished { sentences: 3, .. })),
            "{ev:?}"
        );
    }

    #[test]
    fn a_failed_sentence_is_reported_and_the_rest_still_spoken() {
        let got = slow_sink();
        let mut sp = Speaker::new(beeps(), Box::new(got.clone()));
        sp.say("One. This will crash. Three.");
        let ev = sp.wait(Duration::from_secs(5));
        assert_eq!(got.heard().lengths(), [4, 6]);
        assert!(ev.iter().any(|e| matches!(e, SpeechEvent::Error { .. })));
    }

    #[test]
    fn resampling_keeps_the_duration() {
        let a = vec![0.0f32; 22050];
        assert_eq!(resample(&a, 22050, 16000).len(), 16000);
    }
}
