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

use echo::live::{LiveEcho, VoiceTrack};
use protocol::{ErrorCode, Event, Request};
use std::collections::VecDeque;
use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

struct Args {
    model: PathBuf,
    vad: Option<PathBuf>,
    ort: Option<PathBuf>,
    threads: i32,
    full_window: bool,
    /// The least encoder window a final pass gets, in seconds; `None`: the
    /// model's default.
    window_floor_s: Option<f64>,
    /// Feed WAV files to the endpointer at the speed a microphone delivers
    /// them, so a streamed file's latency is what a live user waits.
    realtime: bool,
    /// Run the final pass only after the whole hangover (the earlier
    /// behaviour), not early with its text reused.
    no_early_final: bool,
    /// Hear the microphone as it is while the voice plays (the reference
    /// run for echo cancellation).
    no_echo_cancel: bool,
    fake_room: Option<mic::FakeRoom>,
}

fn parse_args() -> Result<Args, String> {
    let mut a = std::env::args().skip(1);
    let (mut model, mut vad, mut ort, mut threads) = (None, None, None, 2);
    let mut full_window = false;
    let mut window_floor_s = None;
    let mut realtime = false;
    let mut no_early_final = false;
    let mut no_echo_cancel = false;
    let (mut fake_mic, mut fake_db, mut fake_delay) = (None, 0.0f32, 0.05f64);
    while let Some(k) = a.next() {
        let mut v = || a.next().ok_or_else(|| format!("{k} needs a value"));
        match k.as_str() {
            "--model" => model = Some(PathBuf::from(v()?)),
            "--vad" => vad = Some(PathBuf::from(v()?)),
            "--ort" => ort = Some(PathBuf::from(v()?)),
            "--threads" => threads = v()?.parse().map_err(|_| "--threads needs a number".to_string())?,
            "--full-window" => full_window = true,
            "--window-floor-s" => {
                window_floor_s = Some(
                    v()?.parse()
                        .ok()
                        .filter(|f: &f64| (0.0..=30.0).contains(f))
                        .ok_or("--window-floor-s needs seconds from 0 to 30")?,
                )
            }
            "--realtime" => realtime = true,
            "--no-early-final" => no_early_final = true,
            "--no-echo-cancel" => no_echo_cancel = true,
            "--fake-mic" => fake_mic = Some(PathBuf::from(v()?)),
            "--fake-echo-db" => {
                fake_db = v()?
                    .parse()
                    .ok()
                    .filter(|g: &f32| (-60.0..=20.0).contains(g))
                    .ok_or("--fake-echo-db needs decibels from -60 to 20")?
            }
            "--fake-echo-delay-s" => {
                fake_delay = v()?
                    .parse()
                    .ok()
                    .filter(|d: &f64| (0.0..=echo::MAX_DELAY_S).contains(d))
                    .ok_or(format!(
                        "--fake-echo-delay-s needs seconds from 0 to {}",
                        echo::MAX_DELAY_S
                    ))?
            }
            "-h" | "--help" => {
                return Err("usage: tutor-stt --model GGML.bin [--vad silero_vad.onnx --ort libonnxruntime.so] [--threads N] [--full-window] [--window-floor-s S] [--realtime] [--no-early-final] [--no-echo-cancel] [--fake-mic USER.wav [--fake-echo-db DB] [--fake-echo-delay-s S]]".into())
            }
            other => return Err(format!("unknown argument {other:?} (try --help)")),
        }
    }
    let model = model.ok_or("--model GGML.bin is required")?;
    if vad.is_some() != ort.is_some() {
        return Err("--vad and --ort go together".into());
    }
    let fake_room = match fake_mic {
        Some(p) => {
            let user = audio::read_wav(&p).map_err(|e| format!("--fake-mic: {e}"))?;
            Some(mic::FakeRoom::new(user, fake_db, fake_delay))
        }
        None => None,
    };
    Ok(Args {
        model,
        vad,
        ort,
        threads,
        full_window,
        window_floor_s,
        realtime,
        no_early_final,
        no_echo_cancel,
        fake_room,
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
    let mut args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("tutor-stt: {e}");
            std::process::exit(2);
        }
    };
    let mut whisper = match whisper::Whisper::load(&args.model, args.threads) {
        Ok(mut w) => {
            w.full_window = args.full_window;
            if let Some(f) = args.window_floor_s {
                w.window_floor_s = f;
            }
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

    let track = Arc::new(Mutex::new(VoiceTrack::default()));
    let requests = read_requests(track.clone());
    let mut ear = Ear {
        requests,
        held: VecDeque::new(),
        track,
        echo: {
            let mut e = LiveEcho::default();
            e.enabled = !args.no_echo_cancel;
            e
        },
        fake_room: args.fake_room.take().map(Arc::new),
        mic: None,
        quit: false,
    };
    while let Some(got) = ear.next() {
        let req = match got {
            Ok(r) => r,
            Err(e) => {
                error(None, ErrorCode::BadRequest, e);
                continue;
            }
        };
        crash_hook(&req);
        match req {
            Request::Quit => break,
            // Taken by the reader as they came.
            Request::Played { .. } | Request::Silenced => {}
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
                    &mut ear,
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
                if ear.quit {
                    break;
                }
            }
        }
    }
}

/// A request line as it came, or why it could not be read.
type Got = Result<Request, String>;

/// Requests are read on a thread of their own, so the voice's samples come
/// in while the ear listens; they go straight onto the track, stamped with
/// the moment they came (when the loudspeaker got them).
fn read_requests(track: Arc<Mutex<VoiceTrack>>) -> Receiver<Got> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::stdin().lock().lines() {
            let Ok(line) = line else { break };
            if line.trim().is_empty() {
                continue;
            }
            // Stamped with the track held, and put on it before it is let
            // go: a clip stamped before it is on the track (a sentence's
            // samples take milliseconds to parse, more when the thread is
            // put off on busy cores) would be missing from the reference
            // of a microphone block matched in between.
            let mut held = track.lock().expect("voice track");
            let at = Instant::now();
            let got = serde_json::from_str::<Request>(&line).map_err(|e| {
                let shown: String = line.chars().take(200).collect();
                format!("{e}: {shown}")
            });
            match got {
                Ok(Request::Played { samples }) => {
                    let pcm = samples.iter().map(|&s| s as f32 / 32768.0).collect();
                    held.played(at, pcm);
                }
                Ok(Request::Silenced) => held.silenced(at),
                other => {
                    drop(held);
                    if tx.send(other).is_err() {
                        break;
                    }
                }
            }
        }
    });
    rx
}

