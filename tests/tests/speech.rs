//! Speech to text on the real whisper and Silero models, through the real
//! `tutor-stt` process: speech made offline by espeak-ng (with sox noise
//! mixed in for a second set) and by the Piper voice (`tutor say`), word
//! error rate measured and asserted.

mod common;

use common::*;
use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use tutor_engine::perception::wer::wer;
use tutor_engine::SessionEvent;

fn sentences() -> Vec<String> {
    std::fs::read_to_string(repo().join("data/speech/sentences.en.txt"))
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(String::from)
        .collect()
}

fn tool(cmd: &mut Command, what: &str) {
    let o = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: {e} (./setup.sh installs espeak-ng and sox)"));
    assert!(
        o.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// espeak-ng speaks `text` into `wav` (22.05 kHz mono, as espeak makes it).
fn speak(text: &str, wav: &Path) {
    tool(
        Command::new("espeak-ng")
            .args(["-v", "en-us", "-s", "150", "-w"])
            .arg(wav)
            .arg(text),
        "espeak-ng",
    );
}

/// The same speech with white noise at about 20 dB SNR, and half a second
/// of silence either side so the endpointer has to find the speech.
fn noisy(clean: &Path, out: &Path) {
    let noise = out.with_extension("noise.wav");
    let padded = out.with_extension("pad.wav");
    tool(
        Command::new("sox")
            .arg(clean)
            .arg(&padded)
            .args(["pad", "0.5", "0.5"]),
        "sox pad",
    );
    tool(
        Command::new("sox")
            .arg(&padded)
            .arg(&noise)
            .args(["synth", "whitenoise", "vol", "0.02"]),
        "sox noise",
    );
    tool(
        Command::new("sox")
            .args(["-m"])
            .arg(&padded)
            .arg(&noise)
            .arg(out),
        "sox mix",
    );
}

fn stt() -> std::process::Child {
    let bin = tutor_bin().with_file_name("tutor-stt");
    Command::new(&bin)
        .args(["--model", model("ggml-tiny.en.bin").to_str().unwrap()])
        .args(["--vad", model("silero_vad.onnx").to_str().unwrap()])
        .args(["--ort", model("libonnxruntime.so.1.31.1").to_str().unwrap()])
        .args(["--threads", "2"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("{}: {e}", bin.display()))
}

/// Send every request down one `tutor-stt`, return the final events by id.
fn transcribe_all(reqs: &[Value]) -> Vec<Value> {
    let mut child = stt();
    let mut input = child.stdin.take().unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let ready: Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
    assert_eq!(ready["event"], "ready", "{ready}");
    assert_eq!(ready["vad"], true);
    let mut finals = vec![];
    for r in reqs {
        writeln!(input, "{r}").unwrap();
        loop {
            let v: Value = serde_json::from_str(&lines.next().expect("an event").unwrap()).unwrap();
            assert_eq!(v["id"], r["id"], "{v}");
            match v["event"].as_str() {
                Some("final") => {
                    finals.push(v);
                    break;
                }
                Some("error") => panic!("{v}"),
                _ => {}
            }
        }
    }
    writeln!(input, "{}", json!({"op": "quit"})).unwrap();
    assert!(child.wait().unwrap().success());
    finals
}

/// The Piper voice speaks `text` into `wav`, through `tutor say`.
fn piper(text: &str, wav: &Path, home: &Path) {
    let o = run(&["say", text, "--wav", wav.to_str().unwrap()], home);
    assert!(o.status.success(), "tutor say: {}", stderr(&o));
}

fn corpus(dir: &Path) -> (Vec<String>, Vec<PathBuf>, Vec<PathBuf>) {
    let s = sentences();
    assert!(s.len() >= 20, "at least 20 sentences");
    let mut clean = vec![];
    let mut noisy_set = vec![];
    for (i, text) in s.iter().enumerate() {
        let c = dir.join(format!("s{i:02}.wav"));
        speak(text, &c);
        let n = dir.join(format!("s{i:02}.noisy.wav"));
        noisy(&c, &n);
        clean.push(c);
        noisy_set.push(n);
    }
    (s, clean, noisy_set)
}

#[test]
fn whisper_tiny_en_transcribes_tutor_speech() {
    // Its latency is asserted: not beside the other heavy speech test.
    let _one = real_model_lock();
    let dir = scratch("speech");
    let (refs, clean, noisy_set) = corpus(&dir);
    let mut reqs = vec![];
    for (i, p) in clean.iter().enumerate() {
        reqs.push(json!({"op": "transcribe", "id": i, "wav": p}));
    }
    // The noisy set goes through the live-style path: VAD endpointing,
    // partial results, end-of-speech latency.
    for (i, p) in noisy_set.iter().enumerate() {
        reqs.push(json!({"op": "transcribe", "id": 100 + i, "wav": p, "stream": true}));
    }
    let home = scratch("speech-home");
    link_models(&home);
    for (i, text) in refs.iter().enumerate() {
        let p = dir.join(format!("s{i:02}.piper.wav"));
        piper(text, &p, &home);
        reqs.push(json!({"op": "transcribe", "id": 200 + i, "wav": p}));
    }
    let finals = transcribe_all(&reqs);
    let (c, rest) = finals.split_at(clean.len());
    let (n, pip) = rest.split_at(clean.len());
    let hyp = |v: &Value| v["text"].as_str().unwrap().to_string();
    let clean_hyp: Vec<String> = c.iter().map(hyp).collect();
    let noisy_hyp: Vec<String> = n.iter().map(hyp).collect();
    let piper_hyp: Vec<String> = pip.iter().map(hyp).collect();
    let clean_wer = wer(refs
        .iter()
        .map(|s| s.as_str())
        .zip(clean_hyp.iter().map(|s| s.as_str())));
    let noisy_wer = wer(refs
        .iter()
        .map(|s| s.as_str())
        .zip(noisy_hyp.iter().map(|s| s.as_str())));
    let piper_wer = wer(refs
        .iter()
        .map(|s| s.as_str())
        .zip(piper_hyp.iter().map(|s| s.as_str())));
    let audio: f64 = c.iter().map(|v| v["audio_s"].as_f64().unwrap()).sum();
    let elapsed: f64 = c.iter().map(|v| v["elapsed_s"].as_f64().unwrap()).sum();
    eprintln!(
        "clean WER {:.1}% over {} sentences ({audio:.0} s of audio, RTF {:.2}); noisy (streamed) WER {:.1}%; Piper voice WER {:.1}%",
        clean_wer * 100.0,
        refs.len(),
        elapsed / audio,
        noisy_wer * 100.0,
        piper_wer * 100.0
    );
    for (r, h) in refs.iter().zip(&piper_hyp) {
        eprintln!("  piper {r:?} -> {h:?}");
    }
    for (r, h) in refs.iter().zip(&clean_hyp) {
        eprintln!("  {r:?} -> {h:?}");
    }
    assert!(
        piper_wer <= 0.10,
        "Piper WER {piper_wer:.3} > 10%: {piper_hyp:?}"
    );
    assert!(
        clean_wer <= 0.10,
        "clean WER {clean_wer:.3} > 10%: {clean_hyp:?}"
    );
    // Noise costs something but the words must mostly survive.
    assert!(noisy_wer <= 0.30, "noisy WER {noisy_wer:.3}: {noisy_hyp:?}");
    for v in n {
        let e = v["end_to_final_s"]
            .as_f64()
            .expect("streamed finals report latency");
        assert!(e > 0.0 && e < 10.0, "{v}");
        let seg = v["segments"].as_array().unwrap();
        // The padding is found: speech starts after it.
        assert!(
            seg.first()
                .map(|s| s["start_s"].as_f64().unwrap() >= 0.2)
                .unwrap_or(false),
            "{v}"
        );
    }
}

#[test]
fn silence_is_no_words_and_bad_audio_is_an_error() {
    let dir = scratch("silence");
    let quiet = dir.join("quiet.wav");
    tool(
        Command::new("sox")
            .args(["-n", "-r", "16000", "-c", "1"])
            .arg(&quiet)
            .args(["trim", "0", "2"]),
        "sox silence",
    );
    let bad = dir.join("bad.wav");
    std::fs::write(&bad, b"RIFF not really").unwrap();
    let finals = transcribe_all(&[json!({"op": "transcribe", "id": 1, "wav": quiet})]);
    assert_eq!(
        finals[0]["text"], "",
        "whisper must not be given silence: {}",
        finals[0]
    );
    let home = scratch("listen-bad");
    link_models(&home);
    let o = run(&["listen", bad.to_str().unwrap()], &home);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("bad.wav"), "{}", stderr(&o));
}

#[test]
fn tutor_listen_prints_the_transcript_and_its_json() {
    let dir = scratch("listen");
    let wav = dir.join("hello.wav");
    speak("Hello, my name is Marco.", &wav);
    let home = scratch("listen-home");
    link_models(&home);
    let o = run(&["listen", wav.to_str().unwrap(), "--json"], &home);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = last_json(&o);
    for k in ["text", "segments", "audio_s", "elapsed_s"] {
        assert!(v.get(k).is_some(), "{k} missing: {v}");
    }
    assert!(
        v["text"].as_str().unwrap().to_lowercase().contains("marco"),
        "{v}"
    );
    let o = run(&["listen", wav.to_str().unwrap()], &home);
    assert!(String::from_utf8_lossy(&o.stdout)
        .to_lowercase()
        .contains("my name is marco"));
}

#[test]
fn no_microphone_falls_back_to_typing() {
    let home = scratch("nomic");
    link_models(&home);
    let o = run_with_stdin(&["listen", "--mic", "--json"], &home, b"I typed this\n");
    let err = stderr(&o);
    if !err.contains("no microphone") {
        eprintln!("this machine has a microphone; the fallback is not exercised: {err}");
        return;
    }
    assert!(o.status.success(), "{err}");
    let v = last_json(&o);
    assert_eq!(v["text"], "I typed this");
    assert_eq!(v["typed"], true);
}

/// A session hears WAV files as turns; the speech process is killed on its
/// first request and the turn still arrives.
#[test]
fn a_session_hears_wav_turns_and_survives_the_ear_dying() {
    let dir = scratch("hear");
    let a = dir.join("hello.wav");
    speak("Hello, my name is Marco.", &a);
    let b = dir.join("sport.wav");
    speak("I play football twice a week.", &b);
    let script = dir.join("s.jsonl");
    std::fs::write(
        &script,
        format!(
            "{{\"meta\": {{\"lang\": \"en\"}}}}\n{{\"hear\": \"{}\", \"expect\": \"identify\"}}\n{{\"hear\": \"{}\", \"stream\": true}}\n",
            a.display(),
            b.display()
        ),
    )
    .unwrap();
    let fake = dir.join("replies.jsonl");
    std::fs::write(
        &fake,
        "{\"tool\":\"identify\",\"name\":\"Marco\",\"say\":\"Hi Marco\"}\n{\"tool\":\"profile\",\"say\":\"Nice\"}\n{\"tool\":\"goodbye\",\"say\":\"Bye\"}\n".to_string()
            + common::SUMMARY_REPLY,
    )
    .unwrap();
    let home = scratch("hear-home");
    link_models(&home);
    let flag = dir.join("crashed");
    let o = Command::new(tutor_bin())
        .args([
            "session",
            "--no-ingest",
            "--script",
            script.to_str().unwrap(),
            "--stages",
            "model",
            "--fake-llm",
            fake.to_str().unwrap(),
        ])
        .env("TUTOR_HOME", &home)
        .env("TUTOR_STT_CRASH_ONCE", &flag)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(flag.exists(), "the crash hook did not fire");
    let events = events(&o);
    assert!(
        events
            .iter()
            .any(|e| matches!(e, SessionEvent::SttRestarted { .. })),
        "{events:?}"
    );
    let turns: Vec<&str> = events
        .iter()
        .filter_map(|e| match e {
            SessionEvent::Turn { user, .. } => Some(user.as_str()),
            _ => None,
        })
        .collect();
    assert_eq!(turns.len(), 2, "{events:?}");
    assert!(turns[0].to_lowercase().contains("marco"));
    assert!(turns[1].to_lowercase().contains("football"));
    // The heard text is in the chat log on disk, as a user turn.
    let report = last_json(&o);
    let chat = std::fs::read_to_string(
        Path::new(report["session_dir"].as_str().unwrap()).join("Raw_Chat.txt"),
    )
    .or_else(|_| {
        std::fs::read_to_string(Path::new(report["session_dir"].as_str().unwrap()).join("Chat.txt"))
    })
    .unwrap_or_default();
    assert!(chat.to_lowercase().contains("football"), "{chat}");
}

/// Ada's typed session (`tutor session --interactive` with `extra`
/// arguments) on a scripted FAKE model: the tutor answers each line, the
/// session is written, and its output comes back.
fn ada_types(name: &str, extra: &[&str]) -> std::process::Output {
    let dir = scratch(name);
    let fake = dir.join("replies.jsonl");
    std::fs::write(
        &fake,
        "{\"tool\":\"identify\",\"name\":\"Ada\",\"say\":\"Hi Ada\"}\n{\"tool\":\"profile\",\"say\":\"Do you swim?\"}\n".to_string()
            + common::SUMMARY_REPLY,
    )
    .unwrap();
    let home = scratch(&format!("{name}-home"));
    link_models(&home);
    let mut args = vec!["session", "--interactive"];
    args.extend(extra);
    args.extend([
        "--no-ingest",
        "--stages",
        "model",
        "--fake-llm",
        fake.to_str().unwrap(),
    ]);
    let o = run_with_stdin(&args, &home, b"I am Ada\nI swim\n");
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("tutor: Hi Ada") && out.contains("tutor: Do you swim?"),
        "{out}"
    );
    let report = last_json(&o);
    assert_eq!(report["turns"], 2);
    assert_eq!(report["user"], "Ada");
    o
}

/// Typed interactive sessions (what `--mic` falls back to with no sound
/// card): the tutor answers each line and the session is written.
#[test]
fn an_interactive_session_takes_typed_turns() {
    ada_types("interactive", &[]);
}

/// `--interactive --camera`: the console's engine without its screen. A
/// camera that is not there is said once and the typed session goes on to
/// its report; a frame rate out of range is refused.
#[test]
fn an_interactive_session_with_a_missing_camera_goes_on_typed() {
    let o = ada_types("interactive-camera", &["--camera", "/dev/video-none"]);
    let err = stderr(&o);
    assert!(err.contains("the camera stopped: type on"), "{err}");
    let home = scratch("interactive-camera-bad");
    let bad = run(
        &[
            "session",
            "--interactive",
            "--camera",
            "/dev/video0",
            "--camera-fps",
            "0",
        ],
        &home,
    );
    assert!(!bad.status.success());
    assert!(
        stderr(&bad).contains("expected frames a second in (0, 120]"),
        "{}",
        stderr(&bad)
    );
}

/// The tutor's Piper voice through a room (sox reverb) into the microphone,
/// `delay_s` after it left the loudspeaker, `gain_db` against the user's
/// speech (both peak-normalised first), mixed with the user's words, which
/// start 0.5 s into the recording. The voice leaves the loudspeaker at 0.3 s.
fn over_voice(user: &Path, voice: &Path, delay_s: f64, gain_db: f64, out: &Path) {
    let u = out.with_extension("user.wav");
    let e = out.with_extension("echo.wav");
    tool(
        Command::new("sox")
            .arg(user)
            .arg(&u)
            .args(["gain", "-n", "-3", "pad", "0.5", "0.5"]),
        "sox pad",
    );
    tool(
        Command::new("sox")
            .arg(voice)
            .arg(&e)
            .args(["gain", "-n", "-3", "reverb", "30", "50", "40", "pad"])
            .arg(format!("{}", 0.3 + delay_s))
            .arg("0")
            .args(["vol", &format!("{gain_db}dB")]),
        "sox room",
    );
    tool(
        Command::new("sox")
            // Half each, so the sum does not clip.
            .args(["-m", "-v", "0.5"])
            .arg(&u)
            .args(["-v", "0.5"])
            .arg(&e)
            .arg(out),
        "sox mix",
    );
}

/// The words of the tutor's sentences in the self-voice tests (none is in
/// the user's).
const TUTOR_WORDS: [&str; 10] = [
    "lift",
    "arms",
    "head",
    "shoulders",
    "relax",
    "breathing",
    "slowly",
    "stretch",
    "fingers",
    "ceiling",
];

/// The tutor's words that got into a transcript.
fn tutor_words_in(h: &str) -> Vec<String> {
    h.to_lowercase()
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| TUTOR_WORDS.iter().any(|t| w.starts_with(t)))
        .map(String::from)
        .collect()
}

