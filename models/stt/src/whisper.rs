//! whisper.cpp through whisper-rs: one context, one reusable decoding state.

use crate::protocol::Segment;
use std::path::Path;
use whisper_rs::{
    FullParams, SamplingStrategy, WhisperContext, WhisperContextParameters, WhisperState,
};

/// The least encoder window of a final pass (see [`Whisper::transcribe`])
/// for an English-only model. Measured on 2026-12-25 (tiny.en, 2 threads,
/// espeak-ng speech): 10 s → median 656 ms a pass, 6 s → 389 ms, the same
/// WER on the 49 test sentences (7.1 %) and on 120 dialogue lines (19.8 /
/// 19.6 %); 5 s lost words (8.4 %) and 4 s made whisper repeat itself
/// (14.2 %).
///
/// Still 10 s by default: with 6 s two CI runs of 2026-12-25 failed, one as
/// whisper looped on Piper's voice (now caught by [`repeats_itself`]), one
/// as the tutor's echo residue was transcribed in the self-voice test; 6 s
/// is `--window-floor-s 6` until that is understood.
pub const WINDOW_FLOOR_S: f64 = 10.0;

/// The same for a multilingual model: base lost words on 6 s (WER 6.5 →
/// 9.1 % on the test sentences), so it keeps the 10 s of before.
pub const WINDOW_FLOOR_MULTILINGUAL_S: f64 = 10.0;

pub struct Whisper {
    state: WhisperState,
    // The state borrows the model weights through the context's Arc; keep
    // the context alive for as long as the state.
    _ctx: WhisperContext,
    pub multilingual: bool,
    pub threads: i32,
    /// Always encode whisper's full 30 s window (slower; for comparison).
    pub full_window: bool,
    /// The least encoder window of a final pass, in seconds (by default
    /// [`WINDOW_FLOOR_S`] or [`WINDOW_FLOOR_MULTILINGUAL_S`]).
    pub window_floor_s: f64,
}

impl Whisper {
    pub fn load(model: &Path, threads: i32) -> Result<Self, String> {
        // Route whisper.cpp's and ggml's chatter away from stdout, which is
        // the protocol channel.
        whisper_rs::install_logging_hooks();
        // Flash attention was measured slower here on 2 CPU threads: off.
        let ctx = WhisperContext::new_with_params(model, WhisperContextParameters::default())
            .map_err(|e| format!("{}: cannot load the whisper model: {e}", model.display()))?;
        let state = ctx
            .create_state()
            .map_err(|e| format!("whisper state: {e}"))?;
        let multilingual = ctx.is_multilingual();
        Ok(Whisper {
            multilingual,
            state,
            _ctx: ctx,
            threads,
            full_window: false,
            window_floor_s: if multilingual {
                WINDOW_FLOOR_MULTILINGUAL_S
            } else {
                WINDOW_FLOOR_S
            },
        })
    }

    /// Transcribe 16 kHz mono audio. `quick` shrinks the encoder window to
    /// the audio's length: less accurate, several times faster, used for the
    /// partial results shown while the user is still speaking. A final pass
    /// on a window smaller than 10 s that comes back repeating itself (more
    /// words than the audio can hold: "Nice to meet you too." fifteen times
    /// for Piper's 1.5 s, in a CI run of 2026-12-25) is done again on 10 s.
    pub fn transcribe(
        &mut self,
        pcm: &[f32],
        lang: Option<&str>,
        quick: bool,
    ) -> Result<(String, Vec<Segment>), String> {
        let got = self.pass(pcm, lang, quick)?;
        let floor = self.window_floor_s;
        if quick || self.full_window || floor >= WINDOW_FLOOR_MULTILINGUAL_S {
            return Ok(got);
        }
        let seconds = pcm.len() as f64 / 16_000.0;
        if !repeats_itself(&got.0, seconds) {
            return Ok(got);
        }
        self.window_floor_s = WINDOW_FLOOR_MULTILINGUAL_S;
        let again = self.pass(pcm, lang, quick);
        self.window_floor_s = floor;
        again
    }

