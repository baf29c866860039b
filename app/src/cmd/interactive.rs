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

/// `--interactive --camera`: the console's engine without its screen. The
/// camera stays open the whole session (faces before the first word, then
/// each pose) while the user talks (`--mic`) or types; typed lines always
/// work, and an empty line or Ctrl-D ends the session.
pub fn run_live(home: &Home, args: &super::session::SessionArgs, camera: &str) -> Result<Value> {
    use crate::tui::worker::{self, Command, ToUi};
    use crate::tui::Msg;
    let (tx, rx) = std::sync::mpsc::channel::<Msg>();
    let (cmd_tx, cmd_rx) = std::sync::mpsc::channel();
    let setup = worker::Setup {
        home: home.clone(),
        engine: args.engine.clone(),
        senses: args.senses.clone(),
        body: args.body.clone(),
        embed: args.embed.clone(),
        script: None,
        ingest: !args.no_ingest,
        gap_s: 0.0,
        mic: args.mic.then(|| args.device.clone()),
        camera: Some(camera.to_string()),
        camera_fps: args.camera_fps,
    };
    let _engine = worker::spawn(setup, worker::Ui(tx), cmd_rx, cmd_tx.clone());
    eprintln!(
        "watching {camera}; {} an empty line or Ctrl-D ends",
        if args.mic {
            "speak or type;"
        } else {
            "type to the tutor;"
        }
    );
    std::thread::Builder::new()
        .name("typed".into())
        .spawn(move || {
            for line in std::io::stdin().lock().lines() {
                let Ok(line) = line else { break };
                let cmd = match line.trim() {
                    "" => Command::End,
                    t => Command::Say(t.to_string()),
                };
                let end = cmd == Command::End;
                if cmd_tx.send(cmd).is_err() || end {
                    return;
                }
            }
            let _ = cmd_tx.send(Command::End);
        })
        .expect("spawn the typed-line reader");
    for msg in rx {
        let Msg::Engine(m) = msg else { continue };
        match m {
            ToUi::Event(ev) => show(&ev),
            ToUi::Status(s) | ToUi::MicOff(s) | ToUi::CameraOff(s) => eprintln!("({s})"),
            ToUi::Report(v) => return Ok(v),
            ToUi::Failed(e) => anyhow::bail!("the session failed: {e}"),
            _ => {}
        }
    }
    anyhow::bail!("the session ended without a report")
}

pub fn run(
    home: &Home,
    senses: &SenseArgs,
    lang: Option<Lang>,
    mut mic: bool,
    device: Option<&str>,
    mut runner: Runner<'_>,
) -> Result<SessionReport> {
    // An ear that takes the tutor's voice out of what it hears listens
    // while the voice plays, and the user's voice over it stops it; any
    // other ear waits for the voice to finish.
    let mut over_voice = false;
    if mic {
        match crate::wiring::senses::ears(home, senses, lang) {
            Ok(e) => {
                if let Some(tap) = e.voice_tap() {
                    over_voice = runner.tap_voice(tap);
                }
                runner.senses_mut().ears = Some(e)
            }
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
            if !over_voice {
                runner.wait_voice()?;
            }
            let stop = runner.voice_stop().filter(|_| over_voice);
            let mut ears = runner.senses_mut().ears.take().expect("ears");
            let r = ears.listen(device, lang, 30.0, &mut |e| match e {
                HearingEvent::Listening => eprintln!("(listening…)"),
                HearingEvent::SpeechStart { .. } if stop.as_ref().is_some_and(|s| s.stop()) => {
                    eprintln!("(you talked over the tutor: it stops)")
                }
                _ => {}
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