/// Self-voice rejection: the user talks while the tutor's voice plays (0 dB
/// and −10 dB, 40 and 150 ms of room delay). With the voice taken out, the
/// transcripts hold the user's words (WER within 10 points of the clean
/// recordings over the four rooms, 15 in each: one room's 52 words move by
/// 4 points a word, and the Piper voice differs on every run; runs of
/// 2026-12-25 gave 0.0–9.6 % a room) and none of the tutor's; the same
/// mixes heard as they are are the reference, and at 0 dB they let the
/// tutor's words in.
#[test]
fn the_tutors_voice_is_taken_out_and_the_user_talking_over_it_is_heard() {
    let _one = real_model_lock();
    let dir = scratch("self-voice");
    let home = scratch("self-voice-home");
    link_models(&home);
    let tutor = "Lift both arms above your head, relax your shoulders and keep breathing slowly.";
    let voice = dir.join("voice.wav");
    piper(tutor, &voice, &home);
    // Eight sentences (52 words): with four (24), the 10-point bound was
    // two words, and the Piper voice, different on every run, put a room on
    // either side of it.
    let refs: Vec<String> = sentences()
        .into_iter()
        .filter(|r| tutor_words_in(r).is_empty())
        .take(8)
        .collect();
    assert_eq!(
        refs.len(),
        8,
        "the corpus has eight sentences without the tutor's words"
    );
    let all: Vec<usize> = (0..refs.len()).collect();
    let mut reqs = vec![];
    let mut users = vec![];
    for (i, text) in refs.iter().enumerate() {
        let c = dir.join(format!("u{i}.wav"));
        speak(text, &c);
        let padded = dir.join(format!("u{i}.padded.wav"));
        tool(
            Command::new("sox")
                .arg(&c)
                .arg(&padded)
                .args(["gain", "-n", "-3", "pad", "0.5", "0.5"]),
            "sox pad",
        );
        reqs.push(json!({"op": "transcribe", "id": i, "wav": padded, "stream": true}));
        users.push(c);
    }
    let conditions = [(0.0, 0.04), (0.0, 0.15), (-10.0, 0.04), (-10.0, 0.15)];
    for (k, (gain, delay)) in conditions.iter().enumerate() {
        for (i, u) in users.iter().enumerate() {
            let mix = dir.join(format!("mix{k}-{i}.wav"));
            over_voice(u, &voice, *delay, *gain, &mix);
            let id = 100 * (k + 1) + i;
            reqs.push(
                json!({"op": "transcribe", "id": id, "wav": mix, "stream": true,
                             "echo": {"wav": voice, "at_s": 0.3}}),
            );
            if k == 0 {
                // Heard as it is: the reference.
                reqs.push(json!({"op": "transcribe", "id": 1000 + i, "wav": mix, "stream": true}));
            }
        }
    }
    let finals = transcribe_all(&reqs);
    let text = |id: usize| -> String {
        finals
            .iter()
            .find(|v| v["id"] == id)
            .and_then(|v| v["text"].as_str())
            .unwrap_or_else(|| panic!("no final for {id}"))
            .to_string()
    };
    let score = |ids: &[usize]| {
        let hyp: Vec<String> = ids.iter().map(|&i| text(i)).collect();
        let w = wer(refs
            .iter()
            .map(|s| s.as_str())
            .zip(hyp.iter().map(|s| s.as_str())));
        (w, hyp)
    };
    let leaked =
        |hyp: &[String]| -> Vec<String> { hyp.iter().flat_map(|h| tutor_words_in(h)).collect() };
    let (clean, clean_hyp) = score(&all);
    eprintln!("clean WER {:.1} %: {clean_hyp:?}", clean * 100.0);
    let (raw, raw_hyp) = score(&all.iter().map(|i| 1000 + i).collect::<Vec<_>>());
    eprintln!(
        "0 dB, 40 ms, heard as it is: WER {:.1} %, tutor's words {:?}: {raw_hyp:?}",
        raw * 100.0,
        leaked(&raw_hyp)
    );
    assert!(
        !leaked(&raw_hyp).is_empty() || raw > clean + 0.10,
        "the mix does not trouble the ear as it is: the test shows nothing"
    );
    let mut pooled = 0.0;
    for (k, (gain, delay)) in conditions.iter().enumerate() {
        let ids: Vec<usize> = all.iter().map(|i| 100 * (k + 1) + i).collect();
        let (w, hyp) = score(&ids);
        let l = leaked(&hyp);
        eprintln!(
            "{gain} dB, {} ms, voice taken out: WER {:.1} %, tutor's words {l:?}: {hyp:?}",
            delay * 1000.0,
            w * 100.0
        );
        assert!(
            l.is_empty(),
            "{gain} dB, {delay} s: the tutor's words got in: {hyp:?}"
        );
        assert!(
            w <= clean + 0.15,
            "{gain} dB, {delay} s: WER {w:.3} against {clean:.3} clean: {hyp:?}"
        );
        pooled += w / conditions.len() as f64;
    }
    eprintln!(
        "voice taken out, all four rooms: WER {:.1} %",
        pooled * 100.0
    );
    assert!(
        pooled <= clean + 0.10,
        "WER {pooled:.3} over the four rooms against {clean:.3} clean"
    );
}

