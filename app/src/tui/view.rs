//! The console's view state: everything the screen shows, changed only by
//! the session's messages and the operator's input. Drawing is a pure
//! function of it, so tests feed it events without a terminal or a model.

use super::worker::ToUi;
use serde_json::Value;
use std::collections::VecDeque;
use tutor_engine::robot::{Action, Expression, LinkState, RobotReport};
use tutor_engine::session::event::FaceSeen;
use tutor_engine::trainer::Joint;
use tutor_engine::voice::SpeechEvent;
use tutor_engine::{SessionEvent, ToolCall};

/// Who a transcript line is from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Who {
    User,
    Tutor,
    /// A stage change or a tool call, marked in the transcript.
    Stage,
    /// The session's own notes (summary written, ingest, errors).
    Note,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub who: Who,
    pub text: String,
}

/// What kind of moment a timeline row is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Stage,
    Refused,
    Pose,
    Operator,
    Robot,
    /// The camera or the microphone.
    Sense,
    Memory,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Moment {
    /// The session clock, seconds.
    pub clock: f64,
    pub kind: Kind,
    pub text: String,
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct PoseView {
    pub name: String,
    pub level: Option<u64>,
    /// Degrees per joint, in [`Joint::ALL`] order; `None` when not seen.
    pub errors: Vec<Option<f64>>,
    pub worst: Option<String>,
    pub within: bool,
    pub held_s: f64,
    pub elapsed_s: f64,
    pub keypoints: Vec<[f64; 3]>,
    pub corrections: usize,
    /// Held (true) or failed (false) once it ended.
    pub result: Option<bool>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Recalled {
    pub user: String,
    pub sessions: u64,
    pub facts: String,
    pub level: Option<u64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Loading,
    Running,
    ScriptDone,
    Ending,
    Ended,
    Failed,
}

/// A line the operator is typing, and what it is for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Input {
    Say(String),
    Mark(String),
    /// A question to long-term memory (as `tutor ask`).
    Ask(String),
    /// Picking a stage to force.
    Force,
    /// "End the session and quit?"
    ConfirmQuit,
}

/// The trainer's limits, for the pose pane.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    pub tolerance: f64,
    pub hold_s: f64,
    pub time_limit_s: f64,
}

/// The last turn's path from the user's last word to the first sound, as
/// the session reported it: the ear (the endpointer's wait and the final
/// speech pass), the reply's first sentence, the voice's first audio. Typed
/// turns have no ear.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TurnTimes {
    pub ear_ms: Option<f64>,
    /// Of the ear's time, the final transcription pass.
    pub final_pass_ms: Option<f64>,
    pub reply_ms: Option<f64>,
    pub voice_ms: Option<f64>,
    /// Still waiting for this turn's first sound.
    pub open: bool,
}

impl TurnTimes {
    fn begin() -> Self {
        TurnTimes {
            open: true,
            ..Default::default()
        }
    }

    /// What is known so far, in milliseconds.
    pub fn total_ms(&self) -> Option<f64> {
        let parts = [self.ear_ms, self.reply_ms, self.voice_ms];
        parts
            .iter()
            .any(Option::is_some)
            .then(|| parts.iter().flatten().sum())
    }
}

pub struct View {
    pub phase: Phase,
    pub limits: Limits,
    pub source: String,
    pub title: Option<String>,
    pub model: String,
    pub threads: u64,
    pub lang: String,
    pub transcript: Vec<Entry>,
    /// The reply being written, while the LLM writes it.
    pub streaming: Option<String>,
    pub working_memory: Option<Value>,
    pub legal: Vec<String>,
    pub recalled: Option<Recalled>,
    pub pose: Option<PoseView>,
    pub timeline: Vec<Moment>,
    pub latency_ms: Vec<u64>,
    /// Where the last turn's silence went, from the user's last word to
    /// the tutor's first sound: what the operator reads when a turn felt slow.
    pub last_turn: TurnTimes,
    pub prompt_tokens: Vec<u64>,
    pub clock: f64,
    pub mic: String,
    /// The microphone's loudness (dBFS), while it listens.
    pub mic_level: Option<f64>,
    /// Wall seconds of the recent frames, for frames per second.
    frame_times: VecDeque<f64>,
    pub fps: f64,
    pub face: Option<(String, bool)>,
    /// Who the camera sees now and how sure (distance, agreeing looks).
    pub seen: Option<String>,
    pub robot: Option<String>,
    pub link: Option<String>,
    pub robot_done: usize,
    pub voice: Option<String>,
    pub speaking: bool,
    pub paused: bool,
    pub approve: bool,
    pub pending: Vec<String>,
    pub help: bool,
    pub input: Option<Input>,
    /// One line for the operator: the last refusal, what is loading, errors.
    pub notice: Option<String>,
    notice_t: f64,
    /// Wall seconds, as of the last message or tick.
    pub now: f64,
    pub report: Option<Value>,
    /// Transcript lines scrolled back from the end.
    pub scroll: usize,
}

