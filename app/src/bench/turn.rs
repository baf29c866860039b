//! `tutor bench turn`: a spoken turn from the user's last word to the tutor's
//! first sound, on the real models. The scripts' user lines are spoken by
//! espeak-ng (a voice unlike the tutor's), padded with the silence a
//! microphone hears after a turn, and played into the real ear (the STT
//! child with Silero VAD) in real time; the transcripts drive a real session
//! (the manager, the LLM where the design uses it); each reply's first
//! audio is then timed on Piper, as sessions speak it (first clause alone).
//! The references, in the same run: the same pipeline with whisper's final
//! pass on a 6 s window floor (`--stt-window-floor-s 6`), the pipeline
//! as it was before sampling to the first sentence and evaluating ahead
//! (`--evaluate-ahead off --stt-no-early-final --answer-one-sentence off`,
//! 10 s window), and the earlier pipeline,
//! where the model chooses each stage and writes every reply (`--stages
//! model`).
//!
//! Per turn: endpoint (from the last voiced sample until the endpointer is
//! sure the turn is over, with any lag behind the audio), final transcript
//! (the last whisper pass), first sentence (the manager: prompt evaluation,
//! tool and first clause), first audio (Piper, text to first sample). The
//! voice is timed after the session rather than inside it: on the code path
//! nothing else runs at that moment; on the model path the LLM would still be
//! writing the rest of the reply, so there the live figure is somewhat worse.

use super::{espeak, Discard};
use crate::wiring::body::{synthesizer, BodyArgs, RobotKind, VoiceArgs};
use crate::wiring::engine::{load_llm, run_script, EngineArgs, Stages, Toggle};
use crate::wiring::home::Home;
use crate::wiring::senses::SenseArgs;
use anyhow::{anyhow, Context, Result};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;
use tutor_engine::perception::wer::wer;
use tutor_engine::session::Percentiles;
use tutor_engine::voice::{Speaker, SpeechEvent};
use tutor_engine::SessionEvent;

/// Silence after each spoken line: more than the endpointer's hangover, as
/// a microphone keeps delivering after the user stops.
const TAIL_S: &str = "1.5";

/// One user turn, as measured.
#[derive(Debug, Clone, Default)]
struct Turn {
    said: String,
    heard: String,
    endpoint_ms: f64,
    final_ms: f64,
    first_sentence_ms: f64,
    first_audio_ms: f64,
    stage_right: Option<bool>,
    stage: String,
    reply: String,
}

impl Turn {
    fn mouth_to_ear_ms(&self) -> f64 {
        self.endpoint_ms + self.final_ms + self.first_sentence_ms + self.first_audio_ms
    }
}

/// The scripts with every `say` line spoken into a WAV file and replaced by
/// a streamed `hear` line; their spoken texts by line, for the WER.
fn spoken_scripts(scripts: &[PathBuf], dir: &Path) -> Result<Vec<(PathBuf, Vec<String>)>> {
    let mut out = Vec::new();
    for (si, script) in scripts.iter().enumerate() {
        let text = std::fs::read_to_string(script)
            .with_context(|| format!("reading {}", script.display()))?;
        let mut lines = Vec::new();
        let mut said = Vec::new();
        let mut lang = "en".to_string();
        for (li, line) in text.lines().enumerate() {
            let t = line.trim();
            if t.is_empty() || t.starts_with('#') {
                continue;
            }
            let mut v: Value = serde_json::from_str(t)
                .with_context(|| format!("{}:{}: not JSON", script.display(), li + 1))?;
            if let Some(l) = v.pointer("/meta/lang").and_then(Value::as_str) {
                lang = l.to_string();
            }
            if let Some(s) = v.get("say").and_then(Value::as_str).map(String::from) {
                let raw = dir.join(format!("s{si}-{li}-raw.wav"));
                let wav = dir.join(format!("s{si}-{li}.wav"));
                let voice = if lang == "it" { "it" } else { "en-us" };
                espeak(voice, 160, &s, &raw)?;
                let (r, w) = (raw.display().to_string(), wav.display().to_string());
                sox(&[&r, "-r", "16000", "-c", "1", &w, "pad", "0.3", TAIL_S])?;
                let mut h = serde_json::Map::new();
                h.insert("hear".into(), json!(wav.display().to_string()));
                h.insert("stream".into(), json!(true));
                if let Some(e) = v.get("expect") {
                    h.insert("expect".into(), e.clone());
                }
                v = Value::Object(h);
                said.push(s);
            }
            lines.push(v.to_string());
        }
        let path = dir.join(format!("script-{si}.jsonl"));
        std::fs::write(&path, lines.join("\n") + "\n")?;
        out.push((path, said));
    }
    Ok(out)
}

