//! Live-style endpointing: audio arrives in blocks, Silero VAD finds where
//! speech starts and ends, partial transcripts are sent while the user is
//! still speaking, and the final one as soon as the utterance is over.

use crate::protocol::{Event, Segment};
use crate::vad::{Edge, Endpointer, Vad, CHUNK};
use crate::whisper::Whisper;
use std::time::Instant;

/// Audio kept from before the VAD fired, so the first syllable is not cut.
const PRE_ROLL: usize = 16_000 * 4 / 10;
/// New speech between two partial transcripts.
const PARTIAL_EVERY: usize = 16_000 * 3 / 2;
/// Silence after which the final pass starts, while the endpointer still
/// waits: when no speech follows, its text is the final one (no second
/// decode after the hangover). The turn still ends only after the whole
/// hangover: ending it at 0.5 s when the text closed a sentence saved ~40
/// ms here and cut 1 of 15 paused sentences in two (`tutor bench turn`).
const EARLY_START_S: f64 = 0.1;

/// The final pass started early, and how long it took.
struct Tentative {
    text: String,
    segments: Vec<Segment>,
    pass_s: f64,
}

pub struct Utterances<'a> {
    pub whisper: &'a mut Whisper,
    pub vad: &'a mut Vad,
    pub lang: Option<&'a str>,
    pub id: u64,
    /// Stop at the end of the first utterance (a live turn) rather than at
    /// the end of the input (a file).
    pub first_only: bool,
    ep: Endpointer,
    pending: Vec<f32>,
    history: Vec<f32>,
    utterance: Vec<f32>,
    utterance_start: f64,
    since_partial: usize,
    pos: usize,
    text: Vec<String>,
    segments: Vec<Segment>,
    end_to_final: Option<f64>,
    final_s: Option<f64>,
    /// Start the final pass early (see [`EARLY_START_S`]); off, the final
    /// pass runs after the whole hangover (the earlier behaviour).
    pub early: bool,
    tentative: Option<Tentative>,
    /// When the audio began, for audio that arrives in real time: latency is
    /// then measured from when the last voiced sample was spoken.
    pub paced_from: Option<Instant>,
    pub heard_speech: bool,
    pub done: bool,
}

impl<'a> Utterances<'a> {
    pub fn new(
        whisper: &'a mut Whisper,
        vad: &'a mut Vad,
        lang: Option<&'a str>,
        id: u64,
        first_only: bool,
    ) -> Self {
        vad.reset();
        Utterances {
            whisper,
            vad,
            lang,
            id,
            first_only,
            ep: Endpointer::new(),
            pending: vec![],
            history: vec![],
            utterance: vec![],
            utterance_start: 0.0,
            since_partial: 0,
            pos: 0,
            text: vec![],
            segments: vec![],
            end_to_final: None,
            final_s: None,
            early: true,
            tentative: None,
            paced_from: None,
            heard_speech: false,
            done: false,
        }
    }

    pub fn seconds(&self) -> f64 {
        self.pos as f64 / 16_000.0
    }