impl View {
    pub fn new(limits: Limits) -> Self {
        View {
            phase: Phase::Loading,
            limits,
            source: String::new(),
            title: None,
            model: String::new(),
            threads: 0,
            lang: String::new(),
            transcript: Vec::new(),
            streaming: None,
            working_memory: None,
            legal: Vec::new(),
            recalled: None,
            pose: None,
            timeline: Vec::new(),
            latency_ms: Vec::new(),
            last_turn: TurnTimes::default(),
            prompt_tokens: Vec::new(),
            clock: 0.0,
            mic: "off (type with t)".into(),
            mic_level: None,
            frame_times: VecDeque::new(),
            fps: 0.0,
            face: None,
            seen: None,
            robot: None,
            link: None,
            robot_done: 0,
            voice: None,
            speaking: false,
            paused: false,
            approve: false,
            pending: Vec::new(),
            help: false,
            input: None,
            notice: None,
            notice_t: 0.0,
            now: 0.0,
            report: None,
            scroll: 0,
        }
    }

    /// A line for the operator's footer; it fades after a while.
    pub fn note(&mut self, s: impl Into<String>) {
        self.notice = Some(s.into());
        self.notice_t = self.now;
    }

    /// Time passes: old notices go (the end of a session's stays).
    pub fn tick(&mut self, now: f64) {
        self.now = now;
        let sticky = matches!(self.phase, Phase::Ended | Phase::Failed | Phase::Loading);
        if !sticky && self.notice.is_some() && now - self.notice_t > 8.0 {
            self.notice = None;
        }
        if self.frame_times.back().is_some_and(|t| now - t > 2.0) {
            self.frame_times.clear();
            self.fps = 0.0;
        }
    }

    fn say(&mut self, who: Who, text: impl Into<String>) {
        let text = text.into();
        if !text.is_empty() {
            self.transcript.push(Entry { who, text });
        }
    }

    /// The answer goes in the transcript, marked as the memory's (the user
    /// never heard it), and on the timeline.
    fn answered(&mut self, a: super::asker::Answered) {
        let secs = a.ms / 1e3;
        let text = match &a.answer {
            Ok(t) => format!("memory ({}, {secs:.1} s): {} → {t}", a.method, a.question),
            Err(e) => format!("memory: {} → no answer: {e}", a.question),
        };
        self.say(Who::Note, text);
        self.moment(Kind::Memory, format!("asked: {}", a.question));
        self.note(match a.answer {
            Ok(_) => "memory answered (in the transcript)".to_string(),
            Err(e) => format!("memory: {e}"),
        });
    }

    fn moment(&mut self, kind: Kind, text: impl Into<String>) {
        self.timeline.push(Moment {
            clock: self.clock,
            kind,
            text: text.into(),
        });
    }

    /// One message from the session; `now` is wall seconds (for rates).
    pub fn apply(&mut self, msg: ToUi, now: f64) {
        self.now = now;
        match msg {
            ToUi::Event(v) => self.event(&v, now),
            ToUi::Piece(p) => self.streaming.get_or_insert_with(String::new).push_str(&p),
            ToUi::Keypoints(k) => {
                if let Some(p) = self.pose.as_mut() {
                    p.keypoints = k;
                }
            }
            ToUi::User(t) => self.say(Who::User, t),
            ToUi::Approval(_) => {}
            ToUi::Status(s) => self.note(s),
            ToUi::MicOff(why) => {
                self.mic = "none".into();
                self.mic_level = None;
                self.note(why);
            }
            ToUi::CameraOff(why) => self.camera_off(&why),
            ToUi::Held => self.note("paused: runs on resume"),
            ToUi::Answered(a) => self.answered(a),
            ToUi::ScriptDone => {
                self.phase = Phase::ScriptDone;
                self.note("the script is done: type to go on (t), or end (e)");
            }
            ToUi::Report(r) => {
                self.phase = Phase::Ended;
                self.note(format!(
                    "session ended: dataset in {}; q quits",
                    r["session_dir"].as_str().unwrap_or("?")
                ));
                self.report = Some(r);
            }
            ToUi::Failed(e) => {
                self.phase = Phase::Failed;
                self.say(Who::Note, format!("the session failed: {e}"));
                self.note(format!("failed: {e} (q quits; see the log)"));
            }
        }
    }

