//! `tutor listen`: the ear on its own.

use crate::wiring::home::Home;
use crate::wiring::senses::{ears, SenseArgs};
use anyhow::{anyhow, Result};
use clap::Args;
use serde_json::json;
use std::path::PathBuf;
use tutor_engine::lang::Lang;
use tutor_engine::perception::{HearingEvent, PerceptionError, Transcript};

#[derive(Args)]
pub struct ListenArgs {
    /// A WAV file (any rate, any channels); absent with --mic
    #[arg(required_unless_present = "mic")]
    pub wav: Option<PathBuf>,
    /// Listen on the microphone for one utterance instead
    #[arg(long, conflicts_with = "wav")]
    pub mic: bool,
    /// Input device (a part of its name) for --mic
    #[arg(long)]
    pub device: Option<String>,
    /// Endpoint the file as if it were live: partial results and the
    /// end-of-speech to transcript latency
    #[arg(long)]
    pub stream: bool,
    /// The tutor's voice (a WAV file) as it played into the recording: taken
    /// out before anything is heard (echo cancellation)
    #[arg(long, requires = "wav", value_name = "VOICE_WAV")]
    pub echo: Option<PathBuf>,
    /// Seconds into the recording at which --echo started playing, >= 0
    #[arg(long, requires = "echo", default_value_t = 0.0)]
    pub echo_at: f64,
    /// Language (en, it); Italian needs the multilingual whisper-base
    #[arg(long)]
    pub lang: Option<Lang>,
    /// Print one JSON object: text, segments, audio_s, elapsed_s
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub senses: SenseArgs,
}

fn progress(json: bool) -> impl FnMut(&HearingEvent) {
    move |e| {
        if json {
            return;
        }
        match e {
            HearingEvent::Listening => eprintln!("(listening…)"),
            HearingEvent::Thinking { .. } => eprintln!("(thinking…)"),
            HearingEvent::Partial { text } => eprintln!("… {text}"),
            HearingEvent::Restarted { reason } => {
                eprintln!("(the speech process restarted: {reason})")
            }
            HearingEvent::SpeechStart { .. } | HearingEvent::Level { .. } => {}
        }
    }
}

/// What to do when there is no microphone: ask for the words instead.
pub fn typed_fallback(why: &str) -> Result<Option<String>> {
    eprintln!("no microphone ({why}); type what you would say instead, then Enter:");
    let mut line = String::new();
    if std::io::stdin().read_line(&mut line)? == 0 {
        return Ok(None);
    }
    Ok(Some(line.trim().to_string()))
}

pub fn run(home: &Home, args: ListenArgs) -> Result<()> {
    let mut ear = ears(home, &args.senses, args.lang)?;
    let lang = args.lang.map(|l| l.code());
    let mut on = progress(args.json);
    let result = match &args.wav {
        Some(w) => match &args.echo {
            Some(v) => ear.transcribe_over_voice(w, v, args.echo_at, lang, args.stream, &mut on),
            None => ear.transcribe(w, lang, args.stream, &mut on),
        },
        None => ear.listen(args.device.as_deref(), lang, 30.0, &mut on),
    };
    let (t, typed): (Transcript, bool) = match result {
        Ok(t) => (t, false),
        Err(PerceptionError::NoDevice(why)) => match typed_fallback(&why)? {
            Some(text) => (
                Transcript {
                    text,
                    segments: vec![],
                    audio_s: 0.0,
                    elapsed_s: 0.0,
                    end_to_final_s: None,
                    final_s: None,
                },
                true,
            ),
            None => return Err(anyhow!("no microphone and no typed input")),
        },
        Err(e) => return Err(anyhow!("{e}")),
    };
    if args.json {
        let mut v = serde_json::to_value(&t)?;
        if typed {
            v["typed"] = json!(true);
        }
        println!("{v}");
    } else {
        println!("{}", t.text);
    }
    Ok(())
}
