//! The engine's side of the `tutor-stt` line protocol (README, "Perception"):
//! start the ear as a child process, write [`Request`]s, read [`Event`]s (the
//! types of the `tutor-stt-protocol` crate, which the child uses too). If the
//! child dies mid-request it is started again and the request resent, so a
//! crash costs a moment, never the user's turn.

use super::{HearingEvent, PerceptionError, SpeechToText, Transcript};
use crate::voice::PlaybackTap;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tutor_stt_protocol::{ErrorCode, Event, Request};

/// How to start the ear.
#[derive(Debug, Clone)]
pub struct SttCommand {
    pub program: PathBuf,
    pub args: Vec<String>,
    /// Where the child's stderr goes (whisper.cpp and ALSA talk there);
    /// `None` discards it. Never the terminal: it would spoil the TUI.
    pub log: Option<PathBuf>,
    pub env: Vec<(String, String)>,
}

impl SttCommand {
    pub fn new(program: &Path, model: &Path, vad: Option<(&Path, &Path)>, threads: u32) -> Self {
        let mut args = vec![
            "--model".into(),
            model.display().to_string(),
            "--threads".into(),
            threads.to_string(),
        ];
        if let Some((vad, ort)) = vad {
            args.extend([
                "--vad".into(),
                vad.display().to_string(),
                "--ort".into(),
                ort.display().to_string(),
            ]);
        }
        SttCommand {
            program: program.into(),
            args,
            log: None,
            env: vec![],
        }
    }
}

struct Running {
    child: Child,
    lines: Receiver<String>,
}

/// The child's stdin, shared by the requests and the voice tap (the
/// speaker's thread writes what it plays while a listen is under way); a
/// restarted child's stdin takes the old one's place.
type Input = Arc<Mutex<Option<ChildStdin>>>;

/// The clip last sent to the ear and when: a restarted ear is sent what is
/// left of it, so it does not hear the voice uncleaned until the next one.
type LastClip = Arc<Mutex<Option<(std::time::Instant, Vec<i16>)>>>;

/// Tells the ear what the loudspeaker plays (see [`PlaybackTap`]), so the
/// tutor's voice is taken out of what the microphone hears. A line that
/// cannot be written (no child, or a dying one) is dropped. The ear reads
/// its input on a thread of its own, so a write waits only for the pipe.
struct EarTap {
    input: Input,
    last: LastClip,
}

fn send_to(input: &Input, req: &Request) {
    if let Some(stdin) = input.lock().expect("ear input").as_mut() {
        if writeln!(stdin, "{}", line(req))
            .and_then(|_| stdin.flush())
            .is_err()
        {
            tracing::debug!("the ear did not take the voice it was sent");
        }
    }
}

impl PlaybackTap for EarTap {
    fn played(&self, audio: &[f32], rate: u32) {
        let a = crate::voice::resample(audio, rate, 16_000);
        let samples: Vec<i16> = a
            .iter()
            .map(|v| (v.clamp(-1.0, 1.0) * 32767.0).round() as i16)
            .collect();
        *self.last.lock().expect("last clip") = Some((std::time::Instant::now(), samples.clone()));
        send_to(&self.input, &Request::Played { samples });
    }
    fn silenced(&self) {
        self.last.lock().expect("last clip").take();
        send_to(&self.input, &Request::Silenced);
    }
}

pub struct SttChild {
    cmd: SttCommand,
    running: Option<Running>,
    input: Input,
    last_clip: LastClip,
    next_id: u64,
    model: String,
    /// Restarts over this child's life.
    pub restarts: usize,
    /// Attempts a request gets before it is given up.
    pub attempts: usize,
    /// How long to wait for the model to load.
    pub ready_timeout: Duration,
}

impl SttChild {
    pub fn new(cmd: SttCommand) -> Self {
        SttChild {
            cmd,
            running: None,
            input: Arc::new(Mutex::new(None)),
            last_clip: Arc::new(Mutex::new(None)),
            next_id: 1,
            model: String::new(),
            restarts: 0,
            attempts: 3,
            ready_timeout: Duration::from_secs(120),
        }
    }

