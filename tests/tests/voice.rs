//! The tutor's voice, heard back: Piper (and espeak-ng, its fallback) speak,
//! whisper transcribes, and the words must match. A long reply is spoken
//! completely, sentence by sentence.

mod common;

use common::*;
use tutor_engine::perception::wer;

fn say_and_hear(text: &str, voice: &str, name: &str) -> (String, String) {
    let home = scratch(name);
    link_models(&home);
    let wav = home.join("said.wav");
    let o = run(
        &[
            "say",
            text,
            "--voice",
            voice,
            "--wav",
            wav.to_str().unwrap(),
        ],
        &home,
    );
    assert!(o.status.success(), "tutor say: {}", stderr(&o));
    let said = stderr(&o);
    let o = run(&["listen", wav.to_str().unwrap(), "--json"], &home);
    assert!(o.status.success(), "tutor listen: {}", stderr(&o));
    let v = last_json(&o);
    (v["text"].as_str().unwrap().to_string(), said)
}

#[test]
fn piper_speaks_what_it_is_given() {
    let text = "Stand on your right leg and join your hands above your head.";
    let (heard, said) = say_and_hear(text, "piper", "voice-piper");
    let w = wer::wer([(text, heard.as_str())]);
    assert!(w <= 0.15, "WER {w:.2}: {heard:?}");
    assert!(said.contains("first audio after"), "{said}");
}

#[test]
fn espeak_is_a_voice_too() {
    let text = "Breathe in, and raise your arms slowly.";
    let (heard, _) = say_and_hear(text, "espeak", "voice-espeak");
    let w = wer::wer([(text, heard.as_str())]);
    assert!(w <= 0.35, "WER {w:.2}: {heard:?}");
}

#[test]
fn a_two_thousand_character_reply_is_spoken_completely() {
    let sentences = std::fs::read_to_string(repo().join("data/speech/sentences.en.txt")).unwrap();
    let lines: Vec<&str> = sentences
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect();
    let mut text = String::new();
    for s in lines.iter().cycle() {
        if text.len() >= 1940 {
            break;
        }
        text.push_str(s);
        text.push(' ');
    }
    let last = "That is the end of our session, thank you for coming today.";
    text.push_str(last);
    assert!(text.len() >= 2000, "{} characters", text.len());
    let (heard, said) = say_and_hear(&text, "piper", "voice-long");
    let w = wer::wer([(text.as_str(), heard.as_str())]);
    assert!(
        w <= 0.2,
        "WER {w:.2} over {} characters: {heard:?}",
        text.len()
    );
    // The end was spoken too: the last sentence's words end the transcript.
    let tail: Vec<String> = wer::words(&heard).into_iter().rev().take(14).collect();
    let want = wer::words(last);
    let found = want.iter().filter(|x| tail.contains(x)).count();
    assert!(
        found * 10 >= want.len() * 8,
        "{last:?} vs the end of {heard:?}"
    );
    assert!(said.contains("sentences"), "{said}");
}