    /// One session event, as headless mode prints it.
    pub fn event(&mut self, ev: &SessionEvent, now: f64) {
        self.now = now;
        if let Some(c) = ev.clock() {
            self.clock = c;
        }
        match ev {
            SessionEvent::SessionStart {
                script,
                title,
                model,
                threads,
                lang,
                ..
            } => {
                self.phase = Phase::Running;
                self.source = script.clone();
                self.title = title.clone();
                self.model = model.clone();
                self.threads = u64::from(*threads);
                self.lang = lang.code().to_string();
                self.note("warming the model's cache…");
            }
            SessionEvent::Warm { .. } => self.notice = None,
            SessionEvent::Body {
                robot,
                voice,
                robot_speaks,
            } => {
                self.robot = robot
                    .as_ref()
                    .map(|r| format!("{} {}", r.kind, r.at).trim().to_string());
                if let Some(r) = robot {
                    self.link = Some(link_text(&r.link));
                }
                self.voice = voice
                    .clone()
                    .or_else(|| robot_speaks.then(|| "the robot's".into()));
            }
            SessionEvent::Thinking { stage, .. } => {
                self.streaming = Some(String::new());
                // A typed turn has no ear: its times start here. A spoken
                // one started them when it was heard.
                if stage.is_none() && !self.last_turn.open {
                    self.last_turn = TurnTimes::begin();
                }
            }
            SessionEvent::Turn { .. } => self.turn(ev),
            SessionEvent::Recalled { name, recollection } => {
                let before = self.recalled.clone();
                self.recalled = recollection.as_ref().map(|r| Recalled {
                    user: r.user.clone(),
                    sessions: r.sessions as u64,
                    facts: r.facts.clone(),
                    level: r.level.map(u64::from),
                });
                let what = match &self.recalled {
                    Some(r) => format!("recalled {} ({} sessions)", r.user, r.sessions),
                    None => format!("no memories of {name}"),
                };
                // A face and then the name recall the same person once.
                if before.is_none() || before != self.recalled {
                    self.moment(Kind::Memory, what);
                }
            }
            SessionEvent::Face { seen, .. } => match seen {
                FaceSeen::Named {
                    name: Some(n),
                    known,
                    ..
                }
                | FaceSeen::Known { name: n, known, .. } => self.face = Some((n.clone(), *known)),
                FaceSeen::Stranger { .. } => self.face = Some(("a stranger".into(), false)),
                FaceSeen::Named { name: None, .. } | FaceSeen::NotFound { .. } => {}
            },
            SessionEvent::Seen {
                who,
                votes,
                of,
                distance,
                ..
            } => {
                self.seen = Some(match (who, distance) {
                    (None, _) => "nobody".into(),
                    (Some(w), Some(d)) => format!("{w} {d:.2} {votes}/{of}"),
                    (Some(w), None) => format!("{w} {votes}/{of}"),
                });
            }
            SessionEvent::FaceChanged { from, to, .. } => {
                let what = format!("someone else in front of the robot: {to} (the user is {from})");
                self.note(what.clone());
                self.moment(Kind::Sense, what);
            }
            SessionEvent::FaceEnrolled { name, .. } => {
                self.face = Some((name.clone(), false));
                self.moment(Kind::Memory, format!("face of {name} enrolled"));
            }
            SessionEvent::PoseStart {
                pose,
                level,
                utterance,
            } => {
                self.pose = Some(PoseView {
                    name: pose.clone(),
                    level: Some(u64::from(*level)),
                    errors: vec![None; Joint::ALL.len()],
                    ..Default::default()
                });
                self.say(Who::Tutor, utterance.clone());
                self.moment(Kind::Pose, format!("show {pose}"));
            }
            SessionEvent::Frame { .. } => self.frame(ev, now),
            SessionEvent::Correction { utterance, .. }
            | SessionEvent::CantSee { utterance, .. } => {
                if let Some(p) = self.pose.as_mut() {
                    p.corrections += 1;
                }
                self.say(Who::Tutor, utterance.clone());
            }
            SessionEvent::PoseEnd {
                pose,
                success,
                time_to_success_s,
                utterance,
                ..
            } => {
                if let Some(p) = self.pose.as_mut() {
                    p.result = Some(*success);
                }
                self.say(Who::Tutor, utterance.clone());
                let how = match time_to_success_s {
                    Some(t) if *success => format!("held in {t:.1} s"),
                    _ => "not held".into(),
                };
                self.moment(Kind::Pose, format!("{pose} {how}"));
            }
            SessionEvent::PoseSkipped { pose, .. } => {
                self.moment(Kind::Operator, format!("skip {pose}"))
            }
            SessionEvent::PoseRepeat { pose, .. } => {
                self.moment(Kind::Operator, format!("repeat {pose}"))
            }
            SessionEvent::Force { tool } => self.moment(Kind::Operator, format!("force {tool}")),
            SessionEvent::ForceRefused { tool, reason } => {
                let why = format!("force {tool} refused: {reason}");
                self.note(why.clone());
                self.moment(Kind::Refused, why);
            }
            SessionEvent::Mark { note, .. } => {
                self.moment(Kind::Operator, format!("mark {note}").trim().to_string());
            }
            SessionEvent::Operator { action, .. } => self.moment(Kind::Operator, action.clone()),
            SessionEvent::Ignored { reason, .. } => self.note(reason.clone()),
            SessionEvent::Robot { .. } => self.robot_done += 1,
            SessionEvent::RobotRefused { report, .. }
            | SessionEvent::RobotSkipped { report, .. } => {
                if let RobotReport::Refused { action, reason, .. }
                | RobotReport::Skipped { action, reason } = report
                {
                    self.moment(Kind::Robot, format!("{}: {reason}", action_label(action)));
                }
            }
            SessionEvent::RobotLink { report, .. } => {
                if let RobotReport::Link { link } = report {
                    self.link = Some(link_text(link));
                }
            }
            SessionEvent::Speech { speech } => {
                self.speaking = matches!(speech, SpeechEvent::Started { .. });
                if let SpeechEvent::Started { first_audio_ms, .. } = speech {
                    // Only a reply's first sound: corrections spoken during a
                    // pose are not a turn's.
                    if self.last_turn.open && self.last_turn.voice_ms.is_none() {
                        self.last_turn.voice_ms = Some(*first_audio_ms);
                    }
                }
            }
            SessionEvent::Listening { .. } => self.mic = "listening".into(),
            SessionEvent::MicLevel { dbfs } => self.mic_level = Some(*dbfs),
            SessionEvent::VisionError { error } => self.camera_off(error),
            SessionEvent::Partial { text, .. } => self.mic = format!("hearing \"{text}\""),
            SessionEvent::Heard {
                text,
                end_to_final_s,
                final_s,
                ..
            } => {
                self.last_turn = TurnTimes::begin();
                self.last_turn.ear_ms = end_to_final_s.map(|s| s * 1000.0);
                self.last_turn.final_pass_ms = final_s.map(|s| s * 1000.0);
                self.mic = "heard".into();
                self.say(Who::User, text.clone());
            }
            SessionEvent::NotHeard { .. } => self.mic = "heard nothing".into(),
            SessionEvent::Summary { .. } => {
                self.say(Who::Note, "summary written");
                self.moment(Kind::Memory, "summary written");
            }
            SessionEvent::Ingest { .. } => {
                self.say(Who::Note, "ingested into long-term memory");
                self.moment(Kind::Memory, "ingested");
            }
            SessionEvent::Reread { filed, error, .. } => match error {
                Some(e) => self.failed("reread_error", e),
                None => self.say(
                    Who::Note,
                    format!("second reader filed {} more facts", filed.len()),
                ),
            },
            SessionEvent::SummaryError { error, .. } => self.failed("summary_error", error),
            SessionEvent::IngestError { error, .. } => self.failed("ingest_error", error),
            SessionEvent::HearError { error, .. } => self.failed("hear_error", error),
            SessionEvent::Vision { .. }
            | SessionEvent::FaceStream { .. }
            | SessionEvent::SpeechStart { .. }
            | SessionEvent::SttRestarted { .. }
            | SessionEvent::FaceNotEnrolled { .. } => {}
        }
    }

