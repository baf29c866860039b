//! `tutor-stt`: the tutor's ear, in a process of its own (whisper.cpp's ggml
//! and llama.cpp's cannot share one). Reads requests as JSON lines on stdin,
//! writes events as JSON lines on stdout; see `protocol.rs` and README.
//!
//! Usage: tutor-stt --model GGML.bin [--vad silero_vad.onnx --ort libonnxruntime.so] [--threads N] [--full-window]

mod audio;
mod echo;
mod mic;
mod protocol;
mod stream;
mod vad;
mod whisper;

use protocol::{ErrorCode, Event, Request};
use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

struct Args {
    model: PathBuf,
    vad: Option<PathBuf>,
    ort: Option<PathBuf>,
    threads: i32,
    full_window: bool,
    /// Feed WAV files to the endpointer at the speed a microphone delivers
    /// them, so a streamed file's latency is what a live user waits.
    realtime: bool,
    /// Run the final pass only after the whole hangover (the earlier
    /// behaviour), not early with its text reused.
    no_early_final: bool,
}

fn parse_args() -> Result<Args, String> {
    let mut a = std::env::args().skip(1);
    let (mut model, mut vad, mut ort, mut threads) = (None, None, None, 2);
    let mut full_window = false;
    let mut realtime = false;
    let mut no_early_final = false;
    while let Some(k) = a.next() {
        let mut v = || a.next().ok_or_else(|| format!("{k} needs a value"));
        match k.as_str() {
            "--model" => model = Some(PathBuf::from(v()?)),
            "--vad" => vad = Some(PathBuf::from(v()?)),
            "--ort" => ort = Some(PathBuf::from(v()?)),
            "--threads" => threads = v()?.parse().map_err(|_| "--threads needs a number".to_string())?,
            "--full-window" => full_window = true,
            "--realtime" => realtime = true,
            "--no-early-final" => no_early_final = true,
            "-h" | "--help" => {
                return Err("usage: tutor-stt --model GGML.bin [--vad silero_vad.onnx --ort libonnxruntime.so] [--threads N] [--full-window] [--realtime] [--no-early-final]".into())
            }
            other => return Err(format!("unknown argument {other:?} (try --help)")),
        }
    }
    let model = model.ok_or("--model GGML.bin is required")?;
    if vad.is_some() != ort.is_some() {
        return Err("--vad and --ort go together".into());
    }
    Ok(Args {
        model,
        vad,
        ort,
        threads,
        full_window,
        realtime,
        no_early_final,
    })
}

fn emit(ev: Event) {
    let mut out = std::io::stdout().lock();
    let _ = serde_json::to_writer(&mut out, &ev);
    let _ = out.write_all(b"\n");
    let _ = out.flush();
}

fn error(id: Option<u64>, code: ErrorCode, message: impl Into<String>) {
    emit(Event::Error {
        id,
        code,
        message: message.into(),
    });
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("tutor-stt: {e}");
            std::process::exit(2);
        }
    };
    let mut whisper = match whisper::Whisper::load(&args.model, args.threads) {
        Ok(mut w) => {
            w.full_window = args.full_window;
            w
        }
        Err(e) => {
            error(None, ErrorCode::Model, &e);
            eprintln!("tutor-stt: {e}");
            std::process::exit(1);
        }
    };
    let _ort_env;
    let mut vad = match (&args.vad, &args.ort) {
        (Some(v), Some(lib)) => {
            let loaded = ort::init_from(lib)
                .map_err(|e| format!("{}: cannot load ONNX Runtime: {e}", lib.display()))
                .and_then(|b| b.with_name("tutor-stt").build().map_err(|e| e.to_string()))
                .and_then(|env| vad::Vad::load(&env, v).map(|vad| (env, vad)));
            match loaded {
                Ok((env, vad)) => {
                    _ort_env = env;
                    Some(vad)
                }
                Err(e) => {
                    error(None, ErrorCode::Model, &e);
                    eprintln!("tutor-stt: {e}");
                    std::process::exit(1);
                }
            }
        }
        _ => None,
    };
    let name = args
        .model
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    emit(Event::Ready {
        model: name,
        multilingual: whisper.multilingual,
        vad: vad.is_some(),
    });

    for line in std::io::stdin().lock().lines() {
        let Ok(line) = line else { break };
        if line.trim().is_empty() {
            continue;
        }
        let req: Request = match serde_json::from_str(&line) {
            Ok(r) => r,
            Err(e) => {
                error(None, ErrorCode::BadRequest, format!("{e}: {line}"));
                continue;
            }
        };
        crash_hook(&req);
        match req {
            Request::Quit => break,
            Request::Devices { id } => emit(Event::Devices {
                id,
                devices: mic::devices(),
            }),
            Request::Transcribe {
                id,
                wav,
                lang,
                stream,
                echo,
            } => {
                if let Err((code, m)) = transcribe(
                    &mut whisper,
                    vad.as_mut(),
                    id,
                    Recording {
                        wav: &wav,
                        echo: echo.as_ref(),
                    },
                    lang.as_deref(),
                    stream,
                    Pacing {
                        realtime: args.realtime,
                        early: !args.no_early_final,
                    },
                ) {
                    error(Some(id), code, m);
                }
            }
            Request::Listen {
                id,
                device,
                lang,
                max_wait_s,
            } => {
                let Some(vad) = vad.as_mut() else {
                    error(
                        Some(id),
                        ErrorCode::BadRequest,
                        "listening needs --vad and --ort",
                    );
                    continue;
                };
                if let Err((code, m)) = listen(
                    &mut whisper,
                    vad,
                    id,
                    device.as_deref(),
                    lang.as_deref(),
                    max_wait_s,
                    !args.no_early_final,
                ) {
                    error(Some(id), code, m);
                }
            }
        }
    }
}