    /// Start the child now (rather than on the first request) so the model
    /// loads while the session warms up.
    pub fn start(&mut self) -> Result<(), PerceptionError> {
        if self.running.is_some() {
            return Ok(());
        }
        let stderr = match &self.cmd.log {
            Some(p) => {
                if let Some(d) = p.parent() {
                    let _ = std::fs::create_dir_all(d);
                }
                let f = std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(p)
                    .map_err(|e| PerceptionError::Child(format!("{}: {e}", p.display())))?;
                Stdio::from(f)
            }
            None => Stdio::null(),
        };
        let mut child = Command::new(&self.cmd.program)
            .args(&self.cmd.args)
            .envs(self.cmd.env.iter().map(|(k, v)| (k, v)))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(stderr)
            .spawn()
            .map_err(|e| {
                PerceptionError::Child(format!(
                    "cannot start {}: {e} (build it with `cargo build -p tutor-stt`)",
                    self.cmd.program.display()
                ))
            })?;
        let stdin = child.stdin.take().expect("piped");
        let stdout = child.stdout.take().expect("piped");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut run = Running { child, lines: rx };
        let first = match run.lines.recv_timeout(self.ready_timeout) {
            Ok(l) => l,
            Err(e) => {
                let _ = run.child.kill();
                let status = run.child.wait().ok();
                return Err(PerceptionError::Child(format!(
                    "{} did not become ready ({}; exit {:?}); see {}",
                    self.cmd.program.display(),
                    if e == RecvTimeoutError::Timeout {
                        "timed out"
                    } else {
                        "it exited"
                    },
                    status.and_then(|s| s.code()),
                    self.cmd
                        .log
                        .as_ref()
                        .map(|p| p.display().to_string())
                        .unwrap_or("its stderr".into())
                )));
            }
        };
        let ev: Event = serde_json::from_str(&first)
            .map_err(|e| PerceptionError::Child(format!("bad first line {first:?}: {e}")))?;
        match ev {
            Event::Ready { model, .. } => {
                self.model = model;
                self.running = Some(run);
                *self.input.lock().expect("ear input") = Some(stdin);
                // Started again while the voice plays: what is left of the
                // clip playing, from now on.
                let left =
                    self.last_clip
                        .lock()
                        .expect("last clip")
                        .as_ref()
                        .and_then(|(at, s)| {
                            let done = (at.elapsed().as_secs_f64() * 16_000.0) as usize;
                            (done < s.len()).then(|| s[done..].to_vec())
                        });
                if let Some(samples) = left {
                    send_to(&self.input, &Request::Played { samples });
                }
                Ok(())
            }
            other => {
                let _ = run.child.kill();
                let _ = run.child.wait();
                Err(PerceptionError::Model(match other {
                    Event::Error { message, .. } => message,
                    _ => first,
                }))
            }
        }
    }

    fn stop(&mut self) {
        if let Some(mut r) = self.running.take() {
            if let Some(mut stdin) = self.input.lock().expect("ear input").take() {
                let _ = writeln!(stdin, "{}", line(&Request::Quit));
            }
            // Give it a moment to leave by itself.
            for _ in 0..20 {
                if let Ok(Some(_)) = r.child.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(25));
            }
            let _ = r.child.kill();
            let _ = r.child.wait();
        }
    }

    /// Send one request (made for its id) and follow its events to the end:
    /// the `final` or `devices` event that answers it. Resent on a fresh
    /// child when the child dies under it.
    fn request(
        &mut self,
        make: &dyn Fn(u64) -> Request,
        on: &mut dyn FnMut(&HearingEvent),
    ) -> Result<Event, PerceptionError> {
        let mut last_err = String::new();
        for attempt in 0..self.attempts {
            if attempt > 0 {
                self.restarts += 1;
                on(&HearingEvent::Restarted {
                    reason: last_err.clone(),
                });
            }
            self.start()?;
            let id = self.next_id;
            self.next_id += 1;
            match self.exchange(&make(id), id, on) {
                Ok(v) => return Ok(v),
                Err(Exchange::Failed(e)) => return Err(e),
                Err(Exchange::Died(why)) => {
                    last_err = why;
                    self.input.lock().expect("ear input").take();
                    if let Some(mut r) = self.running.take() {
                        let _ = r.child.kill();
                        let _ = r.child.wait();
                    }
                }
            }
        }
        Err(PerceptionError::Child(format!(
            "the speech process died {} times in a row; last: {last_err}",
            self.attempts
        )))
    }

    fn exchange(
        &mut self,
        req: &Request,
        id: u64,
        on: &mut dyn FnMut(&HearingEvent),
    ) -> Result<Event, Exchange> {
        let run = self.running.as_mut().expect("started");
        let sent = match self.input.lock().expect("ear input").as_mut() {
            Some(stdin) => writeln!(stdin, "{}", line(req)).and_then(|_| stdin.flush()),
            None => Err(std::io::ErrorKind::BrokenPipe.into()),
        };
        if sent.is_err() {
            return Err(Exchange::Died("its input closed".into()));
        }
        loop {
            let line = match run.lines.recv() {
                Ok(l) => l,
                Err(_) => {
                    let code = run.child.wait().ok().and_then(|s| s.code());
                    return Err(Exchange::Died(format!("it exited (code {code:?})")));
                }
            };
            // A line that is not an event (a stray print) is not ours.
            let ev = match serde_json::from_str::<Event>(&line) {
                Ok(ev) => ev,
                Err(e) => {
                    tracing::debug!(%line, error = %e, "not a speech event; ignored");
                    continue;
                }
            };
            if ev.id().is_some_and(|i| i != id) {
                continue;
            }
            match ev {
                Event::Listening { .. } => on(&HearingEvent::Listening),
                Event::SpeechStart { t, .. } => on(&HearingEvent::SpeechStart { t }),
                Event::Thinking { t, .. } => on(&HearingEvent::Thinking { t }),
                Event::Level { dbfs, .. } => on(&HearingEvent::Level { dbfs }),
                Event::Partial { text, .. } => on(&HearingEvent::Partial { text }),
                Event::Final { .. } | Event::Devices { .. } => return Ok(ev),
                Event::Error { code, message, .. } => {
                    return Err(Exchange::Failed(match code {
                        ErrorCode::NoDevice => PerceptionError::NoDevice(message),
                        ErrorCode::NoSpeech => PerceptionError::NoSpeech(message),
                        ErrorCode::BadAudio | ErrorCode::BadRequest => {
                            let what = match req {
                                Request::Transcribe { wav, .. } => wav.as_str(),
                                _ => "request",
                            };
                            PerceptionError::bad(what, message)
                        }
                        ErrorCode::Device | ErrorCode::Model | ErrorCode::Unknown => {
                            PerceptionError::Model(message)
                        }
                    }));
                }
                Event::Ready { .. } => {}
            }
        }
    }

    pub fn devices(&mut self) -> Result<Vec<String>, PerceptionError> {
        match self.request(&|id| Request::Devices { id }, &mut |_| {})? {
            Event::Devices { devices, .. } => Ok(devices),
            other => Err(unexpected(&other)),
        }
    }
}

