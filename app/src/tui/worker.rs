//! The engine side of the console: the whole session (model, memory, robot,
//! voice) on its own thread. The UI sends [`Command`]s and gets [`ToUi`]
//! messages back, so it never waits on the LLM. A script is replayed at real
//! speed: waits and frames take their time, and the operator's commands are
//! taken between any two frames.

use crate::wiring::home::Home;
use anyhow::{Context, Result};
use serde_json::Value;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tutor_engine::perception::{HearingEvent, PerceptionError, VisualSource};
use tutor_engine::robot::approve::{Approval, ApprovalHandle};
use tutor_engine::session::script::{Event, FrameSource, Script, ScriptLine};
use tutor_engine::session::{IngestTarget, Runner};
use tutor_engine::voice::{PlaybackTap, VoiceStop};
use tutor_engine::SessionEvent;
use tutor_engine::Tool;

/// What the operator asks of the session.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    Say(String),
    Pause,
    Resume,
    SkipPose,
    RepeatPose,
    Force(Tool),
    Mark(String),
    /// What the microphone heard (the mic thread's).
    Heard(Box<tutor_engine::perception::Transcript>),
    /// Approve mode on or off (logged; the gate itself is the handle's).
    ApproveMode(bool),
    End,
}

/// What the session tells the UI.
// Events cross the channel one at a time, a few a second: boxing them would
// only add an allocation each.
#[allow(clippy::large_enum_variant)]
pub enum ToUi {
    /// One of the session's events (the same ones headless mode prints).
    Event(SessionEvent),
    /// A piece of the reply the LLM is writing.
    Piece(String),
    /// The keypoints of the frame just scored (x, y, score).
    Keypoints(Vec<[f64; 3]>),
    /// The words the user said (typed, or the script's), before the turn.
    User(String),
    Approval(ApprovalHandle),
    /// Where the session's log and lines of progress go.
    Status(String),
    /// The microphone is off for good (none, or it stopped): why.
    MicOff(String),
    /// The camera stopped: why.
    CameraOff(String),
    /// A command waits for resume (the session is paused).
    Held,
    ScriptDone,
    /// A memory question's answer (the asker thread's, not the session's).
    Answered(super::asker::Answered),
    Report(Value),
    Failed(String),
}

/// The UI's end of the channel: the engine's messages go in with the keys.
#[derive(Clone)]
pub struct Ui(pub Sender<super::Msg>);

impl Ui {
    pub fn send(&self, m: ToUi) -> Result<(), ()> {
        self.0.send(super::Msg::Engine(m)).map_err(|_| ())
    }
}

/// Everything the engine thread needs to build the session.
pub struct Setup {
    pub home: Home,
    pub engine: crate::wiring::engine::EngineArgs,
    pub senses: crate::wiring::senses::SenseArgs,
    pub body: crate::wiring::body::BodyArgs,
    pub embed: crate::wiring::embed::EmbedArgs,
    pub script: Option<PathBuf>,
    pub ingest: bool,
    /// Seconds between a script's utterances, for the reader.
    pub gap_s: f64,
    /// Live: listen on the microphone (this input device, a part of its name).
    pub mic: Option<Option<String>>,
    /// Live: watch poses through this camera (/dev/videoN), at `camera_fps`.
    pub camera: Option<String>,
    pub camera_fps: f64,
}

/// What the voice plays, on its way to the ear: the speaker is given this
/// before the ear exists (the microphone's thread starts it), and it
/// forwards to the ear once there is one.
#[derive(Clone, Default)]
pub struct EarLink(Arc<Mutex<Option<Arc<dyn PlaybackTap>>>>);

impl PlaybackTap for EarLink {
    fn played(&self, audio: &[f32], rate: u32) {
        if let Some(t) = self.0.lock().expect("ear link").as_ref() {
            t.played(audio, rate);
        }
    }
    fn silenced(&self) {
        if let Some(t) = self.0.lock().expect("ear link").as_ref() {
            t.silenced();
        }
    }
}

