//! `tutor say TEXT [--wav OUT]`: the tutor's voice, as a session uses it:
//! sentence by sentence, the first played while the next is synthesised.
//! To the sound card, or into a WAV file.

use crate::wiring::body::{sink, synthesizer, VoiceArgs};
use crate::wiring::home::Home;
use anyhow::{anyhow, Result};
use clap::Args;
use std::path::PathBuf;
use std::time::Duration;
use tutor_engine::voice::{Speaker, SpeechEvent};

#[derive(Args)]
pub struct SayArgs {
    /// What to say
    pub text: String,
    /// Write the speech to this WAV file (16-bit mono) instead of the sound card
    #[arg(long)]
    pub wav: Option<PathBuf>,
    #[command(flatten)]
    pub voice: VoiceArgs,
}

pub fn run(home: &Home, args: SayArgs) -> Result<()> {
    let target = match &args.wav {
        Some(p) => format!("wav:{}", p.display()),
        None => "card".into(),
    };
    let out = sink(&target, &args.voice).map_err(|e| {
        if args.wav.is_none() {
            anyhow!("{e:#}; write a file instead with --wav OUT.wav")
        } else {
            e
        }
    })?;
    let mut sp = Speaker::new(synthesizer(home, &args.voice)?, out);
    sp.say(&args.text);
    let mut failed = None;
    for e in sp.wait(Duration::from_secs(600)) {
        match e {
            SpeechEvent::Started { first_audio_ms, .. } => {
                eprintln!("first audio after {first_audio_ms:.0} ms")
            }
            SpeechEvent::Finished {
                sentences,
                audio_s,
                synth_s,
                ms,
                ..
            } => eprintln!(
                "{}: {sentences} sentences, {audio_s:.1} s of speech, synthesised in {synth_s:.2} s (RTF {:.2}), done after {:.2} s",
                sp.describe(),
                synth_s / audio_s.max(1e-9),
                ms / 1000.0
            ),
            SpeechEvent::Error { error, .. } => failed = Some(error),
            // Nothing stops this voice.
            SpeechEvent::Cut { .. } => {}
        }
    }
    match failed {
        Some(e) => Err(anyhow!("speech failed: {e}")),
        None => Ok(()),
    }
}
