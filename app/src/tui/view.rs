//! The console's view state: everything the screen shows, changed only by
//! the session's messages and the operator's input. Drawing is a pure
//! function of it, so tests feed it events without a terminal or a model.

use super::engine::ToUi;
use serde_json::Value;
use std::collections::VecDeque;
use tutor_engine::trainer::Joint;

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
    pub prompt_tokens: Vec<u64>,
    pub clock: f64,
    pub mic: String,
    /// The microphone's loudness (dBFS), while it listens.
    pub mic_level: Option<f64>,
    /// Wall seconds of the recent frames, for frames per second.
    frame_times: VecDeque<f64>,
    pub fps: f64,
    pub face: Option<(String, bool)>,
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

fn round(v: &Value) -> Option<u64> {
    v.as_f64().map(|f| f.round().max(0.0) as u64)
}

fn text(v: &Value, key: &str) -> String {
    v[key].as_str().unwrap_or("").to_string()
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
            prompt_tokens: Vec::new(),
            clock: 0.0,
            mic: "off (type with t)".into(),
            mic_level: None,
            frame_times: VecDeque::new(),
            fps: 0.0,
            face: None,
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
    pub fn event(&mut self, v: &Value, now: f64) {
        self.now = now;
        if let Some(c) = v["clock"].as_f64() {
            self.clock = c;
        }
        match v["event"].as_str().unwrap_or("") {
            "session_start" => {
                self.phase = Phase::Running;
                self.source = text(v, "script");
                self.title = v["title"].as_str().map(String::from);
                self.model = text(v, "model");
                self.threads = v["threads"].as_u64().unwrap_or(0);
                self.lang = text(v, "lang");
                self.note("warming the model's cache…");
            }
            "warm" => self.notice = None,
            "body" => {
                self.robot = v["robot"]["kind"].as_str().map(|k| {
                    format!("{k} {}", v["robot"]["at"].as_str().unwrap_or(""))
                        .trim()
                        .to_string()
                });
                if self.robot.is_some() {
                    self.link = Some(link_text(&v["robot"]["link"]));
                }
                self.voice = v["voice"].as_str().map(String::from).or_else(|| {
                    v["robot_speaks"]
                        .as_bool()
                        .filter(|b| *b)
                        .map(|_| "the robot's".into())
                });
            }
            "thinking" => self.streaming = Some(String::new()),
            "turn" => self.turn(v),
            "recalled" => {
                let r = &v["recollection"];
                let before = self.recalled.clone();
                self.recalled = r.is_object().then(|| Recalled {
                    user: text(r, "user"),
                    sessions: r["sessions"].as_u64().unwrap_or(0),
                    facts: text(r, "facts"),
                    level: r["level"].as_u64(),
                });
                let what = match &self.recalled {
                    Some(r) => format!("recalled {} ({} sessions)", r.user, r.sessions),
                    None => format!("no memories of {}", text(v, "name")),
                };
                // A face and then the name recall the same person once.
                if before.is_none() || before != self.recalled {
                    self.moment(Kind::Memory, what);
                }
            }
            "face" => {
                let known = v["known"].as_bool().unwrap_or(false);
                match v["name"].as_str() {
                    Some(n) => self.face = Some((n.to_string(), known)),
                    None if v["found"] == true => self.face = Some(("a stranger".into(), false)),
                    None => {}
                }
            }
            "face_enrolled" => {
                let n = text(v, "name");
                self.face = Some((n.clone(), false));
                self.moment(Kind::Memory, format!("face of {n} enrolled"));
            }
            "pose_start" => {
                self.pose = Some(PoseView {
                    name: text(v, "pose"),
                    level: v["level"].as_u64(),
                    errors: vec![None; Joint::ALL.len()],
                    ..Default::default()
                });
                self.say(Who::Tutor, text(v, "utterance"));
                self.moment(Kind::Pose, format!("show {}", text(v, "pose")));
            }
            "frame" => self.frame(v, now),
            "correction" | "cant_see" => {
                if let Some(p) = self.pose.as_mut() {
                    p.corrections += 1;
                }
                self.say(Who::Tutor, text(v, "utterance"));
            }
            "pose_end" => {
                let ok = v["success"].as_bool().unwrap_or(false);
                if let Some(p) = self.pose.as_mut() {
                    p.result = Some(ok);
                }
                self.say(Who::Tutor, text(v, "utterance"));
                let how = match v["time_to_success_s"].as_f64() {
                    Some(t) if ok => format!("held in {t:.1} s"),
                    _ => "not held".into(),
                };
                self.moment(Kind::Pose, format!("{} {how}", text(v, "pose")));
            }
            "pose_skipped" => self.moment(Kind::Operator, format!("skip {}", text(v, "pose"))),
            "pose_repeat" => self.moment(Kind::Operator, format!("repeat {}", text(v, "pose"))),
            "force" => self.moment(Kind::Operator, format!("force {}", text(v, "tool"))),
            "force_refused" => {
                let why = format!("force {} refused: {}", text(v, "tool"), text(v, "reason"));
                self.note(why.clone());
                self.moment(Kind::Refused, why);
            }
            "mark" => {
                let note = text(v, "note");
                self.moment(Kind::Operator, format!("mark {note}").trim().to_string());
            }
            "operator" => {
                let a = text(v, "action");
                self.moment(Kind::Operator, a);
            }
            "held" | "ignored" => self.note(text(v, "reason")),
            "robot" => self.robot_done += 1,
            "robot_refused" | "robot_skipped" => {
                let label = action_label(&v["action"]);
                let why = text(v, "reason");
                self.moment(Kind::Robot, format!("{label}: {why}"));
            }
            "robot_link" => self.link = Some(link_text(&v["link"])),
            "speech" => {
                if v.get("first_audio_ms").is_some() {
                    self.speaking = true;
                } else if v.get("audio_s").is_some() || v.get("error").is_some() {
                    self.speaking = false;
                }
            }
            "listening" => self.mic = "listening".into(),
            "mic_level" => self.mic_level = v["dbfs"].as_f64(),
            "camera_off" | "vision_error" => {
                let why = v["reason"].as_str().or(v["error"].as_str()).unwrap_or("");
                self.note(why.to_string());
                self.moment(Kind::Sense, format!("camera: {why}"));
            }
            "mic_off" => {
                self.mic = "none".into();
                self.mic_level = None;
                self.note(text(v, "reason"));
            }
            "partial" => self.mic = format!("hearing \"{}\"", text(v, "text")),
            "heard" => {
                self.mic = "heard".into();
                self.say(Who::User, text(v, "text"));
            }
            "not_heard" => self.mic = "heard nothing".into(),
            "summary" => {
                self.say(Who::Note, "summary written");
                self.moment(Kind::Memory, "summary written");
            }
            "ingest" => {
                self.say(Who::Note, "ingested into long-term memory");
                self.moment(Kind::Memory, "ingested");
            }
            "summary_error" | "ingest_error" | "hear_error" => {
                let e = format!("{}: {}", text(v, "event"), text(v, "error"));
                self.say(Who::Note, e.clone());
                self.note(e);
            }
            _ => {}
        }
    }

    fn turn(&mut self, v: &Value) {
        self.streaming = None;
        let stage = text(v, "stage");
        let tool = &v["tool"];
        let args: Vec<String> = tool
            .as_object()
            .map(|m| {
                m.iter()
                    .filter(|(k, _)| *k != "tool")
                    .map(|(k, a)| {
                        format!(
                            "{k}={}",
                            a.as_str().map(String::from).unwrap_or(a.to_string())
                        )
                    })
                    .collect()
            })
            .unwrap_or_default();
        let call = if args.is_empty() {
            stage.clone()
        } else {
            format!("{stage}({})", args.join(", "))
        };
        let prev = self.timeline.iter().rev().find(|m| m.kind == Kind::Stage);
        if prev.is_none_or(|m| !m.text.starts_with(&stage)) || !args.is_empty() {
            self.say(Who::Stage, format!("→ {call}"));
        }
        for r in v["refusals"].as_array().into_iter().flatten() {
            self.moment(Kind::Refused, r.as_str().unwrap_or("").to_string());
        }
        self.moment(Kind::Stage, call);
        self.say(Who::Tutor, text(v, "utterance"));
        if let Some(l) = round(&v["latency_ms"]) {
            self.latency_ms.push(l);
        }
        if let Some(p) = v["prompt_tokens"].as_u64() {
            self.prompt_tokens.push(p);
        }
        if v["working_memory"].is_object() {
            self.working_memory = Some(v["working_memory"].clone());
        }
        self.legal = v["legal"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|t| t.as_str().map(String::from))
                    .collect()
            })
            .unwrap_or_default();
    }

    fn frame(&mut self, v: &Value, now: f64) {
        if let Some(t) = v["t"].as_f64() {
            self.clock = t;
        }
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
            .map(|j| v["errors"][j.name()].as_f64())
            .collect();
        p.worst = v["worst_joint"].as_str().map(String::from);
        p.within = v["within"].as_bool().unwrap_or(false);
        p.held_s = v["held_s"].as_f64().unwrap_or(0.0);
        p.elapsed_s = v["elapsed_s"].as_f64().unwrap_or(0.0);
    }

    /// Whether the session still takes commands.
    pub fn live(&self) -> bool {
        matches!(
            self.phase,
            Phase::Running | Phase::ScriptDone | Phase::Loading
        )
    }
}

fn link_text(l: &Value) -> String {
    match l["state"].as_str() {
        Some("retrying") => format!(
            "retrying (try {}, {} ms): {}",
            l["attempt"],
            l["retry_in_ms"],
            text(l, "error")
        ),
        Some(s) => s.to_string(),
        None => "connecting".into(),
    }
}

fn action_label(a: &Value) -> String {
    match a["action"].as_str() {
        Some("expression") => format!("expression {}", text(a, "expression")),
        Some("show_pose") => format!("show pose {}", text(a, "pose")),
        Some(other) => other.replace('_', " "),
        None => "action".into(),
    }
}