fn no_body(voice: &VoiceArgs) -> BodyArgs {
    BodyArgs {
        robot: RobotKind::None,
        robot_config: None,
        yarp_nameserver: None,
        yarp_robot: None,
        yarp_carrier: None,
        serial_port: String::new(),
        serial_baud: 115_200,
        serial_timeout_ms: 1000,
        speak: "off".into(),
        voice: voice.clone(),
    }
}

/// Every turn of the scripts through one pipeline.
fn run_pipeline(
    home: &Home,
    engine: &EngineArgs,
    senses: &SenseArgs,
    voice: &VoiceArgs,
    scripts: &[(PathBuf, Vec<String>)],
    scratch: &Path,
) -> Result<Vec<Turn>> {
    let mut turns = Vec::new();
    for (i, (script, said)) in scripts.iter().enumerate() {
        let llm = load_llm(home, engine)?;
        let run_home = Home {
            root: scratch.join(format!("home-{i}")),
        };
        // The models come from the real home.
        std::fs::create_dir_all(&run_home.root)?;
        let models = run_home.models();
        if !models.exists() {
            #[cfg(unix)]
            std::os::unix::fs::symlink(home.models(), &models)?;
        }
        let mut heard: BTreeMap<usize, (String, f64, f64)> = BTreeMap::new();
        let mut these: Vec<Turn> = Vec::new();
        let mut emit = |ev: &SessionEvent| match ev {
            SessionEvent::Heard {
                line,
                text,
                end_to_final_s,
                final_s,
                ..
            } => {
                let total = end_to_final_s.unwrap_or(0.0) * 1000.0;
                let fin = final_s.unwrap_or(0.0) * 1000.0;
                heard.insert(*line, (text.clone(), total - fin, fin));
            }
            SessionEvent::Turn {
                line,
                stage,
                matched,
                utterance,
                latency_ms,
                first_sentence_ms,
                ..
            } => {
                let (text, endpoint_ms, final_ms) = heard.get(line).cloned().unwrap_or_default();
                these.push(Turn {
                    heard: text,
                    endpoint_ms,
                    final_ms,
                    first_sentence_ms: first_sentence_ms.unwrap_or(*latency_ms),
                    stage_right: *matched,
                    stage: stage.to_string(),
                    reply: utterance.clone(),
                    ..Default::default()
                });
            }
            _ => {}
        };
        run_script(
            &run_home,
            engine,
            script,
            llm,
            None,
            Some((senses, &no_body(voice))),
            &mut emit,
        )?;
        // Turns and spoken lines pair up in order (a line heard as nothing
        // is no turn: its text stays unpaired and counts in the WER).
        for (t, s) in these.iter_mut().zip(said) {
            t.said = s.clone();
        }
        turns.extend(these);
    }
    // The voice: each reply's first audio, as sessions speak it.
    let mut sp = Speaker::new(synthesizer(home, voice)?, Box::new(Discard)).first_clause(true);
    sp.say("Hello.");
    sp.wait(Duration::from_secs(60));
    for t in turns.iter_mut() {
        if t.reply.trim().is_empty() {
            continue;
        }
        sp.say(&t.reply);
        for e in sp.wait(Duration::from_secs(120)) {
            match e {
                SpeechEvent::Started { first_audio_ms, .. } => t.first_audio_ms = first_audio_ms,
                SpeechEvent::Error { error, .. } => return Err(anyhow!("voice: {error}")),
                // Nothing stops this voice.
                SpeechEvent::Finished { .. } | SpeechEvent::Cut { .. } => {}
            }
        }
    }
    Ok(turns)
}

/// Sentences said in two parts with a pause between, which must stay one
/// turn (the pause is shorter than the endpointer's 0.7 s).
const PAUSED: [(&str, &str); 5] = [
    (
        "I play football twice a week.",
        "And I go cycling on Sundays.",
    ),
    ("I used to swim.", "But I stopped last year."),
    ("My shoulders are stiff", "from all the gardening."),
    ("Can we skip this one?", "My wrist hurts."),
    ("I have never done yoga", "before today."),
];
const PAUSES_S: [&str; 3] = ["0.3", "0.5", "0.62"];