/// FAKE voice for the live self-voice test: each sentence is a recording
/// the Piper voice made of it beforehand (so the speaker plays real speech
/// sentence by sentence without synthesising on two busy cores).
struct RecordedVoice {
    rate: u32,
    clips: Vec<(String, Vec<f32>)>,
}

impl tutor_engine::voice::Synthesizer for RecordedVoice {
    fn name(&self) -> String {
        "recorded Piper voice (FAKE)".into()
    }
    fn sample_rate(&self) -> u32 {
        self.rate
    }
    fn synthesize(&mut self, sentence: &str) -> Result<Vec<f32>, tutor_engine::voice::VoiceError> {
        self.clips
            .iter()
            .find(|(s, _)| s.trim() == sentence.trim())
            .map(|(_, a)| a.clone())
            .ok_or_else(|| tutor_engine::voice::VoiceError::Synth {
                voice: self.name(),
                message: format!("no recording of {sentence:?}"),
            })
    }
}

/// A WAV file as 16 kHz mono samples (sox converts it).
fn samples_16k(wav: &Path) -> Vec<f32> {
    let raw = wav.with_extension("raw");
    tool(
        Command::new("sox")
            .arg(wav)
            .args([
                "-t", "raw", "-e", "signed", "-b", "16", "-r", "16000", "-c", "1",
            ])
            .arg(&raw),
        "sox raw",
    );
    std::fs::read(&raw)
        .unwrap()
        .chunks_exact(2)
        .map(|b| i16::from_le_bytes([b[0], b[1]]) as f32 / 32768.0)
        .collect()
}