    /// An error the operator should see, in the transcript and the footer.
    fn failed(&mut self, what: &str, error: &str) {
        let e = format!("{what}: {error}");
        self.say(Who::Note, e.clone());
        self.note(e);
    }

    fn camera_off(&mut self, why: &str) {
        self.note(why.to_string());
        self.moment(Kind::Sense, format!("camera: {why}"));
    }

    fn turn(&mut self, ev: &SessionEvent) {
        let SessionEvent::Turn {
            stage,
            tool,
            refusals,
            utterance,
            latency_ms,
            first_sentence_ms,
            prompt_tokens,
            working_memory,
            legal,
            ..
        } = ev
        else {
            return;
        };
        self.streaming = None;
        let stage = stage.name().to_string();
        let args: Vec<String> = match tool {
            ToolCall::Identify { name } => vec![format!("name={name}")],
            ToolCall::Plan { level } => vec![format!("level={level}")],
            ToolCall::ShowPose { pose } => vec![format!("pose={pose}")],
            ToolCall::Profile | ToolCall::Chat | ToolCall::Feedback | ToolCall::Goodbye => vec![],
        };
        let call = if args.is_empty() {
            stage.clone()
        } else {
            format!("{stage}({})", args.join(", "))
        };
        let prev = self.timeline.iter().rev().find(|m| m.kind == Kind::Stage);
        if prev.is_none_or(|m| !m.text.starts_with(&stage)) || !args.is_empty() {
            self.say(Who::Stage, format!("→ {call}"));
        }
        for r in refusals {
            self.moment(Kind::Refused, r.clone());
        }
        self.moment(Kind::Stage, call);
        self.say(Who::Tutor, utterance.clone());
        self.latency_ms.push(latency_ms.round().max(0.0) as u64);
        self.last_turn.reply_ms = Some(first_sentence_ms.unwrap_or(*latency_ms));
        // Without a voice nothing more comes for this turn.
        if self.voice.is_none() || self.last_turn.voice_ms.is_some() {
            self.last_turn.open = false;
        }
        self.prompt_tokens.push(*prompt_tokens as u64);
        if working_memory.is_object() {
            self.working_memory = Some(working_memory.clone());
        }
        self.legal = legal.iter().map(|t| t.name().to_string()).collect();
    }

