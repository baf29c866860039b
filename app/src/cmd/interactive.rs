//! `tutor session --interactive`: a person talks to the tutor, by voice
//! (`--mic`) or by typing. With no microphone the session says so once and
//! goes on typed: never a crash, never a silent tutor.

use crate::wiring::home::Home;
use crate::wiring::senses::SenseArgs;
use anyhow::Result;
use serde_json::Value;
use std::io::{BufRead, Write};
use std::path::Path;
use tutor_engine::lang::Lang;
use tutor_engine::perception::{HearingEvent, PerceptionError};
use tutor_engine::session::script::{Event, ScriptLine};
use tutor_engine::session::{Runner, SessionReport};
use tutor_engine::SessionEvent;

/// Print an event for a person: the tutor's words, and the ear's states.
pub fn show(ev: &SessionEvent) {
    // The error as a JSON string (quoted), as it always was.
    let failed = |what: &str, error: &str| eprintln!("({what}: {})", Value::from(error));
    if let Some(u) = ev.utterance() {
        println!("tutor: {u}");
    }
    match ev {
        SessionEvent::Listening { .. } => eprintln!("(listening…)"),
        SessionEvent::Partial { text, .. } => eprintln!("… {text}"),
        SessionEvent::Heard { text, .. } => eprintln!("you said: {text}"),
        SessionEvent::NotHeard { .. } => eprintln!("(I heard nothing I could understand)"),
        SessionEvent::HearError { error, .. } => failed("hear_error", error),
        SessionEvent::SummaryError { error, .. } => failed("summary_error", error),
        SessionEvent::IngestError { error, .. } => failed("ingest_error", error),
        SessionEvent::Thinking { .. } => eprintln!("(thinking…)"),
        _ => {}
    }
    let _ = std::io::stdout().flush();
}

pub fn run(
    home: &Home,
    senses: &SenseArgs,
    lang: Option<Lang>,
    mut mic: bool,
    device: Option<&str>,
    mut runner: Runner<'_>,
) -> Result<SessionReport> {
    if mic {
        match crate::wiring::senses::ears(home, senses, lang) {
            Ok(e) => runner.senses_mut().ears = Some(e),
            Err(e) => {
                eprintln!("no speech to text ({e:#}); type instead");
                mic = false;
            }
        }
    }
    runner.begin("interactive", None)?;
    eprintln!(
        "{}",
        if mic {
            "speak after (listening…); Ctrl-D or \"goodbye\" ends"
        } else {
            "type to the tutor; an empty line or Ctrl-D ends"
        }
    );
    let path = Path::new("interactive");
    let stdin = std::io::stdin();
    let mut line_no = 0;
    while !runner.closed() {
        line_no += 1;
        if mic {
            let lang = runner.hearing_lang();
            let mut ears = runner.senses_mut().ears.take().expect("ears");
            let r = ears.listen(device, lang, 30.0, &mut |e| {
                if let HearingEvent::Listening = e {
                    eprintln!("(listening…)")
                }
            });
            runner.senses_mut().ears = Some(ears);
            match r {
                Err(PerceptionError::NoDevice(why)) => {
                    eprintln!("no microphone ({why}); type instead");
                    mic = false;
                }
                Err(PerceptionError::NoSpeech(_)) => {
                    eprintln!("(I heard nothing; speak, or press Ctrl-C)")
                }
                r => runner.heard(line_no, r, None, path)?,
            }
            continue;
        }
        eprint!("you: ");
        let mut text = String::new();
        if stdin.lock().read_line(&mut text)? == 0 || text.trim().is_empty() {
            break;
        }
        let sl = ScriptLine {
            line: line_no,
            event: Event::Say {
                text: text.trim().to_string(),
                expect: None,
            },
        };
        runner.handle(&sl, path)?;
    }
    Ok(runner.finish()?)
}