/// What one live turn over the voice gave: the transcript, when the user's
/// voice was first heard (s from the listen's start), and how much of the
/// tutor's voice was played.
struct OverVoice {
    text: String,
    heard_at: Option<f64>,
    played_s: f64,
    /// The user's voice cut the tutor's.
    cut: bool,
}

/// The live path: the tutor speaks (the real `Speaker`, to a FAKE sink that
/// plays in real time) while the real ear listens on a FAKE microphone in a
/// FAKE room (`--fake-mic`: the user's recording, plus what the speaker
/// plays, `gain_db` loud and `delay_s` late, with reflections). The speaker
/// tells the ear what it plays; the user's voice, once heard, stops it.
fn talk_over_voice(
    user: &Path,
    voice: &RecordedVoice,
    text: &str,
    gain_db: f64,
    delay_s: f64,
    cancel: bool,
) -> OverVoice {
    use tutor_engine::perception::stt_child::{SttChild, SttCommand};
    use tutor_engine::perception::{HearingEvent, SpeechToText};
    use tutor_engine::testing::FakeSink;
    use tutor_engine::voice::Speaker;
    let mut cmd = SttCommand::new(
        &tutor_bin().with_file_name("tutor-stt"),
        &model("ggml-tiny.en.bin"),
        Some((
            &model("silero_vad.onnx"),
            &model("libonnxruntime.so.1.31.1"),
        )),
        2,
    );
    cmd.args.extend([
        "--fake-mic".into(),
        user.display().to_string(),
        "--fake-echo-db".into(),
        gain_db.to_string(),
        "--fake-echo-delay-s".into(),
        delay_s.to_string(),
    ]);
    if !cancel {
        cmd.args.push("--no-echo-cancel".into());
    }
    let mut ear = SttChild::new(cmd);
    ear.start().expect("the ear starts");
    let sink = FakeSink::new().realtime();
    let mut speaker = Speaker::new(
        Box::new(RecordedVoice {
            rate: voice.rate,
            clips: voice.clips.clone(),
        }),
        Box::new(sink.clone()),
    )
    .first_clause(false);
    speaker.tap(ear.voice_tap().expect("the real ear takes the voice"));
    let stop = speaker.stopper();
    speaker.say(text);
    let t0 = std::time::Instant::now();
    let mut heard_at = None;
    let mut cut = false;
    let t = ear
        .listen(None, Some("en"), 20.0, &mut |e| {
            if let HearingEvent::SpeechStart { .. } = e {
                heard_at.get_or_insert(t0.elapsed().as_secs_f64());
                cut |= stop.stop();
            }
        })
        .expect("a turn is heard");
    speaker.wait(std::time::Duration::from_secs(30));
    let h = sink.heard();
    let played_s = h.clips.iter().map(|c| c.len()).sum::<usize>() as f64 / voice.rate as f64;
    OverVoice {
        text: t.text,
        heard_at,
        played_s,
        cut,
    }
}