/// What the ear keeps between requests: the voice played, the room it
/// learnt, the microphone (kept open between listens, so the canceller
/// follows one unbroken stream), and requests that came while it listened.
struct Ear {
    requests: Receiver<Got>,
    held: VecDeque<Got>,
    track: Arc<Mutex<VoiceTrack>>,
    echo: LiveEcho,
    fake_room: Option<Arc<mic::FakeRoom>>,
    mic: Option<OpenMic>,
    /// `quit` came while listening.
    quit: bool,
}

/// A microphone left open after a listen, and since when no one listened.
struct OpenMic {
    device: Option<String>,
    capture: mic::Capture,
    idle_since: Instant,
}

/// A microphone nobody listens to for this long is closed.
const MIC_IDLE: Duration = Duration::from_secs(30);

impl Ear {
    /// The next request. While waiting, what the open microphone hears
    /// goes through the canceller (and nowhere else), so it keeps up with
    /// the voice between listens.
    fn next(&mut self) -> Option<Got> {
        if let Some(g) = self.held.pop_front() {
            return Some(g);
        }
        loop {
            match self.requests.recv_timeout(Duration::from_millis(100)) {
                Ok(g) => return Some(g),
                Err(RecvTimeoutError::Timeout) => self.keep_up(),
                Err(RecvTimeoutError::Disconnected) => return None,
            }
        }
    }

    /// Blocks heard while nobody listened: through the canceller, then
    /// dropped. A microphone idle for [`MIC_IDLE`] is closed.
    fn keep_up(&mut self) {
        let Some(m) = self.mic.as_mut() else { return };
        while let Ok((at, block)) = m.capture.rx.try_recv() {
            let played = self
                .track
                .lock()
                .expect("voice track")
                .span(at, block.len());
            self.echo.push(&block, &played);
        }
        if m.idle_since.elapsed() > MIC_IDLE {
            self.mic = None;
        }
    }

    /// The microphone for a listen: the one still open when it is the same
    /// device, else a new one (and a new stream for the canceller).
    fn open_mic(&mut self, device: Option<&str>) -> Result<OpenMic, Fail> {
        self.keep_up();
        if let Some(m) = self.mic.take() {
            if m.device.as_deref() == device {
                return Ok(m);
            }
        }
        let capture = match &self.fake_room {
            Some(room) => mic::open_fake(room.clone(), self.track.clone()),
            None => mic::open(device).map_err(|e| match e {
                audio::AudioError::NoDevice(m) => (ErrorCode::NoDevice, m),
                other => (ErrorCode::Device, other.to_string()),
            })?,
        };
        self.echo.reopen();
        Ok(OpenMic {
            device: device.map(String::from),
            capture,
            idle_since: Instant::now(),
        })
    }

    /// Between two blocks of a listen: a quit ends it; anything else waits
    /// for its end (the engine asks one thing at a time, so this is rare).
    fn check(&mut self) {
        loop {
            match self.requests.try_recv() {
                Ok(Ok(Request::Quit)) | Err(TryRecvError::Disconnected) => {
                    self.quit = true;
                    return;
                }
                Ok(got) => self.held.push_back(got),
                Err(TryRecvError::Empty) => return,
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

#[allow(clippy::too_many_arguments)]
fn listen(
    ear: &mut Ear,
    whisper: &mut whisper::Whisper,
    vad: &mut vad::Vad,
    id: u64,
    device: Option<&str>,
    lang: Option<&str>,
    max_wait_s: f64,
    early: bool,
) -> Result<(), Fail> {
    let mut mic = ear.open_mic(device)?;
    let started = Instant::now();
    emit(Event::Listening { id });
    let mut u = stream::Utterances::new(whisper, vad, lang, id, true);
    u.early = early;
    let mut meter = audio::Meter::new(1600);
    let r = loop {
        if u.done {
            break Ok(());
        }
        ear.check();
        if ear.quit {
            break Err((ErrorCode::NoSpeech, "the ear was told to quit".into()));
        }
        match mic.capture.rx.recv_timeout(Duration::from_millis(100)) {
            Ok((at, block)) => {
                if let Some(dbfs) = meter.push(&block) {
                    emit(Event::Level { id, dbfs });
                }
                // What the loudspeaker played over the same span, taken
                // out before the endpointer hears it.
                let played = ear.track.lock().expect("voice track").span(at, block.len());
                let heard = ear.echo.push(&block, &played);
                if let Err(e) = u.push(&heard, &mut emit) {
                    break Err((ErrorCode::Model, e));
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(_) => {
                // A stream that stopped is not kept.
                return Err((ErrorCode::Device, "the audio stream stopped".into()));
            }
        }
        if !u.heard_speech && started.elapsed().as_secs_f64() > max_wait_s {
            break Err((ErrorCode::NoSpeech, format!("no speech in {max_wait_s} s")));
        }
    };
    mic.idle_since = Instant::now();
    ear.mic = Some(mic);
    r?;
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