type Fail = (ErrorCode, String);

/// How a streamed file is heard: in real time or as fast as it goes, and
/// with the final pass started early or after the hangover.
#[derive(Clone, Copy)]
struct Pacing {
    realtime: bool,
    early: bool,
}

/// A WAV file to hear, and the tutor's voice to take out of it first.
struct Recording<'a> {
    wav: &'a str,
    echo: Option<&'a tutor_stt_protocol::Echo>,
}

fn transcribe(
    whisper: &mut whisper::Whisper,
    vad: Option<&mut vad::Vad>,
    id: u64,
    rec: Recording<'_>,
    lang: Option<&str>,
    stream: bool,
    pacing: Pacing,
) -> Result<(), Fail> {
    let started = Instant::now();
    let Recording { wav, echo } = rec;
    let mut pcm = audio::read_wav(std::path::Path::new(wav))
        .map_err(|e| (ErrorCode::BadAudio, e.to_string()))?;
    if let Some(e) = echo {
        let voice = audio::read_wav(std::path::Path::new(&e.wav))
            .map_err(|err| (ErrorCode::BadAudio, format!("echo: {err}")))?;
        if !(e.at_s.is_finite() && e.at_s >= 0.0) {
            return Err((
                ErrorCode::BadRequest,
                format!("echo.at_s is {}, not seconds >= 0", e.at_s),
            ));
        }
        let at = (e.at_s * audio::RATE as f64) as usize;
        // A file is a room of its own: a first pass learns it, the second
        // (its taps learnt) is heard. Live, the taps carry over from one
        // sentence to the next instead.
        let mut ec = echo::EchoCanceller::default();
        ec.cancel(&pcm, &voice, at);
        pcm = ec.cancel(&pcm, &voice, at);
    }
    let model = |e: String| (ErrorCode::Model, e);
    match (vad, stream) {
        (Some(vad), true) => {
            let mut u = stream::Utterances::new(whisper, vad, lang, id, false);
            u.early = pacing.early;
            if pacing.realtime {
                u.paced_from = Some(Instant::now());
            }
            // Blocks of 100 ms, as a microphone delivers them; in real time,
            // each no sooner than its last sample was spoken (a block that
            // falls behind, while a partial is transcribed, goes at once,
            // as from a microphone's buffer).
            for (k, block) in pcm.chunks(1_600).enumerate() {
                if let Some(t0) = u.paced_from {
                    let due = t0 + Duration::from_secs_f64((k + 1) as f64 * 0.1);
                    if let Some(wait) = due.checked_duration_since(Instant::now()) {
                        std::thread::sleep(wait);
                    }
                }
                u.push(block, &mut emit).map_err(model)?;
            }
            u.finish(started, &mut emit).map_err(model)
        }
        (None, true) => Err((
            ErrorCode::BadRequest,
            "streaming needs --vad and --ort".into(),
        )),
        (vad, false) => {
            let speech = match vad {
                Some(v) => stream::has_speech(v, &pcm).map_err(model)?,
                None => true,
            };
            let (text, segments) = if speech {
                whisper.transcribe(&pcm, lang, false).map_err(|e| {
                    if e.contains("English-only") {
                        (ErrorCode::BadRequest, e)
                    } else {
                        (ErrorCode::Model, e)
                    }
                })?
            } else {
                (String::new(), vec![])
            };
            emit(Event::Final {
                id,
                text,
                segments,
                audio_s: pcm.len() as f64 / audio::RATE as f64,
                elapsed_s: started.elapsed().as_secs_f64(),
                end_to_final_s: None,
                final_s: None,
            });
            Ok(())
        }
    }
}

fn listen(
    whisper: &mut whisper::Whisper,
    vad: &mut vad::Vad,
    id: u64,
    device: Option<&str>,
    lang: Option<&str>,
    max_wait_s: f64,
    early: bool,
) -> Result<(), Fail> {
    let capture = mic::open(device).map_err(|e| match e {
        audio::AudioError::NoDevice(m) => (ErrorCode::NoDevice, m),
        other => (ErrorCode::Device, other.to_string()),
    })?;
    let started = Instant::now();
    emit(Event::Listening { id });
    let mut u = stream::Utterances::new(whisper, vad, lang, id, true);
    u.early = early;
    let mut meter = audio::Meter::new(1600);
    while !u.done {
        match capture.rx.recv_timeout(Duration::from_millis(500)) {
            Ok(block) => {
                if let Some(dbfs) = meter.push(&block) {
                    emit(Event::Level { id, dbfs });
                }
                u.push(&block, &mut emit)
                    .map_err(|e| (ErrorCode::Model, e))?
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
            Err(_) => return Err((ErrorCode::Device, "the audio stream stopped".into())),
        }
        if !u.heard_speech && started.elapsed().as_secs_f64() > max_wait_s {
            return Err((ErrorCode::NoSpeech, format!("no speech in {max_wait_s} s")));
        }
    }
    u.finish(started, &mut emit)
        .map_err(|e| (ErrorCode::Model, e))
}

/// Test hook: with `TUTOR_STT_CRASH_ONCE=FILE`, the first process to get a
/// transcription request dies without answering (and leaves FILE so the
/// restarted one does not), to prove the engine restarts the ear and loses
/// no turn.
fn crash_hook(req: &Request) {
    if !matches!(req, Request::Transcribe { .. } | Request::Listen { .. }) {
        return;
    }
    if let Some(flag) = std::env::var_os("TUTOR_STT_CRASH_ONCE") {
        let flag = PathBuf::from(flag);
        if !flag.exists() {
            let _ = std::fs::write(&flag, b"crashed");
            std::process::exit(3);
        }
    }
}