fn sox(args: &[&str]) -> Result<()> {
    let o = Command::new("sox")
        .args(args)
        .output()
        .context("sox (./setup.sh installs it)")?;
    if !o.status.success() {
        return Err(anyhow!("sox: {}", String::from_utf8_lossy(&o.stderr)));
    }
    Ok(())
}

/// The paused sentences, spoken, trimmed of espeak's own silence, joined
/// with each pause and a microphone's tail.
fn paused_wavs(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for (i, (a, b)) in PAUSED.iter().enumerate() {
        let mut parts = Vec::new();
        for (k, text) in [a, b].iter().enumerate() {
            let raw = dir.join(format!("p{i}-{k}-raw.wav"));
            espeak("en-us", 160, text, &raw)?;
            let trimmed = dir.join(format!("p{i}-{k}.wav"));
            let (r, t) = (raw.display().to_string(), trimmed.display().to_string());
            sox(&[
                &r, "-r", "16000", "-c", "1", &t, "silence", "1", "0.02", "0.5%", "reverse",
                "silence", "1", "0.02", "0.5%", "reverse",
            ])?;
            parts.push(t);
        }
        for p in PAUSES_S {
            let a = dir.join(format!("p{i}-a-{p}.wav")).display().to_string();
            let b = dir.join(format!("p{i}-b.wav")).display().to_string();
            let w = dir.join(format!("p{i}-{p}.wav"));
            sox(&[&parts[0], &a, "pad", "0.3", p])?;
            sox(&[&parts[1], &b, "pad", "0", TAIL_S])?;
            sox(&[&a, &b, &w.display().to_string()])?;
            out.push(w);
        }
    }
    Ok(out)
}

/// Of the paused sentences, how many the ear cut into two turns.
fn false_cuts(home: &Home, senses: &SenseArgs, wavs: &[PathBuf]) -> Result<usize> {
    let mut ear = crate::wiring::senses::ears(home, senses, Some(tutor_engine::lang::Lang::En))?;
    let mut cuts = 0;
    for w in wavs {
        let mut ends = 0;
        ear.transcribe(w, Some("en"), true, &mut |e| {
            if matches!(e, tutor_engine::perception::HearingEvent::Thinking { .. }) {
                ends += 1;
            }
        })
        .map_err(|e| anyhow!("{e}"))?;
        cuts += (ends > 1) as usize;
    }
    Ok(cuts)
}

fn column(turns: &[Turn], f: impl Fn(&Turn) -> f64) -> Percentiles {
    Percentiles::of(&turns.iter().map(f).collect::<Vec<_>>())
}

fn summary(name: &str, turns: &[Turn]) -> Value {
    let right = turns.iter().filter(|t| t.stage_right == Some(true)).count();
    let annotated = turns.iter().filter(|t| t.stage_right.is_some()).count();
    let w = wer(turns.iter().map(|t| (t.said.as_str(), t.heard.as_str())));
    let p = |f: fn(&Turn) -> f64| {
        let c = column(turns, f);
        json!({"median": (c.median).round(), "p95": (c.p95).round()})
    };
    json!({
        "pipeline": name,
        "turns": turns.len(),
        "mouth_to_ear_ms": p(Turn::mouth_to_ear_ms),
        "endpoint_ms": p(|t| t.endpoint_ms),
        "final_transcript_ms": p(|t| t.final_ms),
        "first_sentence_ms": p(|t| t.first_sentence_ms),
        "first_audio_ms": p(|t| t.first_audio_ms),
        "stages_right": right,
        "stages_annotated": annotated,
        "wer": (w * 1000.0).round() / 1000.0,
    })
}