/// The microphone on its own thread, one utterance at a time, each sent as
/// [`Command::Heard`]. An ear that takes the tutor's voice out of what it
/// hears listens all the time, and the user's voice over the tutor's stops
/// it (barge-in); any other ear waits while the engine is in a turn or the
/// voice plays. No speech to text or no microphone says so once; the
/// operator types instead.
pub fn spawn_mic(
    setup: &Setup,
    device: Option<String>,
    ui: Ui,
    cmds: Sender<Command>,
    busy: Arc<AtomicBool>,
    voice: (EarLink, Option<VoiceStop>),
) {
    let (home, senses, lang) = (setup.home.clone(), setup.senses.clone(), setup.engine.lang);
    let off = move |ui: &Ui, reason: String| {
        let _ = ui.send(ToUi::MicOff(reason));
    };
    std::thread::Builder::new()
        .name("mic".into())
        .spawn(move || {
            let mut ears = match crate::wiring::senses::ears(&home, &senses, lang) {
                Ok(e) => e,
                Err(e) => return off(&ui, format!("no speech to text: type instead ({e:#})")),
            };
            let code = lang.map(|l| l.code());
            let (link, stop) = voice;
            // Only where the ear hears what the speaker plays: a robot that
            // speaks for itself is not heard by the ear's canceller.
            let over_voice = match ears.voice_tap() {
                Some(tap) if stop.is_some() => {
                    *link.0.lock().expect("ear link") = Some(tap);
                    true
                }
                _ => false,
            };
            loop {
                if busy.load(Ordering::SeqCst) && !over_voice {
                    std::thread::sleep(Duration::from_millis(100));
                    continue;
                }
                let r = ears.listen(device.as_deref(), code, 8.0, &mut |e| {
                    if let (HearingEvent::SpeechStart { .. }, Some(s)) = (e, &stop) {
                        if over_voice && s.stop() {
                            let _ = ui.send(ToUi::Status(
                                "the user talked over the tutor: its voice stopped".into(),
                            ));
                        }
                    }
                    let _ = ui.send(ToUi::Event(tutor_engine::session::hearing_event(e, 0)));
                });
                match r {
                    Ok(t) => {
                        if cmds.send(Command::Heard(Box::new(t))).is_err() {
                            return;
                        }
                    }
                    Err(PerceptionError::NoSpeech(_)) => {}
                    Err(PerceptionError::NoDevice(why)) => {
                        return off(&ui, format!("no microphone: type instead ({why})"))
                    }
                    Err(e) => {
                        return off(&ui, format!("the microphone stopped: type instead ({e})"))
                    }
                }
            }
        })
        .expect("spawn the microphone thread");
}

pub fn spawn(
    setup: Setup,
    tx: Ui,
    rx: Receiver<Command>,
    cmds: Sender<Command>,
) -> std::thread::JoinHandle<()> {
    std::thread::Builder::new()
        .name("engine".into())
        .spawn(move || {
            // A panic here must reach the operator as a failure, not freeze
            // the screen (every finished turn is already on disk).
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                run(setup, &tx, rx, cmds)
            }));
            let done = match r {
                Ok(Ok(report)) => ToUi::Report(report),
                Ok(Err(e)) => {
                    tracing::error!("session failed: {e:#}");
                    ToUi::Failed(format!("{e:#}"))
                }
                Err(p) => {
                    let what = p
                        .downcast_ref::<String>()
                        .cloned()
                        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_else(|| "a panic".into());
                    ToUi::Failed(format!("the engine panicked: {what}"))
                }
            };
            let _ = tx.send(done);
        })
        .expect("spawn the engine thread")
}