/// One request as its line (without the newline).
fn line(req: &Request) -> String {
    serde_json::to_string(req).expect("a request serialises")
}

fn unexpected(ev: &Event) -> PerceptionError {
    PerceptionError::Child(format!("unexpected answer {ev:?}"))
}

enum Exchange {
    Died(String),
    Failed(PerceptionError),
}

fn transcript(ev: Event) -> Result<Transcript, PerceptionError> {
    match ev {
        Event::Final {
            text,
            segments,
            audio_s,
            elapsed_s,
            end_to_final_s,
            final_s,
            ..
        } => Ok(Transcript {
            text,
            segments,
            audio_s,
            elapsed_s,
            end_to_final_s,
            final_s,
        }),
        other => Err(unexpected(&other)),
    }
}

/// A WAV file's path as the child takes it: absolute (the child resolves
/// paths against its own directory), and checked here too, so a bad file is
/// named and refused without a round trip to the child.
fn sendable_wav(wav: &Path) -> Result<String, PerceptionError> {
    let wav = std::path::absolute(wav).map_err(|e| PerceptionError::bad(wav.display(), e))?;
    if !wav.is_file() {
        return Err(PerceptionError::bad(wav.display(), "no such WAV file"));
    }
    tutor_stt_protocol::wav::read_header(&wav)
        .map_err(|e| PerceptionError::bad(wav.display(), e))?;
    Ok(wav.to_string_lossy().into_owned())
}

impl SttChild {
    fn transcribe_file(
        &mut self,
        wav: &Path,
        voice: Option<(&Path, f64)>,
        lang: Option<&str>,
        stream: bool,
        on: &mut dyn FnMut(&HearingEvent),
    ) -> Result<Transcript, PerceptionError> {
        let wav = sendable_wav(wav)?;
        let echo = match voice {
            None => None,
            Some((v, at_s)) => Some(tutor_stt_protocol::Echo {
                wav: sendable_wav(v)?,
                at_s,
            }),
        };
        let lang = lang.map(String::from);
        let ev = self.request(
            &|id| Request::Transcribe {
                id,
                wav: wav.clone(),
                lang: lang.clone(),
                stream,
                echo: echo.clone(),
            },
            on,
        )?;
        transcript(ev)
    }
}

impl SpeechToText for SttChild {
    fn voice_tap(&self) -> Option<Arc<dyn PlaybackTap>> {
        Some(Arc::new(EarTap {
            input: self.input.clone(),
            last: self.last_clip.clone(),
        }))
    }

    fn name(&self) -> String {
        if self.model.is_empty() {
            "whisper".into()
        } else {
            format!("whisper {}", self.model)
        }
    }

    fn transcribe(
        &mut self,
        wav: &Path,
        lang: Option<&str>,
        stream: bool,
        on: &mut dyn FnMut(&HearingEvent),
    ) -> Result<Transcript, PerceptionError> {
        self.transcribe_file(wav, None, lang, stream, on)
    }

    fn transcribe_over_voice(
        &mut self,
        wav: &Path,
        voice: &Path,
        at_s: f64,
        lang: Option<&str>,
        stream: bool,
        on: &mut dyn FnMut(&HearingEvent),
    ) -> Result<Transcript, PerceptionError> {
        if !(at_s.is_finite() && at_s >= 0.0) {
            return Err(PerceptionError::bad(
                voice.display(),
                format!("starts at {at_s} s: expected seconds >= 0"),
            ));
        }
        self.transcribe_file(wav, Some((voice, at_s)), lang, stream, on)
    }

    fn listen(
        &mut self,
        device: Option<&str>,
        lang: Option<&str>,
        max_wait_s: f64,
        on: &mut dyn FnMut(&HearingEvent),
    ) -> Result<Transcript, PerceptionError> {
        let ev = self.request(
            &|id| Request::Listen {
                id,
                device: device.map(String::from),
                lang: lang.map(String::from),
                max_wait_s,
            },
            on,
        )?;
        transcript(ev)
    }
}

impl Drop for SttChild {
    fn drop(&mut self) {
        self.stop();
    }
}