pub fn run(
    home: &Home,
    scripts: &[PathBuf],
    reference: bool,
    engine: &EngineArgs,
    senses: &SenseArgs,
    voice: &VoiceArgs,
) -> Result<()> {
    let dir = std::env::temp_dir().join(format!("tutor-bench-turn-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let result = (|| {
        let spoken = spoken_scripts(scripts, &dir)?;
        let paused = paused_wavs(&dir)?;
        let senses = SenseArgs {
            stt_realtime: true,
            ..senses.clone()
        };
        // As a live session runs: evaluating ahead between turns.
        let live = EngineArgs {
            evaluate_ahead: engine.evaluate_ahead.or(Some(Toggle::On)),
            ..engine.clone()
        };
        let mut pipelines = vec![("code", live.clone())];
        if reference {
            // The same pipeline with whisper's final pass on a 6 s window
            // floor (the default is 10 s; see `--stt-window-floor-s`).
            pipelines.push(("code, 6 s window", live));
            let mut e = engine.clone();
            e.evaluate_ahead = Some(Toggle::Off);
            e.answer_one_sentence = Toggle::Off;
            pipelines.push(("code, as before", e.clone()));
            e.stages = Stages::Model;
            pipelines.push(("model (reference)", e));
        }
        let mut all = Vec::new();
        for (name, e) in &pipelines {
            eprintln!("bench turn: {name}: {} scripts in real time…", spoken.len());
            // The references hear as before: the final pass after the hangover.
            // "As before" also means the 10 s window floor.
            let before = matches!(*name, "code, as before" | "model (reference)");
            let senses = SenseArgs {
                stt_no_early_final: senses.stt_no_early_final || before,
                stt_window_floor_s: if before {
                    Some(10.0)
                } else if *name == "code, 6 s window" {
                    Some(6.0)
                } else {
                    senses.stt_window_floor_s
                },
                ..senses.clone()
            };
            let turns = run_pipeline(home, e, &senses, voice, &spoken, &dir.join(name))?;
            let cuts = if matches!(*name, "model (reference)") {
                None // hears as another pipeline does
            } else {
                Some(false_cuts(home, &senses, &paused)?)
            };
            println!("\n{name}: per turn (ms)");
            println!(
                "  {:>3}  {:>8} {:>8} {:>8} {:>8} {:>8}  {:<10} heard",
                "#", "endpoint", "final", "1st sent", "1st aud", "total", "stage"
            );
            for (i, t) in turns.iter().enumerate() {
                println!(
                    "  {:>3}  {:>8.0} {:>8.0} {:>8.0} {:>8.0} {:>8.0}  {:<10} {:?}{}",
                    i + 1,
                    t.endpoint_ms,
                    t.final_ms,
                    t.first_sentence_ms,
                    t.first_audio_ms,
                    t.mouth_to_ear_ms(),
                    t.stage,
                    t.heard,
                    if t.stage_right == Some(false) {
                        "  (stage wrong)"
                    } else {
                        ""
                    }
                );
            }
            let mut s = summary(name, &turns);
            if let Some(c) = cuts {
                s["false_cuts"] = json!(c);
                s["paused_sentences"] = json!(paused.len());
            }
            all.push(s);
        }
        println!(
            "\n{:<20} {:>16} {:>14} {:>14} {:>14} {:>14} {:>8} {:>6}",
            "pipeline (median / p95 ms)",
            "mouth to ear",
            "endpoint",
            "final",
            "1st sentence",
            "1st audio",
            "stages",
            "WER"
        );
        for s in &all {
            let f = |k: &str| {
                format!(
                    "{:.0} / {:.0}",
                    s[k]["median"].as_f64().unwrap_or(0.0),
                    s[k]["p95"].as_f64().unwrap_or(0.0)
                )
            };
            println!(
                "{:<26} {:>16} {:>14} {:>14} {:>14} {:>14} {:>8} {:>5.1}%",
                s["pipeline"].as_str().unwrap_or(""),
                f("mouth_to_ear_ms"),
                f("endpoint_ms"),
                f("final_transcript_ms"),
                f("first_sentence_ms"),
                f("first_audio_ms"),
                format!("{}/{}", s["stages_right"], s["stages_annotated"]),
                s["wer"].as_f64().unwrap_or(0.0) * 100.0
            );
        }
        for s in &all {
            if let Some(c) = s.get("false_cuts") {
                println!(
                    "{}: {c} of {} sentences with a pause ({} s) cut in two",
                    s["pipeline"].as_str().unwrap_or(""),
                    s["paused_sentences"],
                    PAUSES_S.join(", ")
                );
            }
        }
        println!(
            "{}",
            json!({"bench": "turn", "llm_threads": engine.threads, "stt_threads": senses.sense_threads, "pipelines": all})
        );
        Ok(())
    })();
    let _ = std::fs::remove_dir_all(&dir);
    result
}