fn run(setup: Setup, tx: &Ui, rx: Receiver<Command>, cmds: Sender<Command>) -> Result<Value> {
    let send = |m: ToUi| {
        let _ = tx.send(m);
    };
    send(ToUi::Status("loading the model…".into()));
    let llm = crate::wiring::engine::load_llm(&setup.home, &setup.engine)?;
    let script = setup.script.as_deref().map(Script::load).transpose()?;
    let ingest = setup.ingest.then(|| {
        let embedder = match crate::wiring::embed::load_embedder(&setup.home, &setup.embed) {
            Ok(e) => Some(e),
            Err(e) => {
                tracing::warn!("the RAG index will not be updated: {e:#}");
                None
            }
        };
        IngestTarget {
            home: setup.home.root.clone(),
            embedder,
        }
    });
    let senses = match (&script, &setup.camera) {
        (Some(s), _) => {
            crate::wiring::senses::for_script(&setup.home, &setup.senses, s, setup.engine.lang)?
        }
        (None, Some(_)) => {
            let (senses, no_faces) = crate::wiring::senses::for_camera(&setup.home, &setup.senses)?;
            if let Some(why) = no_faces {
                send(ToUi::Status(why));
            }
            senses
        }
        (None, None) => Default::default(),
    };
    let (lang, seed) = match &script {
        Some(s) => (s.meta.lang.or(setup.engine.lang), s.meta.memories.clone()),
        None => (setup.engine.lang, None),
    };
    let events = tx.clone();
    let mut emit = move |ev: &SessionEvent| {
        let _ = events.send(ToUi::Event(ev.clone()));
    };
    let runner = crate::wiring::engine::new_runner(
        &setup.home,
        &setup.engine,
        llm,
        ingest,
        lang,
        seed.as_deref(),
        &mut emit,
    )?
    .evaluate_ahead(setup.engine.ahead(true));
    let approvals = tx.clone();
    let runner = crate::wiring::body::equip_with(&setup.home, &setup.body, runner, |r| {
        let (gate, handle) = Approval::new(r);
        let _ = approvals.send(ToUi::Approval(handle));
        Box::new(gate)
    })?;
    let pieces = tx.clone();
    let frames = tx.clone();
    let mut runner = runner
        .with_senses(senses)
        .with_stream(move |p| {
            let _ = pieces.send(ToUi::Piece(p.to_string()));
        })
        .with_frame_hook(move |f| {
            let kp = f.keypoints.iter().map(|k| [k.x, k.y, k.score]).collect();
            let _ = frames.send(ToUi::Keypoints(kp));
        });
    let mut ctl = Control {
        rx,
        tx: tx.clone(),
        paused: false,
        held: VecDeque::new(),
        ended: false,
        paused_total: Duration::ZERO,
        gap: Duration::from_secs_f64(setup.gap_s.max(0.0)),
        busy: Arc::new(AtomicBool::new(false)),
    };
    match &script {
        Some(s) => {
            runner.begin(&s.path.display().to_string(), s.meta.title.as_deref())?;
            for sl in &s.events {
                if ctl.ended || runner.closed() {
                    break;
                }
                ctl.play(&mut runner, sl, &s.path)?;
            }
            send(ToUi::ScriptDone);
        }
        None => {
            runner.begin("console", None)?;
            if let Some(device) = setup.mic.clone() {
                let link = EarLink::default();
                let stop = runner
                    .tap_voice(Arc::new(link.clone()))
                    .then(|| runner.voice_stop())
                    .flatten();
                spawn_mic(
                    &setup,
                    device,
                    tx.clone(),
                    cmds,
                    ctl.busy.clone(),
                    (link, stop),
                );
            }
        }
    }
    // Live, and after a script: typed utterances and commands until the
    // operator ends the session or the tutor says goodbye. A live camera
    // stays open the whole session: faces between poses (who is there
    // before the first word), poses and faces during them.
    let mut camera = setup.camera.clone().filter(|_| script.is_none());
    while !ctl.ended && !runner.closed() {
        let Some(device) = &camera else {
            ctl.wait(&mut runner, Instant::now() + Duration::from_millis(100))?;
            continue;
        };
        let src = VisualSource::Camera {
            device: device.clone(),
            seconds: tutor_engine::trainer::synth::MAX_SYNTH_SECONDS,
            fps: setup.camera_fps,
        };
        let r = runner
            .open_visual(&src)
            .map_err(|e| e.to_string())
            .and_then(|frames| ctl.pace_camera(&mut runner, frames));
        if let Err(e) = r {
            send(ToUi::CameraOff(format!(
                "the camera stopped: type on ({e})"
            )));
            camera = None;
        }
    }
    send(ToUi::Status(
        "writing the memory dataset and ingesting it…".into(),
    ));
    let report = runner.finish()?;
    Ok(serde_json::to_value(report)?)
}

