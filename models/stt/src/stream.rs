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
                Edge::End => self.finish_utterance(emit)?,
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

    fn finish_utterance(&mut self, emit: &mut dyn FnMut(Event)) -> Result<(), String> {
        emit(Event::Thinking {
            id: self.id,
            t: self.seconds(),
        });
        let t0 = Instant::now();
        let (text, segs) = self.whisper.transcribe(&self.utterance, self.lang, false)?;
        // What the user waits for: the silence the endpointer needs to be
        // sure the turn is over, then the transcription; in real time, from
        // the moment the last voiced sample was spoken to now (so any lag
        // behind the audio counts too).
        let final_s = t0.elapsed().as_secs_f64();
        self.final_s = Some(final_s);
        self.end_to_final = Some(match self.paced_from {
            Some(began) => {
                let last_voice = (self.seconds() - self.ep.end_silence_s).max(0.0);
                began.elapsed().as_secs_f64() - last_voice
            }
            None => self.ep.end_silence_s + final_s,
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
            self.finish_utterance(emit)?;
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
