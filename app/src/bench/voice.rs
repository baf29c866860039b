//! `tutor bench voice`: time to first audio and real-time factor, Piper
//! against espeak-ng in the same run.

use crate::wiring::body::{synthesizer, VoiceArgs, VoiceKind};
use crate::wiring::home::Home;
use anyhow::{anyhow, Result};
use std::time::Duration;
use tutor_engine::session::Percentiles;
use tutor_engine::voice::{Speaker, SpeechEvent};

fn ms(v: &[f64]) -> String {
    let p = Percentiles::of(v);
    format!("median {:.3} ms, p95 {:.3} ms", p.median, p.p95)
}

use super::Discard;

/// Replies as the tutor gives them (several sentences each).
const SENTENCES: [&str; 6] = [
    "Welcome back, Anna. Last time we worked on the tree pose.",
    "Stand on your right leg, place your left foot on the inner thigh, and join your hands above your head.",
    "Lift your left arm up at an angle above your head.",
    "Well done, you held the tree pose! Let us rest for a moment.",
    "How did you like today's session? Was anything too hard?",
    "Breathe in slowly, and keep your back straight while you bend your knees.",
];

pub fn run(home: &Home, args: &VoiceArgs) -> Result<()> {
    println!("Voice: time from the text to its first audio, and real-time factor (synthesis s / audio s):");
    // Piper as sessions use it (the first clause of an utterance on its own),
    // Piper by whole sentences (the reference), and espeak-ng.
    for (kind, clause) in [
        (VoiceKind::Piper, true),
        (VoiceKind::Piper, false),
        (VoiceKind::Espeak, true),
    ] {
        let mut a = args.clone();
        a.voice = kind;
        let synth = synthesizer(home, &a)?;
        let name = format!(
            "{}{}",
            synth.name(),
            if clause { "" } else { ", whole sentences" }
        );
        let mut sp = Speaker::new(synth, Box::new(Discard)).first_clause(clause);
        // One utterance first, so model loading and caches are not timed.
        sp.say("Hello.");
        sp.wait(Duration::from_secs(60));
        let (mut first, mut synth_s, mut audio_s) = (vec![], 0.0, 0.0);
        for s in SENTENCES {
            sp.say(s);
            for e in sp.wait(Duration::from_secs(60)) {
                match e {
                    SpeechEvent::Started { first_audio_ms, .. } => first.push(first_audio_ms),
                    SpeechEvent::Finished {
                        synth_s: s,
                        audio_s: a,
                        ..
                    } => {
                        synth_s += s;
                        audio_s += a;
                    }
                    SpeechEvent::Error { error, .. } => return Err(anyhow!("{name}: {error}")),
                    // Nothing stops this voice.
                    SpeechEvent::Cut { .. } => {}
                }
            }
        }
        println!(
            "  {name:<58} first audio {}; RTF {:.3} ({audio_s:.1} s of speech)",
            ms(&first),
            synth_s / audio_s.max(1e-9)
        );
    }
    Ok(())
}