    fn frame(&mut self, ev: &SessionEvent, now: f64) {
        let SessionEvent::Frame {
            t,
            errors,
            worst_joint,
            within,
            held_s,
            elapsed_s,
            ..
        } = ev
        else {
            return;
        };
        self.clock = *t;
        self.frame_times.push_back(now);
        while self.frame_times.front().is_some_and(|t| now - t > 2.0) {
            self.frame_times.pop_front();
        }
        self.fps = match (self.frame_times.front(), self.frame_times.len()) {
            (Some(first), n) if n > 1 && now > *first => (n - 1) as f64 / (now - first),
            _ => 0.0,
        };
        let Some(p) = self.pose.as_mut() else {
            return;
        };
        p.errors = Joint::ALL
            .iter()
            .map(|j| errors.get(j).copied().flatten())
            .collect();
        p.worst = worst_joint.map(|j| j.name().to_string());
        p.within = *within;
        p.held_s = *held_s;
        p.elapsed_s = *elapsed_s;
    }

    /// Whether the session still takes commands.
    pub fn live(&self) -> bool {
        matches!(
            self.phase,
            Phase::Running | Phase::ScriptDone | Phase::Loading
        )
    }
}

fn link_text(l: &LinkState) -> String {
    match l {
        LinkState::Retrying {
            error,
            attempt,
            retry_in_ms,
        } => format!("retrying (try {attempt}, {retry_in_ms} ms): {error}"),
        LinkState::Connected => "connected".into(),
        LinkState::Closed => "closed".into(),
    }
}

fn action_label(a: &Action) -> String {
    match a {
        Action::Expression { expression } => format!("expression {}", expression_name(*expression)),
        Action::ShowPose { pose, .. } => format!("show pose {pose}"),
        Action::Speak { .. } => "speak".into(),
        Action::Look { .. } => "look".into(),
        Action::Rest { .. } => "rest".into(),
        Action::Gesture { name } => format!("gesture {name}"),
    }
}

/// The expression's name as the robot's events spell it.
fn expression_name(e: Expression) -> String {
    serde_json::to_value(e)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_default()
}