    fn pass(
        &mut self,
        pcm: &[f32],
        lang: Option<&str>,
        quick: bool,
    ) -> Result<(String, Vec<Segment>), String> {
        let lang = match lang {
            Some(l) if !self.multilingual && l != "en" => {
                return Err(format!("this whisper model is English-only; asked for language {l:?} (use the multilingual base model)"))
            }
            Some(l) => l,
            None if self.multilingual => "auto",
            None => "en",
        };
        let mut p = FullParams::new(SamplingStrategy::Greedy { best_of: 1 });
        p.set_language(Some(lang));
        p.set_n_threads(self.threads);
        p.set_print_progress(false);
        p.set_print_realtime(false);
        p.set_print_special(false);
        p.set_print_timestamps(false);
        p.set_suppress_blank(true);
        p.set_suppress_nst(true);
        p.set_no_context(true);
        // whisper pads every clip to a 30 s window, and encoding the padding
        // is most of the time for a short turn. The window is cut to the
        // audio (50 encoder frames a second, plus a margin) but not below
        // `window_floor_s` ([`WINDOW_FLOOR_S`]): 10 s windows gave a lower
        // WER than 30 s ones (6.5% against 9.1%) at a quarter of the time,
        // and windows cut to the audio itself made whisper repeat itself.
        // Partials take the bare cut: they are replaced a moment later.
        if quick || !self.full_window {
            let audio = ((pcm.len() as f64 / 16_000.0) * 50.0).ceil() as i32 + 64;
            let floor = if quick {
                0
            } else {
                (self.window_floor_s * 50.0).round() as i32
            };
            p.set_audio_ctx(audio.max(floor).min(1500));
            if quick {
                p.set_single_segment(true);
            }
        }
        // whisper.cpp needs at least one second of audio; pad short clips.
        let mut padded;
        let pcm = if pcm.len() < 16_000 + 1_600 {
            padded = pcm.to_vec();
            padded.resize(16_000 + 1_600, 0.0);
            &padded[..]
        } else {
            pcm
        };
        self.state
            .full(p, pcm)
            .map_err(|e| format!("whisper: {e}"))?;
        let mut segments = vec![];
        let mut text = String::new();
        for seg in self.state.as_iter() {
            let t = seg.to_str_lossy().map_err(|e| format!("whisper: {e}"))?;
            let t = t.trim();
            if t.is_empty() {
                continue;
            }
            if !text.is_empty() {
                text.push(' ');
            }
            text.push_str(t);
            segments.push(Segment {
                start_s: seg.start_timestamp() as f64 / 100.0,
                end_s: seg.end_timestamp() as f64 / 100.0,
                text: t.to_string(),
            });
        }
        Ok((text, segments))
    }
}

/// More words than `seconds` of speech can hold (people say at most ~4 a
/// second), or one sentence said three times over: whisper looping.
pub fn repeats_itself(text: &str, seconds: f64) -> bool {
    let words = text.split_whitespace().count() as f64;
    if words > 4.5 * seconds + 4.0 {
        return true;
    }
    let said: Vec<String> = text
        .split(['.', '!', '?'])
        .map(|s| s.trim().to_lowercase())
        .filter(|s| s.split_whitespace().count() >= 2)
        .collect();
    said.iter()
        .any(|s| said.iter().filter(|o| *o == s).count() >= 3)
}

#[cfg(test)]
mod tests {
    use super::repeats_itself;

    #[test]
    fn a_loop_is_told_from_speech() {
        assert!(repeats_itself(
            "Nice to meet you too. Nice to meet you too! Nice to meet you too soul nice to meet you too. Nice to meet you too!",
            1.6
        ));
        assert!(repeats_itself(
            "Okay. Go on. Okay. Go on. Okay. Go on.",
            9.0
        ));
        assert!(!repeats_itself(
            "Nice to meet you too. I'm excited to try yoga with a robot.",
            3.5
        ));
        assert!(!repeats_itself(
            "Yes. Yes. I play football twice a week.",
            3.0
        ));
    }
}