    /// Feed a block of 16 kHz mono audio; events go to `emit`.
    pub fn push(&mut self, block: &[f32], emit: &mut dyn FnMut(Event)) -> Result<(), String> {
        self.pending.extend_from_slice(block);
        while self.pending.len() >= CHUNK && !self.done {
            let chunk: Vec<f32> = self.pending.drain(..CHUNK).collect();
            self.pos += CHUNK;
            let p = self.vad.prob(&chunk)?;
            let speaking_before = self.ep.speaking();
            let edge = self.ep.push(p);
            if p >= self.ep.threshold {
                // Speech again: the early final is not the end.
                self.tentative = None;
            }
            if speaking_before || edge == Edge::Start {
                if edge == Edge::Start {
                    let keep = self.history.len().min(PRE_ROLL);
                    self.utterance = self.history[self.history.len() - keep..].to_vec();
                    self.utterance_start = (self.pos - CHUNK - keep) as f64 / 16_000.0;
                    self.since_partial = 0;
                    self.heard_speech = true;
                    emit(Event::SpeechStart {
                        id: self.id,
                        t: self.utterance_start,
                    });
                }
                self.utterance.extend_from_slice(&chunk);
                self.since_partial += CHUNK;
            }
            self.history.extend_from_slice(&chunk);
            if self.history.len() > PRE_ROLL * 4 {
                self.history.drain(..self.history.len() - PRE_ROLL);
            }
            match edge {
                Edge::End => {
                    let silence = self.ep.end_silence_s;
                    self.finish_utterance(emit, silence)?
                }
                _ if self.early
                    && self.ep.speaking()
                    && self.tentative.is_none()
                    && self.ep.silence_s() >= EARLY_START_S =>
                {
                    let t0 = Instant::now();
                    let (text, segments) =
                        self.whisper.transcribe(&self.utterance, self.lang, false)?;
                    self.tentative = Some(Tentative {
                        text,
                        segments,
                        pass_s: t0.elapsed().as_secs_f64(),
                    });
                }
                _ if self.ep.speaking() && self.since_partial >= PARTIAL_EVERY => {
                    self.since_partial = 0;
                    let (text, _) = self.whisper.transcribe(&self.utterance, self.lang, true)?;
                    if !text.is_empty() {
                        emit(Event::Partial { id: self.id, text });
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// The utterance is over, `silence` seconds after its last speech.
    fn finish_utterance(
        &mut self,
        emit: &mut dyn FnMut(Event),
        silence: f64,
    ) -> Result<(), String> {
        emit(Event::Thinking {
            id: self.id,
            t: self.seconds(),
        });
        // The early pass heard the same speech (no voiced audio since): its
        // text is final. `final_s` is the decode the user still waited for
        // after the endpoint: only what of the pass outlasted the hangover.
        let (text, segs, final_s, waited) = match self.tentative.take() {
            Some(t) => {
                // Without real time: the pass began at EARLY_START_S.
                let done = EARLY_START_S + t.pass_s;
                let final_s = (done - silence).max(0.0);
                (t.text, t.segments, final_s, silence.max(done))
            }
            None => {
                let t0 = Instant::now();
                let (text, segs) = self.whisper.transcribe(&self.utterance, self.lang, false)?;
                let final_s = t0.elapsed().as_secs_f64();
                (text, segs, final_s, silence + final_s)
            }
        };
        // What the user waits for: the silence the endpointer needs to be
        // sure the turn is over, then the transcription; in real time, from
        // the moment the last voiced sample was spoken to now (so any lag
        // behind the audio counts too).
        self.final_s = Some(final_s);
        self.end_to_final = Some(match self.paced_from {
            Some(began) => {
                let last_voice = (self.seconds() - silence).max(0.0);
                began.elapsed().as_secs_f64() - last_voice
            }
            None => waited,
        });
        if !text.is_empty() {
            self.text.push(text);
        }
        let off = self.utterance_start;
        self.segments.extend(segs.into_iter().map(|s| Segment {
            start_s: s.start_s + off,
            end_s: s.end_s + off,
            text: s.text,
        }));
        self.utterance.clear();
        if self.first_only {
            self.done = true;
        }
        Ok(())
    }

    /// The input has ended: close an utterance still open and report.
    pub fn finish(mut self, started: Instant, emit: &mut dyn FnMut(Event)) -> Result<(), String> {
        if self.ep.speaking() && !self.done {
            let silence = self.ep.silence_s();
            self.finish_utterance(emit, silence)?;
        }
        let audio_s = self.seconds();
        emit(Event::Final {
            id: self.id,
            text: self.text.join(" "),
            segments: self.segments,
            audio_s,
            elapsed_s: started.elapsed().as_secs_f64(),
            end_to_final_s: self.end_to_final,
            final_s: self.final_s,
        });
        Ok(())
    }
}

/// True when any 32 ms chunk of the clip is speech: whisper invents text
/// ("Thank you.") for silence, so silence is never given to it.
pub fn has_speech(vad: &mut Vad, pcm: &[f32]) -> Result<bool, String> {
    vad.reset();
    let mut ep = Endpointer::new();
    for chunk in pcm.chunks_exact(CHUNK) {
        if ep.push(vad.prob(chunk)?) == Edge::Start {
            return Ok(true);
        }
    }
    Ok(false)
}