/// Whether a stream of frames goes on after the commands taken while waiting.
enum Flow {
    Go,
    Stop,
}

struct Control {
    rx: Receiver<Command>,
    tx: Ui,
    paused: bool,
    /// Commands that wait for resume (the agent is paused).
    held: VecDeque<Command>,
    ended: bool,
    /// All the time spent paused: paced frames are shifted by it.
    paused_total: Duration,
    gap: Duration,
    /// In a turn: the microphone waits.
    busy: Arc<AtomicBool>,
}

impl Control {
    fn play(&mut self, runner: &mut Runner<'_>, sl: &ScriptLine, path: &Path) -> Result<()> {
        match &sl.event {
            Event::Wait { seconds } => {
                let until = Instant::now() + Duration::from_secs_f64(seconds.max(0.0));
                self.until(runner, until)?;
                runner.handle(sl, path)?;
            }
            Event::Frames(src) if !matches!(src, FrameSource::Visual(_)) => {
                let Some(frames) = runner.frames_for(src, sl.line, path)? else {
                    return Ok(());
                };
                let t0 = frames.first().map(|f| f.t).unwrap_or(0.0);
                let start = Instant::now();
                let paused_before = self.paused_total;
                for f in frames {
                    let due = start
                        + (self.paused_total - paused_before)
                        + Duration::from_secs_f64((f.t - t0).max(0.0));
                    if let Flow::Stop = self.until(runner, due)? {
                        break;
                    }
                    if !runner.observe(f)? {
                        break;
                    }
                }
            }
            Event::Frames(FrameSource::Visual(src)) if runner.active_pose().is_some() => {
                let at = |e: String| anyhow::anyhow!("{}:{}: {e}", path.display(), sl.line);
                let frames = runner.open_visual(src).map_err(|e| at(e.to_string()))?;
                self.pace_pixels(runner, frames).map_err(at)?;
            }
            Event::Say { text, .. } => {
                self.until(runner, Instant::now() + self.gap)?;
                if self.ended {
                    return Ok(());
                }
                let _ = self.tx.send(ToUi::User(text.clone()));
                runner.handle(sl, path)?;
            }
            _ => runner
                .handle(sl, path)
                .with_context(|| format!("{}:{}", path.display(), sl.line))?,
        }
        Ok(())
    }

    /// Frames of pixels at their own pace (a camera's, or a file's at real
    /// speed), commands taken between them, through the pose in progress
    /// until it ends. A frame that cannot be read ends the stream with its
    /// error.
    fn pace_pixels(
        &mut self,
        runner: &mut Runner<'_>,
        frames: tutor_engine::perception::Frames,
    ) -> std::result::Result<(), String> {
        self.pace(runner, frames, false)
    }

    /// The live camera's frames, until the session ends: poses and faces
    /// (a pose that ends does not stop it).
    fn pace_camera(
        &mut self,
        runner: &mut Runner<'_>,
        frames: tutor_engine::perception::Frames,
    ) -> std::result::Result<(), String> {
        self.pace(runner, frames, true)
    }

    fn pace(
        &mut self,
        runner: &mut Runner<'_>,
        frames: tutor_engine::perception::Frames,
        camera: bool,
    ) -> std::result::Result<(), String> {
        let base = runner.clock();
        let start = Instant::now();
        let paused_before = self.paused_total;
        for fr in frames {
            let fr = fr.map_err(|e| e.to_string())?;
            let due = start
                + (self.paused_total - paused_before)
                + Duration::from_secs_f64(fr.t.max(0.0));
            match self.until_with(runner, due, !camera) {
                Ok(Flow::Go) => {}
                Ok(Flow::Stop) => break,
                Err(e) => return Err(format!("{e:#}")),
            }
            if camera && (self.ended || runner.closed()) {
                break;
            }
            let going = if camera {
                runner
                    .camera_frame(&fr.image, base + fr.t)
                    .map_err(|e| e.to_string())?;
                !self.ended && !runner.closed()
            } else {
                runner
                    .see_frame(&fr.image, base + fr.t)
                    .map_err(|e| e.to_string())?
            };
            if !going {
                break;
            }
        }
        Ok(())
    }

