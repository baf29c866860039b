//! The interaction manager: one reply per user turn, built under the stage
//! state machine, with the working memory and a short history in the prompt.
//!
//! Prompt layout, for the KV cache: the system prompt (static per language and
//! user) comes first, then the history window, and last the one message that
//! changes every turn: working memory, the current stage's instructions, the
//! allowed tools and the user's words. Only that tail is evaluated each turn.

use crate::lang::{self, Lang};
use crate::llm::{Grammar, LanguageModel, LlmError, Message, PromptStats, Role, SampleOpts};
use crate::prompts::{fill, Prompts};
use crate::recall::{MemoryRecall, RecallError, Recollection};
use crate::stage;
use crate::tools::{Reply, Tool, ToolCall};
use crate::trainer::{PoseLibrary, PoseOutcome, PoseSpec};
use crate::working_memory::{Status, WorkingMemory};
use std::time::Instant;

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

    fn system_message(&self) -> Message {
        let p = self.prompts.lang(self.wm.language);
        let mut text = p.system.clone();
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

    fn turn_message(&self, user_text: &str, legal: &[Tool], refusals: &[String]) -> Message {
        let p = &self.prompts.lang(self.wm.language).phrases;
        let mut s = format!("[{}]\n", self.wm.render());
        if let Some(goal) = stage::goal_tool(&self.wm) {
            let text = self.stage_text(goal);
            for l in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
                s.push_str(l);
                s.push('\n');
            }
        }
        for r in refusals {
            s.push_str(&fill(&p.refused, &[("reason", r)]));
            s.push('\n');
        }
        let names: Vec<&str> = legal.iter().map(|t| t.name()).collect();
        s.push_str(&format!("{}: {}\n", p.allowed, names.join(", ")));
        s.push_str(&format!(
            "{}: \"{}\"",
            p.user_says,
            user_text.replace('"', "'")
        ));
        Message::new(Role::User, s)
    }

    /// Handle one user utterance; `on_say` receives the utterance as it streams.
    pub fn user_turn(
        &mut self,
        user_text: &str,
        on_say: &mut dyn FnMut(&str),
    ) -> Result<TurnResult, ManagerError> {
        Ok(self
            .turn(user_text, None, on_say)?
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
        self.turn(&note, Some(tool), on_say)
    }

    fn turn(
        &mut self,
        user_text: &str,
        forced: Option<Tool>,
        on_say: &mut dyn FnMut(&str),
    ) -> Result<Result<TurnResult, stage::Refusal>, ManagerError> {
        if self.wm.status == Status::Closed {
            return Err(ManagerError::Closed);
        }
        let t0 = Instant::now();
        if !self.lang_fixed {
            if let Some(l) = lang::detect(user_text) {
                self.wm.language = l;
                self.lang_fixed = true;
                self.refresh_goal();
            }
        }
        let mut legal = match forced {
            Some(t) => vec![t],
            None => stage::legal_tools(&self.wm),
        };
        let mut refusals: Vec<String> = Vec::new();
        let mut evaluated = 0;
        let mut chosen: Option<(ToolCall, PromptStats)> = None;
        // The message of the last attempt is the one the history keeps.
        let mut sent = None;
        for _attempt in 0..2 {
            if legal.is_empty() {
                break;
            }
            let message = self.turn_message(user_text, &legal, &refusals);
            let mut messages = vec![self.system_message()];
            messages.extend(self.history.iter().cloned());
            messages.push(message.clone());
            sent = Some(message);
            let stats = self.llm.start(&messages)?;
            evaluated += stats.evaluated;
            let call = self.choose_call(&legal)?;
            match stage::check(&self.wm, &call, user_text) {
                Ok(()) => {
                    chosen = Some((call, stats));
                    break;
                }
                Err(r) if forced.is_some() => return Ok(Err(r)),
                Err(r) => {
                    tracing::info!(refusal = %r, "tool call refused");
                    legal.retain(|t| *t != call.tool());
                    refusals.push(r.to_string());
                }
            }
        }
        let lang = self.wm.language;
        let mut first_sentence_ms = None;
        let (call, stats, say) = match chosen {
            Some((call, stats)) => {
                let mut said = String::new();
                let say_raw = {
                    let mut sink = |piece: &str| {
                        said.push_str(piece);
                        if first_sentence_ms.is_none() && ends_sentence(&said) {
                            first_sentence_ms = Some(t0.elapsed().as_secs_f64() * 1000.0);
                        }
                        on_say(piece);
                    };
                    let opts = SampleOpts {
                        max_tokens: self.cfg.say_tokens,
                        temperature: self.cfg.temperature,
                        avoid: Some(user_text.to_string()),
                        prefer: Vec::new(),
                    };
                    self.llm.sample(
                        &Grammar::text(self.cfg.max_say_chars, "\""),
                        &opts,
                        &mut sink,
                    )?
                };
                (
                    call,
                    stats,
                    say_raw.trim_end_matches('"').trim().to_string(),
                )
            }
            None => {
                // Every attempt was refused: a safe, always-legal reply from code.
                let say = self.prompts.lang(lang).phrases.fallback.clone();
                on_say(&say);
                (
                    ToolCall::Chat,
                    PromptStats {
                        total: 0,
                        evaluated: 0,
                    },
                    say,
                )
            }
        };
        let latency_ms = t0.elapsed().as_secs_f64() * 1000.0;
        let first_sentence_ms = first_sentence_ms.or(Some(latency_ms));
        let reply = Reply { call, say };
        let effect = self.apply(&reply.call)?;
        // The turn message goes into the history exactly as it was sent, so the
        // next prompt shares the cached prefix up to this reply.
        // Chat is legal in every open state, so the loop ran at least once.
        self.history.push(sent.expect("at least one attempt"));
        // The reply goes in as JSON, tool first: the model follows the sequence of
        // stages better than from the words alone (measured on the shipped scripts).
        self.history
            .push(Message::new(Role::Assistant, reply.to_json()));
        self.trim_history();
        let who = self.wm.user_name.clone().unwrap_or_else(|| "user".into());
        self.transcript
            .push_str(&format!("{who}: {user_text}\ntutor: {}\n", reply.say));
        self.refresh_goal();
        Ok(Ok(TurnResult {
            reply,
            legal: stage::legal_tools(&self.wm),
            refusals,
            prompt: PromptStats {
                total: stats.total,
                evaluated,
            },
            latency_ms,
            first_sentence_ms,
            effect,
        }))
    }

    /// Sample the tool and its arguments on the open reply.
    fn choose_call(&mut self, legal: &[Tool]) -> Result<ToolCall, ManagerError> {
        let llm = self.llm.as_mut();
        llm.push("{\"tool\":\"")?;
        let names: Vec<&str> = legal.iter().map(|t| t.name()).collect();
        let mut opts = SampleOpts::greedy(8);
        if let Some(goal) = stage::goal_tool(&self.wm).filter(|g| legal.contains(g)) {
            opts.prefer
                .push((goal.name().to_string(), self.cfg.goal_bias));
        }
        let picked = llm.sample(&Grammar::one_of(&names, "\""), &opts, &mut |_| {})?;
        let tool = Tool::from_name(picked.trim_end_matches('"'))
            .ok_or_else(|| LlmError::Backend(format!("model chose {picked:?}, not a tool")))?;
        let call = match tool {
            Tool::Identify => match &self.wm.user_name {
                Some(n) => {
                    llm.push(&format!(",\"name\":\"{}\",\"say\":\"", n.replace('"', "")))?;
                    ToolCall::Identify { name: n.clone() }
                }
                None => {
                    llm.push(",\"name\":\"")?;
                    let n = llm.sample(
                        &Grammar::name(30, "\""),
                        &SampleOpts::greedy(12),
                        &mut |_| {},
                    )?;
                    llm.push(",\"say\":\"")?;
                    ToolCall::Identify {
                        name: n.trim_end_matches('"').trim().to_string(),
                    }
                }
            },
            Tool::Plan => {
                llm.push(",\"level\":")?;
                // A returning user's plan starts from the level memory holds.
                let mut opts = SampleOpts::greedy(4);
                if let Some(l) = self.recollection.as_ref().and_then(|r| r.level) {
                    opts.prefer.push((l.to_string(), 2.0));
                }
                let l = llm.sample(&Grammar::one_of(&["1", "2", "3"], ","), &opts, &mut |_| {})?;
                llm.push("\"say\":\"")?;
                ToolCall::Plan {
                    level: l.trim_end_matches(',').parse().unwrap_or(0),
                }
            }
            Tool::ShowPose => {
                llm.push(",\"pose\":\"")?;
                let left: Vec<&str> = self.wm.poses_remaining.iter().map(String::as_str).collect();
                let p = llm.sample(
                    &Grammar::one_of(&left, "\""),
                    &SampleOpts::greedy(12),
                    &mut |_| {},
                )?;
                llm.push(",\"say\":\"")?;
                ToolCall::ShowPose {
                    pose: p.trim_end_matches('"').to_string(),
                }
            }
            other => {
                llm.push(",\"say\":\"")?;
                match other {
                    Tool::Profile => ToolCall::Profile,
                    Tool::Chat => ToolCall::Chat,
                    Tool::Feedback => ToolCall::Feedback,
                    _ => ToolCall::Goodbye,
                }
            }
        };
        Ok(call)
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
                self.wm.profile_questions += 1;
                Effect::None
            }
            ToolCall::Plan { level } => {
                self.wm.training_level = Some(*level);
                self.wm.poses_remaining = self
                    .poses
                    .level(*level)
                    .iter()
                    .map(|p| p.name.clone())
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

/// True once `text` holds a complete sentence (a terminator and a space after it).
fn ends_sentence(text: &str) -> bool {
    text.char_indices()
        .any(|(i, c)| matches!(c, '.' | '!' | '?') && i >= 3 && text[i + 1..].starts_with(' '))
}
