//! The interaction manager: one reply per user turn, built under the stage
//! state machine, with the working memory and a short history in the prompt.
//!
//! Prompt layout, for the KV cache: the system prompt (static per language and
//! user) comes first, then the history window, and last the one message that
//! changes every turn: working memory, the current stage's instructions, the
//! allowed tools and the user's words. Only that tail is evaluated each turn.

use crate::agent::prompts::{fill, Prompts};
use crate::lang::{self, Lang};
use facts::{Facts, Slot};
use intent::Intent;

use crate::agent::tools::{Reply, Tool, ToolCall};
use crate::agent::working_memory::{Status, WorkingMemory};
use crate::llm::{Grammar, LanguageModel, LlmError, Message, PromptStats, Role, SampleOpts};
use crate::memory::recall::{MemoryRecall, RecallError, Recollection};
use crate::trainer::{PoseLibrary, PoseOutcome, PoseSpec};
use std::time::Instant;

pub mod facts;
pub mod guard;
pub mod intent;
mod model_turn;
pub mod prompts;
pub mod stage;
pub mod summary;
pub mod tools;
mod words;
pub mod working_memory;

#[derive(Debug, Clone)]
pub struct ManagerConfig {
    /// Messages of history kept in the prompt (user and tutor both count).
    pub history: usize,
    pub max_say_chars: usize,
    pub say_tokens: u32,
    pub temperature: f32,
    /// A fixed session language; detected from the first words when `None`.
    pub lang: Option<Lang>,
    /// Logit bias towards the goal's tool when the model picks a tool.
    pub goal_bias: f32,
    /// Who decides the stage: code from (state, intent), or the model
    /// among the legal tools (the earlier design, kept as the reference).
    pub stages: StageDecider,
    /// Sample an answer only to its first sentence, the one that is kept
    /// (off: the whole `say_tokens`, as before; the reference in benches).
    pub answer_one_sentence: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StageDecider {
    #[default]
    Code,
    Model,
}

impl Default for ManagerConfig {
    fn default() -> Self {
        Self {
            history: 10,
            max_say_chars: 120,
            say_tokens: 36,
            temperature: 0.3,
            lang: None,
            goal_bias: 1.0,
            stages: StageDecider::default(),
            answer_one_sentence: true,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ManagerError {
    #[error(transparent)]
    Llm(#[from] LlmError),
    #[error(transparent)]
    Recall(#[from] RecallError),
    #[error("the session is closed; no more turns")]
    Closed,
}

/// What the runner must do after a turn.
#[derive(Debug, Clone)]
pub enum Effect {
    None,
    Identified(String),
    StartPose(Box<PoseSpec>),
    Closed,
}

#[derive(Debug, Clone)]
pub struct TurnResult {
    pub reply: Reply,
    /// What the user wanted, as code read it.
    pub intent: Intent,
    pub legal: Vec<Tool>,
    pub refusals: Vec<String>,
    /// Prompt accounting of the attempt that was used; `evaluated` sums all attempts.
    pub prompt: PromptStats,
    pub latency_ms: f64,
    pub first_sentence_ms: Option<f64>,
    pub effect: Effect,
}

pub struct Manager {
    llm: Box<dyn LanguageModel>,
    prompts: Prompts,
    poses: PoseLibrary,
    recall: Box<dyn MemoryRecall>,
    pub wm: WorkingMemory,
    history: Vec<Message>,
    recollection: Option<Recollection>,
    lang_fixed: bool,
    cfg: ManagerConfig,
    transcript: String,
    turns: usize,
    last_say: Option<String>,
    last_intent: Option<Intent>,
    /// This turn answered a profiling question after the plan and before
    /// the first pose: the plan is given again with it.
    replan: bool,
    /// What the user said where facts are filed, for the after-session reader.
    heard: Vec<facts::reader::Heard>,
}

impl Manager {
    pub fn new(
        llm: Box<dyn LanguageModel>,
        prompts: Prompts,
        poses: PoseLibrary,
        recall: Box<dyn MemoryRecall>,
        cfg: ManagerConfig,
    ) -> Self {
        let mut wm = WorkingMemory::new(cfg.lang.unwrap_or(Lang::En));
        wm.stages_by_code = cfg.stages == StageDecider::Code;
        wm.current_goal = String::new();
        let mut m = Self {
            llm,
            prompts,
            poses,
            recall,
            wm,
            history: Vec::new(),
            recollection: None,
            lang_fixed: cfg.lang.is_some(),
            cfg,
            transcript: String::new(),
            turns: 0,
            last_say: None,
            last_intent: None,
            replan: false,
            heard: Vec::new(),
        };
        m.refresh_goal();
        m
    }

    pub fn llm(&mut self) -> &mut dyn LanguageModel {
        self.llm.as_mut()
    }

    pub fn prompts(&self) -> &Prompts {
        &self.prompts
    }

    pub fn poses(&self) -> &PoseLibrary {
        &self.poses
    }

    pub fn recollection(&self) -> Option<&Recollection> {
        self.recollection.as_ref()
    }

    pub fn transcript(&self) -> &str {
        &self.transcript
    }

    /// The user's lines where facts are filed, with the tutor's words
    /// before each.
    pub fn heard(&self) -> &[facts::reader::Heard] {
        &self.heard
    }

    /// File what the after-session reader finds in the lines the word
    /// lists did not cover ([`facts::reader`]), with `llm` (the session's
    /// model when `None`).
    pub fn read_again(
        &mut self,
        llm: Option<&mut dyn LanguageModel>,
    ) -> Result<facts::reader::ReadReport, crate::llm::LlmError> {
        let llm = match llm {
            Some(l) => l,
            None => self.llm.as_mut(),
        };
        facts::reader::read(llm, &self.heard, &mut self.wm.facts)
    }

    /// A face was recognised: the user is known before they speak.
    pub fn face_seen(&mut self, name: &str) -> Result<bool, ManagerError> {
        if self.wm.user_name.is_some() {
            return Ok(self.wm.known_user);
        }
        self.recollection = self.recall.recall(name)?;
        self.wm.known_user = self.recollection.is_some();
        self.wm.user_name = Some(name.to_string());
        // Greeting a face we know is still the identify stage, with the name forced.
        self.wm.status = Status::NotStarted;
        self.refresh_goal();
        Ok(self.wm.known_user)
    }

    /// Evaluate the system prompt ahead of the first turn, while the robot waits.
    pub fn warm(&mut self) -> Result<PromptStats, ManagerError> {
        let sys = self.system_message();
        Ok(self.llm.prefill(&[sys])?)
    }

    /// Evaluate the next answer's prompt up to the user's words, between
    /// turns, while the tutor speaks and the user answers: with stages by
    /// code the model runs only for answers to questions, so without this
    /// an answer evaluated every turn since the last one (4-8 s measured).
    /// `None` where there is nothing to do (stages by the model, which
    /// evaluate every turn anyway, or a closed session).
    pub fn evaluate_ahead(&mut self) -> Result<Option<PromptStats>, ManagerError> {
        if !self.wm.stages_by_code || self.wm.status == Status::Closed {
            return Ok(None);
        }
        let mut messages = vec![self.system_message()];
        messages.extend(self.history.iter().cloned());
        Ok(Some(self.llm.prefill(&messages)?))
    }

    fn system_message(&self) -> Message {
        let p = self.prompts.lang(self.wm.language);
        let mut text = if self.wm.stages_by_code {
            // Code decides the stage and says the stage's words: the model only
            // answers, so it gets no tool list and no worked examples (whose
            // names and facts it copied into its answers).
            let persona = p.system.lines().next().unwrap_or_default();
            format!("{persona}\n{}", p.phrases.answer_rules)
        } else {
            p.system.clone()
        };
        if let Some(r) = &self.recollection {
            text.push_str("\n\n");
            text.push_str(&fill(&p.phrases.memory_intro, &[("name", &r.user)]));
            text.push('\n');
            text.push_str(&r.facts);
        }
        Message::new(Role::System, text)
    }

    fn next_pose(&self) -> Option<&PoseSpec> {
        self.wm
            .poses_remaining
            .first()
            .and_then(|n| self.poses.get(n).ok())
    }

    /// The stage instructions for the goal, with the session's facts filled in.
    fn stage_text(&self, tool: Tool) -> String {
        let p = self.prompts.lang(self.wm.language);
        let lang = self.wm.language;
        let next = self
            .next_pose()
            .map(|p| p.display.get(lang).to_string())
            .unwrap_or_default();
        let q = (self.wm.profile_questions + 1).to_string();
        fill(
            &p.stages[&tool],
            &[
                ("name", self.wm.user_name.as_deref().unwrap_or("")),
                ("pose", &next),
                ("question", &q),
                (
                    "level",
                    &self
                        .wm
                        .training_level
                        .map(|l| l.to_string())
                        .unwrap_or_default(),
                ),
            ],
        )
    }

    fn refresh_goal(&mut self) {
        self.wm.current_goal = match stage::goal_tool(&self.wm) {
            Some(t) => self.stage_text(t).lines().next().unwrap_or("").to_string(),
            None => match self.wm.status {
                Status::PoseInProgress => {
                    let pose = self.wm.current_pose.clone().unwrap_or_default();
                    format!("coach the {pose} pose")
                }
                _ => String::new(),
            },
        };
    }

    fn turn_message(&self, user_text: &str, tool: Tool) -> Message {
        let p = &self.prompts.lang(self.wm.language).phrases;
        let mut s = format!("[{}]\n", self.wm.render(stage::goal_tool(&self.wm)));
        let text = self.stage_text(tool);
        for l in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
            s.push_str(l);
            s.push('\n');
        }
        s.push_str(&format!(
            "{}: \"{}\"",
            p.user_says,
            user_text.replace('"', "'")
        ));
        Message::new(Role::User, s)
    }

    /// What the user wants from this turn ([`intent::classify_with`]).
    pub fn classify(&self, user_text: &str) -> Intent {
        intent::classify_with(user_text, self.wm.user_name.is_none())
    }

    /// Handle one user utterance; `on_say` receives the utterance as it streams.
    pub fn user_turn(
        &mut self,
        user_text: &str,
        on_say: &mut dyn FnMut(&str),
    ) -> Result<TurnResult, ManagerError> {
        Ok(self
            .turn(user_text, None, None, on_say)?
            .expect("unforced turns fall back instead of refusing"))
    }

    /// A turn whose intent the caller already knows (the runner ends a pose
    /// on a stop or skip before the turn, then asks for what follows).
    pub fn user_turn_as(
        &mut self,
        user_text: &str,
        intent: Intent,
        on_say: &mut dyn FnMut(&str),
    ) -> Result<TurnResult, ManagerError> {
        Ok(self
            .turn(user_text, None, Some(intent), on_say)?
            .expect("unforced turns fall back instead of refusing"))
    }

    /// A turn the operator forces onto `tool`. The stage rules still apply:
    /// a tool that is not legal now, or a call the rules refuse, comes back
    /// as the refusal and changes nothing.
    pub fn forced_turn(
        &mut self,
        tool: Tool,
        on_say: &mut dyn FnMut(&str),
    ) -> Result<Result<TurnResult, stage::Refusal>, ManagerError> {
        if self.wm.status == Status::Closed {
            return Err(ManagerError::Closed);
        }
        if let Some(r) = stage::not_legal(tool, &stage::legal_tools(&self.wm)) {
            return Ok(Err(r));
        }
        let note = fill(
            &self.prompts.lang(self.wm.language).phrases.operator,
            &[("tool", tool.name())],
        );
        self.turn(&note, Some(tool), Some(Intent::Answer), on_say)
    }

    /// File what the user said about themselves before the stage is decided,
    /// so a volunteered fact skips its question.
    fn capture(&mut self, user_text: &str, intent: Intent) {
        use facts::reader::{Heard, Phase};
        let wm = &mut self.wm;
        self.replan = false;
        let phase = match wm.status {
            Status::NotStarted
                if matches!(intent, Intent::Answer | Intent::Name | Intent::Ready) =>
            {
                Some(Phase::Profile)
            }
            Status::FeedbackAsked
            | Status::TrainingStarted
            | Status::PoseInProgress
            | Status::TrainingFinished => Some(Phase::Training),
            _ => None,
        };
        if let Some(phase) = phase {
            self.heard.push(Heard {
                phase,
                tutor: self.last_say.clone(),
                text: user_text.to_string(),
            });
        }
        match wm.status {
            Status::NotStarted
                if matches!(intent, Intent::Answer | Intent::Name | Intent::Ready) =>
            {
                let asked = if wm.greeted { wm.asked } else { None };
                for s in facts::capture(&mut wm.facts, user_text, asked) {
                    if !wm.slots_known.contains(&s) {
                        wm.slots_known.push(s);
                    }
                }
            }
            // A profile answer after the plan and before the first pose
            // ("allora no yoga mai fatto"): the plan came a turn early (a
            // question read as the last answer). Starting a pose on it
            // would put the whole session a turn ahead; the answer is
            // filed and the plan is given again with it.
            Status::TrainingStarted if wm.poses_shown.is_empty() && intent == Intent::Answer => {
                // Only what the user stated: no question is pending, so a
                // bare "alright" answers nothing (the tutor's last words
                // were the plan).
                let before = (
                    wm.facts.current_sports.len(),
                    wm.facts.yoga_experience.len(),
                );
                let filled = facts::capture(&mut wm.facts, user_text, None);
                for s in &filled {
                    if !wm.slots_known.contains(s) {
                        wm.slots_known.push(*s);
                    }
                }
                let after = (
                    wm.facts.current_sports.len(),
                    wm.facts.yoga_experience.len(),
                );
                self.replan = after != before;
            }
            // Questions and requests in these turns state nothing; the
            // clauses beside them may.
            Status::FeedbackAsked => {
                // "No wait, go on, one more won't hurt": the training goes
                // on, so the words beside the go-on answer no feedback
                // question. With no pose left it cannot ("La prossima voglio
                // di nuovo la mezza luna" wishes for next time).
                let goes_on = intent == Intent::Ready && stage::resumable(wm);
                facts::capture_talk(&mut wm.facts, user_text, !goes_on);
                facts::capture_past(&mut wm.facts, user_text);
            }
            Status::TrainingStarted | Status::PoseInProgress | Status::TrainingFinished => {
                facts::capture_talk(&mut wm.facts, user_text, false);
                facts::capture_past(&mut wm.facts, user_text);
            }
            _ => {}
        }
    }

    /// The call for a decided tool, its arguments from code.
    fn call_for(&self, tool: Tool, user_text: &str) -> ToolCall {
        match tool {
            Tool::Identify => ToolCall::Identify {
                name: self
                    .wm
                    .user_name
                    .clone()
                    .or_else(|| intent::extract_name(user_text))
                    .unwrap_or_default(),
            },
            Tool::Profile => ToolCall::Profile,
            Tool::Plan => ToolCall::Plan {
                level: self
                    .recollection
                    .as_ref()
                    .and_then(|r| r.level)
                    .unwrap_or_else(|| facts::level_for(&self.wm.facts)),
            },
            Tool::ShowPose => ToolCall::ShowPose {
                pose: self
                    .wm
                    .poses_remaining
                    .iter()
                    .find(|p| Some(*p) != self.wm.current_pose.as_ref())
                    .cloned()
                    .unwrap_or_default(),
            },
            Tool::Chat => ToolCall::Chat,
            Tool::Feedback => ToolCall::Feedback,
            Tool::Goodbye => ToolCall::Goodbye,
        }
    }

    fn turn(
        &mut self,
        user_text: &str,
        forced: Option<Tool>,
        known_intent: Option<Intent>,
        on_say: &mut dyn FnMut(&str),
    ) -> Result<Result<TurnResult, stage::Refusal>, ManagerError> {
        if !self.wm.stages_by_code {
            return self.turn_model(user_text, forced, on_say);
        }
        self.open_turn(user_text)?;
        let t0 = Instant::now();
        let mut intent = known_intent.unwrap_or_else(|| self.classify(user_text));
        let over = matches!(
            self.wm.status,
            Status::TrainingFinished | Status::TrainingStarted
        ) && self.wm.poses_remaining.is_empty();
        if over && intent == Intent::Ask && intent::asks_if_over(user_text) {
            // "That's it?" after the last pose: the feedback question answers it.
            intent = Intent::Answer;
        }
        if self.wm.status == Status::NotStarted && intent == Intent::Skip {
            // No pose to leave out yet: "la terza la salto sempre" tells, and
            // "skip the questions, let's start" asks to begin.
            intent = if intent::asks_to_start(user_text) {
                Intent::Ready
            } else {
                Intent::Answer
            };
        }
        if self.wm.status == Status::FeedbackAsked
            && intent == Intent::Ready
            && !intent::asks_to_go_on(user_text)
        {
            // "Ok, that was fine" answers the feedback question.
            intent = Intent::Answer;
        }
        self.last_intent = Some(intent);
        let status_before = self.wm.status.clone();
        self.capture(user_text, intent);
        let mut refusals: Vec<String> = Vec::new();
        let tool = match forced {
            Some(t) => t,
            None => match stage::decide(&self.wm, intent).unwrap_or(Tool::Chat) {
                Tool::ShowPose if self.replan => Tool::Plan,
                t => t,
            },
        };
        if !self.wm.greeted
            && self.wm.user_name.is_none()
            && tool == Tool::Chat
            && matches!(intent, Intent::Answer | Intent::Ready | Intent::Skip)
        {
            // An answer that gave no name: the chat asks for it again.
            self.wm.name_asks += 1;
        }
        if intent == Intent::Skip
            && self.wm.status == Status::TrainingStarted
            && !self.wm.poses_remaining.is_empty()
        {
            // "Skip this one" before a pose starts: the upcoming pose is left out.
            let skipped = self.wm.poses_remaining.remove(0);
            self.wm.poses_skipped.push(skipped);
            if self.wm.poses_remaining.is_empty() {
                self.wm.status = Status::TrainingFinished;
            }
        }
        let tool =
            if forced.is_none() && tool == Tool::ShowPose && self.wm.poses_remaining.is_empty() {
                Tool::Feedback
            } else {
                tool
            };
        let mut call = self.call_for(tool, user_text);
        if let Err(r) = stage::check(&self.wm, &call, user_text) {
            if forced.is_some() {
                return Ok(Err(r));
            }
            tracing::info!(refusal = %r, "decided call refused; chatting instead");
            refusals.push(r.to_string());
            call = ToolCall::Chat;
        }
        let message = self.turn_message(user_text, call.tool());
        let mut stats = PromptStats {
            total: 0,
            evaluated: 0,
        };
        let mut first_sentence_ms = None;
        // The model writes words only where code has none: answers to what
        // the user asked. Every stage's own words come from prompts/.
        let answer = if call.tool() == Tool::Chat && intent == Intent::Ask {
            match self
                .memory_answer(user_text)
                .or_else(|| self.identity_answer(user_text))
            {
                Some(a) => Some(a),
                None => {
                    let mut messages = vec![self.system_message()];
                    messages.extend(self.history.iter().cloned());
                    messages.push(message.clone());
                    stats = self.llm.start(&messages)?;
                    Some(self.chat_words(user_text, &call)?)
                }
            }
        } else {
            None
        };
        let say = self.compose(&call, answer.as_deref(), intent, &status_before);
        for (i, piece) in say.split_inclusive(". ").enumerate() {
            on_say(piece);
            if i == 0 {
                first_sentence_ms = Some(t0.elapsed().as_secs_f64() * 1000.0);
            }
        }
        let latency_ms = t0.elapsed().as_secs_f64() * 1000.0;
        let first_sentence_ms = first_sentence_ms.or(Some(latency_ms));
        self.turns += 1;
        let reply = Reply { call, say };
        let effect = self.apply(&reply.call)?;
        self.record(message, user_text, &reply);
        Ok(Ok(TurnResult {
            reply,
            intent,
            legal: stage::legal_tools(&self.wm),
            refusals,
            prompt: stats,
            latency_ms,
            first_sentence_ms,
            effect,
        }))
    }

    /// A finished turn into the history (the turn message exactly as sent, so
    /// the next prompt shares the cached prefix; the reply as JSON, tool first:
    /// the model follows the sequence of stages better than from words alone)
    /// and into the transcript.
    /// A turn starts only while the session is open; the first words that
    /// show a language fix it (both stage deciders).
    fn open_turn(&mut self, user_text: &str) -> Result<(), ManagerError> {
        if self.wm.status == Status::Closed {
            return Err(ManagerError::Closed);
        }
        if !self.lang_fixed {
            if let Some(l) = lang::detect(user_text) {
                self.wm.language = l;
                self.lang_fixed = true;
                self.refresh_goal();
            }
        }
        Ok(())
    }

    fn record(&mut self, message: Message, user_text: &str, reply: &Reply) {
        self.history.push(message);
        self.history
            .push(Message::new(Role::Assistant, reply.to_json()));
        self.trim_history();
        let who = self.wm.user_name.clone().unwrap_or_else(|| "user".into());
        self.transcript
            .push_str(&format!("{who}: {user_text}\ntutor: {}\n", reply.say));
        self.last_say = Some(reply.say.clone());
        self.refresh_goal();
    }

    /// Run a call the state machine allowed: update the working memory.
    fn apply(&mut self, call: &ToolCall) -> Result<Effect, ManagerError> {
        Ok(match call {
            ToolCall::Identify { name } => {
                self.wm.greeted = true;
                if self.wm.user_name.is_none() {
                    self.recollection = self.recall.recall(name)?;
                    self.wm.known_user = self.recollection.is_some();
                    self.wm.user_name = Some(name.clone());
                }
                Effect::Identified(name.clone())
            }
            ToolCall::Profile => {
                // Going on without a name (see `stage::NAME_ASKS`).
                self.wm.greeted = true;
                self.wm.profile_questions += 1;
                Effect::None
            }
            ToolCall::Plan { level } => {
                self.wm.greeted = true;
                self.wm.training_level = Some(*level);
                // Given again before the first pose, the plan keeps out
                // what the user already asked to skip.
                self.wm.poses_remaining = self
                    .poses
                    .level(*level)
                    .iter()
                    .map(|p| p.name.clone())
                    .filter(|p| !self.wm.poses_skipped.contains(p))
                    .collect();
                self.wm.status = Status::TrainingStarted;
                Effect::None
            }
            ToolCall::ShowPose { pose } => {
                let spec = self
                    .poses
                    .get(pose)
                    .expect("checked by the state machine")
                    .clone();
                self.wm.current_pose = Some(spec.name.clone());
                self.wm.status = Status::PoseInProgress;
                Effect::StartPose(Box::new(spec))
            }
            ToolCall::Chat => Effect::None,
            ToolCall::Feedback => {
                self.wm.status = Status::FeedbackAsked;
                Effect::None
            }
            ToolCall::Goodbye => {
                self.wm.status = Status::Closed;
                Effect::Closed
            }
        })
    }

    /// The operator shows a pose again: it is in progress once more.
    pub fn pose_again(&mut self, name: &str) {
        self.wm.current_pose = Some(name.to_string());
        self.wm.status = Status::PoseInProgress;
        self.refresh_goal();
    }

    /// A pose attempt ended (held, timed out, or cut short).
    pub fn pose_finished(&mut self, outcome: &PoseOutcome) {
        let name = outcome.pose.clone();
        self.wm.poses_remaining.retain(|p| *p != name);
        if !self.wm.poses_shown.contains(&name) {
            self.wm.poses_shown.push(name.clone());
        }
        if !outcome.success && !self.wm.poses_failed.contains(&name) {
            self.wm.poses_failed.push(name);
        }
        self.wm.current_pose = None;
        if self.wm.status == Status::PoseInProgress {
            self.wm.status = if self.wm.poses_remaining.is_empty() {
                Status::TrainingFinished
            } else {
                Status::TrainingStarted
            };
        }
        self.refresh_goal();
    }

    /// Drop old messages in one go when the window is exceeded, down to half of
    /// it, so the cached prefix is invalidated every N/2 turns instead of every turn.
    fn trim_history(&mut self) {
        let n = self.cfg.history.max(2);
        if self.history.len() > n {
            let keep = (n / 2).max(2) & !1;
            let drop = self.history.len() - keep;
            self.history.drain(..drop);
        }
    }
}