    /// Take commands and report the body until `due` (and while paused).
    /// Stop when a command ended the pose or the session.
    fn until(&mut self, runner: &mut Runner<'_>, due: Instant) -> Result<Flow> {
        self.until_with(runner, due, true)
    }

    /// As [`Self::until`]; `pose_stops`: whether a pose that ends stops.
    fn until_with(
        &mut self,
        runner: &mut Runner<'_>,
        mut due: Instant,
        pose_stops: bool,
    ) -> Result<Flow> {
        loop {
            if self.ended {
                return Ok(Flow::Stop);
            }
            let now = Instant::now();
            if now >= due && !self.paused {
                return Ok(Flow::Go);
            }
            let pose_before = runner.active_pose().map(|p| p.name.clone());
            let slice = if self.paused {
                Duration::from_millis(100)
            } else {
                (due - now).min(Duration::from_millis(100))
            };
            let t = Instant::now();
            self.wait(runner, t + slice)?;
            if self.paused {
                let d = t.elapsed();
                self.paused_total += d;
                due += d;
            }
            let pose_after = runner.active_pose().map(|p| p.name.clone());
            if pose_stops && pose_before.is_some() && pose_after.is_none() {
                return Ok(Flow::Stop);
            }
        }
    }

    /// Wait for one command until `until`, run it, and report the body.
    fn wait(&mut self, runner: &mut Runner<'_>, until: Instant) -> Result<()> {
        let left = until.saturating_duration_since(Instant::now());
        match self.rx.recv_timeout(left) {
            Ok(cmd) => self.exec(runner, cmd)?,
            Err(RecvTimeoutError::Timeout) => {}
            // The UI is gone: end the session cleanly.
            Err(RecvTimeoutError::Disconnected) => self.ended = true,
        }
        runner.poll_body()?;
        // An ear that cannot take the voice out waits while the tutor talks.
        self.busy.store(runner.speaking(), Ordering::SeqCst);
        Ok(())
    }

    fn exec(&mut self, runner: &mut Runner<'_>, cmd: Command) -> Result<()> {
        match cmd {
            Command::Pause => {
                self.paused = true;
                runner.log_operator("pause")?;
            }
            Command::Resume => {
                self.paused = false;
                runner.log_operator("resume")?;
                while let Some(c) = self.held.pop_front() {
                    self.exec(runner, c)?;
                }
            }
            Command::End => {
                runner.log_operator("end")?;
                self.ended = true;
            }
            Command::Mark(note) => runner.mark(&note)?,
            Command::ApproveMode(on) => {
                runner.log_operator(if on { "approve_on" } else { "approve_off" })?
            }
            c if self.paused => {
                let _ = self.tx.send(ToUi::Held);
                self.held.push_back(c);
            }
            Command::Say(text) => {
                let _ = self.tx.send(ToUi::User(text.clone()));
                let sl = ScriptLine {
                    line: 0,
                    event: Event::Say { text, expect: None },
                };
                self.busy.store(true, Ordering::SeqCst);
                let r = runner.handle(&sl, Path::new("console"));
                self.busy.store(runner.speaking(), Ordering::SeqCst);
                r?;
            }
            Command::Heard(t) => {
                self.busy.store(true, Ordering::SeqCst);
                let r = runner.heard(0, Ok(*t), None, Path::new("microphone"));
                self.busy.store(runner.speaking(), Ordering::SeqCst);
                r?;
            }
            Command::SkipPose => {
                runner.skip_pose()?;
            }
            Command::RepeatPose => {
                runner.repeat_pose()?;
            }
            Command::Force(tool) => {
                self.busy.store(true, Ordering::SeqCst);
                let r = runner.force_stage(tool);
                self.busy.store(runner.speaking(), Ordering::SeqCst);
                r?;
            }
        }
        Ok(())
    }
}