/// Self-voice rejection on the live path: the user talks over a tutor who
/// is still speaking (its voice at 0 dB and −10 dB, 150 and 40 ms of room
/// delay). With the voice taken out, the user is heard (barge-in) soon after
/// they start, the voice stops, and the transcript holds the user's words
/// (WER within 10 points of clean) and none of the tutor's. The reference
/// run hears the microphone as it is: the tutor's own voice starts the turn
/// before the user says anything.
#[test]
fn the_user_talks_over_the_tutor_live_and_stops_its_voice() {
    let _one = real_model_lock();
    let dir = scratch("barge-in");
    let home = scratch("barge-in-home");
    link_models(&home);
    let said = [
        "Lift both arms above your head and hold them there.",
        "Relax your shoulders and keep breathing slowly.",
        "Now stretch your fingers towards the ceiling.",
    ];
    let mut clips = vec![];
    for (i, s) in said.iter().enumerate() {
        let w = dir.join(format!("tutor{i}.wav"));
        piper(s, &w, &home);
        let n = dir.join(format!("tutor{i}.n.wav"));
        tool(
            Command::new("sox")
                .arg(&w)
                .arg(&n)
                .args(["gain", "-n", "-3"]),
            "sox gain",
        );
        clips.push((s.to_string(), samples_16k(&n)));
    }
    let voice = RecordedVoice {
        rate: 16_000,
        clips,
    };
    let text = said.join(" ");
    let total_s = voice.clips.iter().map(|c| c.1.len()).sum::<usize>() as f64 / 16_000.0;
    // The user starts 3 s into the tutor's 8 or so.
    let onset = 3.0;
    let refs: Vec<String> = sentences().into_iter().skip(4).take(3).collect();
    let mut users = vec![];
    for (i, r) in refs.iter().enumerate() {
        for w in TUTOR_WORDS {
            assert!(!r.to_lowercase().contains(w), "{r:?} has the tutor's {w:?}");
        }
        let c = dir.join(format!("user{i}.wav"));
        speak(r, &c);
        let padded = dir.join(format!("user{i}.live.wav"));
        tool(
            Command::new("sox").arg(&c).arg(&padded).args([
                "gain",
                "-n",
                "-3",
                "rate",
                "16000",
                "pad",
                &onset.to_string(),
                "1.5",
            ]),
            "sox pad",
        );
        users.push(padded);
    }
    let clean_reqs: Vec<Value> = users
        .iter()
        .enumerate()
        .map(|(i, u)| json!({"op": "transcribe", "id": i, "wav": u, "stream": true}))
        .collect();
    let clean: Vec<String> = transcribe_all(&clean_reqs)
        .iter()
        .map(|v| v["text"].as_str().unwrap().to_string())
        .collect();
    let score = |hyp: &[String]| {
        wer(refs
            .iter()
            .map(|s| s.as_str())
            .zip(hyp.iter().map(|s| s.as_str())))
    };
    let clean_wer = score(&clean);
    eprintln!("clean WER {:.1} %: {clean:?}", clean_wer * 100.0);
    let leaked = tutor_words_in;
    let rooms = [(0.0, 0.15), (-10.0, 0.04), (0.0, 0.04)];
    let mut hyp = vec![];
    for (i, (gain, delay)) in rooms.iter().enumerate() {
        let r = talk_over_voice(&users[i], &voice, &text, *gain, *delay, true);
        eprintln!(
            "{gain} dB, {} ms: heard at {:?} s (user from {onset} s), voice played {:.1} of {total_s:.1} s, {:?}",
            delay * 1000.0,
            r.heard_at,
            r.played_s,
            r.text
        );
        let at = r
            .heard_at
            .expect("the user's voice is heard over the tutor's");
        assert!(
            at > onset - 0.2 && at < onset + 1.2,
            "{gain} dB: first heard at {at:.2} s, the user started at {onset} s"
        );
        assert!(
            r.cut && r.played_s < at + 0.5 && r.played_s < total_s - 1.0,
            "{gain} dB: the voice went on ({:.1} s played)",
            r.played_s
        );
        assert!(
            leaked(&r.text).is_empty(),
            "{gain} dB, {delay} s: the tutor's words got in: {:?}",
            r.text
        );
        hyp.push(r.text);
    }
    // A user who waits for the tutor to finish: its own voice, 0 dB loud,
    // never stops it (no false barge-in over 8 s and its pauses).
    let late = dir.join("user-late.wav");
    tool(
        Command::new("sox")
            .arg(dir.join("user0.wav"))
            .arg(&late)
            .args(["gain", "-n", "-3", "rate", "16000", "pad"])
            .arg(format!("{}", total_s + 1.0))
            .arg("1.5"),
        "sox pad",
    );
    let r = talk_over_voice(&late, &voice, &text, 0.0, 0.15, true);
    eprintln!(
        "the user waits: heard at {:?} s (user from {:.1} s), voice played {:.1} of {total_s:.1} s, {:?}",
        r.heard_at,
        total_s + 1.0,
        r.played_s,
        r.text
    );
    assert!(
        r.heard_at.is_some_and(|t| t > total_s + 0.8),
        "the tutor's own voice started a turn at {:?} s",
        r.heard_at
    );
    assert!(
        !r.cut && r.played_s > total_s - 0.1,
        "the voice was cut: {:.1} s",
        r.played_s
    );
    assert!(leaked(&r.text).is_empty(), "{:?}", r.text);
    let w = score(&hyp);
    eprintln!(
        "live over the voice: WER {:.1} % (clean {:.1} %)",
        w * 100.0,
        clean_wer * 100.0
    );
    assert!(
        w <= clean_wer + 0.10,
        "WER {w:.3} against {clean_wer:.3} clean: {hyp:?}"
    );
    // The reference: the microphone heard as it is.
    let r = talk_over_voice(&users[0], &voice, &text, 0.0, 0.15, false);
    eprintln!(
        "heard as it is: first heard at {:?} s, {:?}",
        r.heard_at, r.text
    );
    assert!(
        r.heard_at.is_some_and(|t| t < onset - 0.5) || !leaked(&r.text).is_empty(),
        "the voice as it is does not trouble the ear: the test shows nothing"
    );
}
