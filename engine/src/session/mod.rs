//! Headless sessions: a script drives the manager and the trainer, every event
//! goes out as one JSON line, and the memory dataset is written as it happens.

use crate::agent::summary;
use crate::agent::tools::Tool;
use crate::agent::working_memory::Status;
use crate::agent::{Effect, Manager, ManagerError};
use crate::memory::dataset::summary::render;
use crate::memory::dataset::{Dataset, DatasetError};
use crate::session::script::{Event, FrameSource, Script, ScriptError, ScriptLine};
pub use crate::session::timing::{new_session_id, Percentiles};

/// The stages a good tutor may choose for a turn, from the working memory
/// before it and the user's words.
pub type Oracle = fn(&crate::agent::working_memory::WorkingMemory, &str) -> Vec<Tool>;
use crate::trainer::{Coach, PoseSpec, TrainerConfig};
pub use body::BodyReport;
pub use event::SessionEvent;
pub use poses::PoseResult;
pub use senses::hearing_event;
use std::path::{Path, PathBuf};

mod body;
pub mod event;
mod operator;
mod poses;
pub mod script;
mod senses;
pub mod timing;

#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error(transparent)]
    Script(#[from] ScriptError),
    #[error(transparent)]
    Manager(#[from] ManagerError),
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error("{path}:{line}: {message}")]
    Event {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("trainer: {0}")]
    Trainer(#[from] crate::trainer::TrainerConfigError),
    #[error("cannot copy seed memories from {from}: {source}")]
    Seed {
        from: PathBuf,
        source: std::io::Error,
    },
}

#[derive(Debug, Clone)]
pub struct SessionConfig {
    pub memories: PathBuf,
    pub trainer: TrainerConfig,
    pub summary_attempts: u32,
    /// Read the user's lines again after the session with the model, for
    /// the clauses the word lists did not file ([`crate::agent::facts::reader`]).
    pub second_reader: bool,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct SessionReport {
    pub script: String,
    pub model: String,
    pub turns: usize,
    pub annotated: usize,
    pub matched: usize,
    pub interaction_success: f64,
    /// Turns the stage oracle judged, and those where the tutor's stage was right.
    pub oracle_judged: usize,
    pub oracle_matched: usize,
    pub latency_ms: Percentiles,
    pub first_sentence_ms: Percentiles,
    pub prompt_tokens_evaluated: f64,
    pub prompt_tokens_total: f64,
    pub refusals: usize,
    #[serde(serialize_with = "event::sorted")]
    pub poses: Vec<PoseResult>,
    pub summary_written: bool,
    pub summary_error: Option<String>,
    pub session_dir: String,
    /// The name the tutor identified, and the level it planned.
    pub user: Option<String>,
    pub level: Option<u8>,
    /// The `ingest` or `ingest_error` event, when the session was ingested.
    #[serde(serialize_with = "event::sorted")]
    pub ingest: Option<SessionEvent>,
    /// What the robot and the voice did, when the session had them.
    #[serde(serialize_with = "event::sorted")]
    pub body: Option<BodyReport>,
}

/// Why a session with no conversation has no summary: nothing was lost.
pub const NO_CONVERSATION: &str = "no conversation to summarise";

impl SessionReport {
    /// What of the session did not reach long-term memory, if anything: its
    /// summary (the model failed every attempt, or the disk was full) or its
    /// ingest into the graph and the RAG index. The raw files are on disk
    /// either way; a command that ran the session should exit non-zero.
    pub fn memory_failure(&self) -> Option<String> {
        if !self.summary_written {
            match self.summary_error.as_deref() {
                Some(NO_CONVERSATION) | None => {}
                Some(e) => return Some(format!("the summary was not written: {e}")),
            }
        }
        let this = Path::new(&self.session_dir).file_name();
        match &self.ingest {
            // This session's own files refused (a value out of range, a file
            // swapped for a FIFO): nothing of it went in.
            Some(SessionEvent::Ingest { unreadable, .. })
                if unreadable.iter().any(|u| u.contains(&self.session_dir)) =>
            {
                let u = unreadable
                    .iter()
                    .find(|u| u.contains(&self.session_dir))
                    .expect("just found");
                Some(format!(
                    "the session was not ingested into memory: {u} (`tutor memory ingest` takes it in once the cause is fixed)"
                ))
            }
            Some(SessionEvent::Ingest { outcomes, .. }) => outcomes.iter().find_map(|o| match o {
                crate::memory::graph::ingest::Outcome::Failed { session, error, .. }
                    if this.is_some_and(|t| t == session.as_str()) =>
                {
                    Some(format!(
                        "the session was not ingested into memory: {error} (`tutor memory ingest` takes it in once the cause is fixed)"
                    ))
                }
                _ => None,
            }),
            Some(SessionEvent::IngestError { queued: true, .. }) => None,
            Some(SessionEvent::IngestError { error, .. }) => {
                Some(format!(
                    "the session was not ingested into memory: {error} (`tutor memory ingest` takes it in once the cause is fixed)"
                ))
            }
            _ => None,
        }
    }
}

/// Copies the folder `from` (inside the canonical seed tree `root`) to `to`:
/// folders and regular files only. A symlink is copied as the file it points
/// to only when that is a regular file inside `root`, so a seed cannot copy
/// a file from elsewhere into the home; FIFOs, sockets, devices, symlinked
/// folders (which could loop) and symlinks out of the tree are skipped with
/// a warning, and opening a FIFO would block the session forever.
fn copy_dir(root: &Path, from: &Path, to: &Path) -> std::io::Result<()> {
    use std::os::unix::fs::{DirBuilderExt, PermissionsExt};
    // Owner only, like every memory folder.
    std::fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(to)?;
    std::fs::set_permissions(to, std::fs::Permissions::from_mode(0o700))?;
    for e in std::fs::read_dir(from)? {
        let e = e?;
        let dest = to.join(e.file_name());
        // The entry's own type: symlinks are not followed here.
        let ft = e.file_type()?;
        if ft.is_dir() {
            copy_dir(root, &e.path(), &dest)?;
        } else if ft.is_file() {
            crate::util::copy_regular(&e.path(), &dest)?;
        } else if ft.is_symlink() {
            match std::fs::canonicalize(e.path()) {
                Ok(t) if t.starts_with(root) && std::fs::metadata(&t)?.is_file() => {
                    crate::util::copy_regular(&t, &dest)?;
                }
                Ok(t) => tracing::warn!(
                    path = %e.path().display(),
                    target = %t.display(),
                    "not seeded: a symlink to a folder, or to something that is not a regular file inside {}",
                    root.display()
                ),
                Err(err) => tracing::warn!(
                    path = %e.path().display(),
                    "not seeded: a symlink that does not resolve ({err})"
                ),
            }
        } else {
            tracing::warn!(path = %e.path().display(), "not seeded: not a regular file");
        }
    }
    Ok(())
}

/// Copy a script's seed memories (users the home does not know yet).
pub fn seed_memories(from: &Path, memories: &Path) -> Result<Vec<String>, SessionError> {
    let err = |source| SessionError::Seed {
        from: from.into(),
        source,
    };
    let mut seeded = Vec::new();
    let root = std::fs::canonicalize(from).map_err(err)?;
    for e in std::fs::read_dir(from).map_err(err)? {
        let e = e.map_err(err)?;
        let dest = memories.join(e.file_name());
        if e.file_type().map_err(err)?.is_dir() && !dest.exists() {
            copy_dir(&root, &e.path(), &dest).map_err(err)?;
            seeded.push(e.file_name().to_string_lossy().into_owned());
        }
    }
    Ok(seeded)
}

struct ActivePose {
    coach: Coach,
    spec: PoseSpec,
}

/// Where a finished session is ingested into long-term memory.
pub struct IngestTarget {
    pub home: PathBuf,
    pub embedder: Option<Box<dyn crate::memory::embed::Embedder>>,
}

fn ingest_dir(
    target: &mut IngestTarget,
    poses: &crate::trainer::PoseLibrary,
    llm: &mut dyn crate::llm::LanguageModel,
    dir: PathBuf,
) -> Result<crate::memory::IngestReport, crate::memory::MemoryError> {
    use crate::memory::{pending, set_pending, Memory};
    // Folders a lost graph server left waiting go first; this one waits too
    // if the server is still away (its memory dataset is already on disk).
    let waiting = pending(&target.home);
    let queue = |e: crate::memory::MemoryError| {
        if e.is_unreachable() {
            if let Err(q) = set_pending(&target.home, Some(&dir)) {
                tracing::warn!("could not queue {} for the next ingest: {q}", dir.display());
            }
        }
        e
    };
    let mut mem = Memory::open(&target.home, target.embedder.as_deref(), poses).map_err(queue)?;
    let mut ex = crate::memory::graph::extract::LlmExtractor { llm };
    let emb: Option<&mut dyn crate::memory::embed::Embedder> = match target.embedder.as_mut() {
        Some(e) => Some(e.as_mut()),
        None => None,
    };
    let mut dirs = waiting.clone();
    if !dirs.contains(&dir) {
        dirs.push(dir.clone());
    }
    // Queued while it is ingested: a kill between the graph's commit and
    // the index's leaves it queued, and the next ingest finishes it (both
    // steps are idempotent), instead of a graph that knows someone the
    // index has never heard of.
    set_pending(&target.home, Some(&dir))?;
    let r = mem
        .ingest(&dirs, &mut ex, emb, &mut |_| {})
        .map_err(queue)?;
    set_pending(&target.home, None)?;
    Ok(r)
}

/// A console's view into a running session (reply pieces, frames).
type Hook<'a, T> = Box<dyn FnMut(&T) + 'a>;

/// Where the runner's events go as they happen (printed, shown, recorded).
pub type Observer<'a> = &'a mut dyn FnMut(&SessionEvent);

pub struct Runner<'a> {
    ingest: Option<IngestTarget>,
    manager: Manager,
    cfg: SessionConfig,
    emit: Observer<'a>,
    dataset: Dataset,
    session_id: String,
    clock: f64,
    pose: Option<ActivePose>,
    poses: Vec<PoseResult>,
    tally: Tally,
    said: Vec<String>,
    oracle: Option<Oracle>,
    ahead: bool,
    source: String,
    last_stage: Option<Tool>,
    senses: crate::perception::Senses,
    sight: senses::Sight,
    body: body::Body,
    on_piece: Option<Hook<'a, str>>,
    on_frame: Option<Hook<'a, crate::trainer::Frame>>,
}

/// Per-turn figures gathered while the session runs.
#[derive(Default)]
struct Tally {
    turns: usize,
    annotated: usize,
    matched: usize,
    judged: usize,
    judged_right: usize,
    refusals: usize,
    lat: Vec<f64>,
    first: Vec<f64>,
    evaluated: Vec<f64>,
    total: Vec<f64>,
}

impl<'a> Runner<'a> {
    pub fn new(
        manager: Manager,
        cfg: SessionConfig,
        emit: Observer<'a>,
    ) -> Result<Self, SessionError> {
        // Before anything is written: a NaN tolerance passes no pose.
        cfg.trainer.check()?;
        let session_id = new_session_id();
        let dataset = Dataset::create(&cfg.memories, &session_id)?;
        Ok(Self {
            ingest: None,
            manager,
            cfg,
            emit,
            dataset,
            session_id,
            clock: 0.0,
            pose: None,
            poses: Vec::new(),
            tally: Tally::default(),
            said: Vec::new(),
            oracle: None,
            ahead: false,
            source: String::new(),
            last_stage: None,
            senses: Default::default(),
            sight: Default::default(),
            body: Default::default(),
            on_piece: None,
            on_frame: None,
        })
    }

    /// Ingest the session into the graph and the RAG index once its summary
    /// is written.
    pub fn ingest_into(mut self, target: IngestTarget) -> Self {
        self.ingest = Some(target);
        self
    }

    /// A failed ingest is reported, never fatal: the dataset is on disk and
    /// `tutor memory ingest` can take it later.
    fn ingest_session(&mut self) -> Result<Option<SessionEvent>, SessionError> {
        let Some(mut target) = self.ingest.take() else {
            return Ok(None);
        };
        let started = std::time::Instant::now();
        // The user's whole folder: earlier sessions that were never ingested
        // (seeded, or whose ingest failed) go in too, in order; ingested ones are
        // skipped as unchanged.
        let dir = self
            .dataset
            .dir()
            .parent()
            .unwrap_or(self.dataset.dir())
            .to_path_buf();
        let poses = self.manager.poses().clone();
        let result = ingest_dir(&mut target, &poses, self.manager.llm(), dir);
        let ev = match result {
            Ok(r) => SessionEvent::Ingest {
                outcomes: r.outcomes,
                unreadable: r.unreadable,
                chunks_added: r.chunks_added,
                ms: started.elapsed().as_secs_f64() * 1000.0,
            },
            Err(e) => SessionEvent::IngestError {
                queued: e.is_unreachable(),
                error: if e.is_unreachable() {
                    format!("{e}; queued: the next ingest on this home adds it")
                } else {
                    e.to_string()
                },
            },
        };
        self.out(ev.clone())?;
        Ok(Some(ev))
    }

    pub fn manager(&mut self) -> &mut Manager {
        &mut self.manager
    }

    /// One event to the observer and to the session log.
    fn out(&mut self, ev: SessionEvent) -> Result<(), SessionError> {
        (self.emit)(&ev);
        self.dataset.log(&ev.to_json())?;
        Ok(())
    }

    /// Run a whole script: `begin`, every event, `finish`.
    pub fn run(mut self, script: &Script) -> Result<SessionReport, SessionError> {
        let path = script.path.display().to_string();
        self.begin(&path, script.meta.title.as_deref())?;
        for sl in &script.events {
            self.handle(sl, &script.path)?;
        }
        self.finish()
    }

    /// Announce the session and warm the model's cache. An interactive driver
    /// (the user simulator) calls this, then `handle` per event, then `finish`.
    pub fn begin(&mut self, source: &str, title: Option<&str>) -> Result<(), SessionError> {
        let info = self.manager.llm().info();
        let lang = self.manager.wm.language;
        self.source = source.to_string();
        self.out(SessionEvent::SessionStart {
            session_id: self.session_id.clone(),
            script: source.to_string(),
            title: title.map(String::from),
            model: info.name,
            threads: info.threads,
            lang,
        })?;
        self.announce_body()?;
        let warm = std::time::Instant::now();
        let stats = self.manager.warm()?;
        self.out(SessionEvent::Warm {
            prompt_tokens: stats.total,
            ms: warm.elapsed().as_secs_f64() * 1000.0,
        })
    }

    /// What the tutor said since the last call: replies, pose instructions,
    /// corrections and pose results, in order.
    pub fn take_said(&mut self) -> Vec<String> {
        std::mem::take(&mut self.said)
    }

    /// The pose being trained now, if any.
    pub fn active_pose(&self) -> Option<&PoseSpec> {
        self.pose.as_ref().map(|p| &p.spec)
    }

    /// The stage of the tutor's last turn.
    pub fn last_stage(&self) -> Option<Tool> {
        self.last_stage
    }

    pub fn closed(&self) -> bool {
        self.manager.wm.status == Status::Closed
    }

    pub fn session_dir(&self) -> &Path {
        self.dataset.dir()
    }

    /// Judge every turn with a stage oracle (the study's is
    /// `eval::oracle::expected`), not only annotated ones.
    pub fn with_oracle(mut self, oracle: Oracle) -> Self {
        self.oracle = Some(oracle);
        self
    }

    fn tutor_said(&mut self, text: &str) -> Result<(), SessionError> {
        self.said.push(text.to_string());
        self.dataset.chat(self.clock, "tutor", text)?;
        Ok(())
    }

    /// Said outside a turn: written down and spoken.
    fn utter(&mut self, text: &str) -> Result<(), SessionError> {
        self.tutor_said(text)?;
        self.speak(text);
        Ok(())
    }

    /// One event, as a script line; then what the robot and the voice did.
    pub fn handle(&mut self, sl: &ScriptLine, path: &Path) -> Result<(), SessionError> {
        self.handle_event(sl, path)?;
        self.body_events()
    }

    fn handle_event(&mut self, sl: &ScriptLine, path: &Path) -> Result<(), SessionError> {
        if self.manager.wm.status == Status::Closed {
            return self.out(SessionEvent::Ignored {
                line: Some(sl.line),
                reason: "the session is closed".into(),
            });
        }
        match &sl.event {
            Event::Face { name } => {
                let known = match name {
                    Some(n) => self.manager.face_seen(n)?,
                    None => false,
                };
                if let Some(n) = name {
                    self.dataset.assign_user(n)?;
                }
                let recalled = self.manager.recollection().map(|r| r.facts.clone());
                self.out(SessionEvent::Face {
                    line: sl.line,
                    seen: event::FaceSeen::Named {
                        name: name.clone(),
                        known,
                        recalled,
                    },
                })?;
                if known {
                    self.recalled_event(name.as_deref().unwrap_or(""))?;
                }
            }
            Event::Wait { seconds } => {
                self.clock += seconds;
            }
            Event::Frames(FrameSource::Visual(src)) => self.see(src, sl.line, path)?,
            Event::Frames(src) => self.frames(src, sl.line, path)?,
            Event::Say { text, expect } => self.say(sl.line, text, *expect)?,
            Event::Hear {
                wav,
                expect,
                stream,
            } => self.hear(sl.line, wav, *expect, *stream, path)?,
            Event::FaceImage { path: image } => self.face_image(sl.line, image, path)?,
            Event::FaceStream(src) => self.face_stream(src, sl.line, path)?,
        }
        Ok(())
    }

    pub(crate) fn say(
        &mut self,
        line: usize,
        text: &str,
        expect: Option<Tool>,
    ) -> Result<(), SessionError> {
        self.dataset.chat(self.clock, "user", text)?;
        self.out(SessionEvent::Thinking {
            line,
            stage: None,
            t: None,
        })?;
        let oracle = self.oracle.map(|expected| expected(&self.manager.wm, text));
        let r = if self.manager.wm.stages_by_code {
            // A stop or a skip during a pose ends it before the reply, so the
            // reply is decided in the state that follows ("stop" → feedback,
            // "skip" → the next pose, or feedback after the last).
            let mut intent = self.manager.classify(text);
            use crate::agent::intent::Intent;
            if self.pose.is_some() && matches!(intent, Intent::Stop | Intent::Skip | Intent::Ready)
            {
                if let Some(active) = self.pose.take() {
                    let name = active.spec.name.clone();
                    self.out(SessionEvent::PoseSkipped {
                        pose: name,
                        clock: self.clock,
                    })?;
                    self.end_pose(active, false, None)?;
                    self.dataset.flush_frames()?;
                }
                if intent != Intent::Stop {
                    intent = Intent::Ready;
                }
            }
            self.run_turn(|m, on_say| m.user_turn_as(text, intent, on_say))?
        } else {
            self.run_turn(|m, on_say| m.user_turn(text, on_say))?
        };
        self.after_turn(line, text, expect, oracle, r)
    }

    /// Run one LLM turn with its reply streamed: spoken as it comes (the
    /// first sentence plays while the LLM writes the next) and handed to the
    /// stream hook (the console's transcript).
    pub(crate) fn run_turn<T>(
        &mut self,
        f: impl FnOnce(&mut Manager, &mut dyn FnMut(&str)) -> Result<T, ManagerError>,
    ) -> Result<T, SessionError> {
        let mut hook = self.on_piece.take();
        let mut speaker = match self.body.robot_speaks {
            true => None,
            false => self.body.speaker.as_mut(),
        };
        if let Some(sp) = speaker.as_mut() {
            sp.begin();
        }
        let r = {
            let mut sink = |piece: &str| {
                if let Some(h) = hook.as_mut() {
                    h(piece);
                }
                if let Some(sp) = speaker.as_mut() {
                    sp.feed(piece);
                }
            };
            f(&mut self.manager, &mut sink)
        };
        if let Some(sp) = speaker {
            sp.end();
        }
        self.on_piece = hook;
        Ok(r?)
    }

    pub(crate) fn after_turn(
        &mut self,
        line: usize,
        text: &str,
        expect: Option<Tool>,
        oracle: Option<Vec<Tool>>,
        r: crate::agent::TurnResult,
    ) -> Result<(), SessionError> {
        if self.body.robot_speaks {
            self.act(crate::robot::Action::Speak {
                text: r.reply.say.clone(),
            });
        }
        let t = &mut self.tally;
        t.turns += 1;
        self.clock += r.latency_ms / 1000.0;
        let stage = r.reply.call.tool();
        self.last_stage = Some(stage);
        let hit = expect.map(|e| e == stage);
        if let Some(h) = hit {
            t.annotated += 1;
            t.matched += h as usize;
        }
        let oracle_hit = oracle.as_ref().map(|o| o.contains(&stage));
        if let Some(h) = oracle_hit {
            t.judged += 1;
            t.judged_right += h as usize;
        }
        t.refusals += r.refusals.len();
        t.lat.push(r.latency_ms);
        t.first.push(r.first_sentence_ms.unwrap_or(r.latency_ms));
        t.evaluated.push(r.prompt.evaluated as f64);
        t.total.push(r.prompt.total as f64);
        let turns = t.turns;
        self.tutor_said(&r.reply.say)?;
        let wm = serde_json::to_value(&self.manager.wm).expect("serialises");
        self.out(SessionEvent::Turn {
            turn: turns,
            line,
            user: text.to_string(),
            stage,
            tool: r.reply.call,
            intent: self.manager.wm.stages_by_code.then_some(r.intent),
            expected: expect,
            matched: hit,
            oracle,
            oracle_match: oracle_hit,
            utterance: r.reply.say,
            refusals: r.refusals,
            legal: r.legal,
            latency_ms: r.latency_ms,
            first_sentence_ms: r.first_sentence_ms,
            prompt_tokens: r.prompt.total,
            clock: (self.clock * 100.0).round() / 100.0,
            prompt_tokens_evaluated: r.prompt.evaluated,
            working_memory: wm,
        })?;
        self.stage_acts(stage);
        match r.effect {
            Effect::Identified(name) => {
                self.dataset.assign_user(&name)?;
                self.recalled_event(&name)?;
            }
            Effect::StartPose(spec) => self.start_pose(*spec)?,
            Effect::Closed | Effect::None => {}
        }
        if self.ahead {
            let t0 = std::time::Instant::now();
            if let Some(stats) = self.manager.evaluate_ahead()? {
                tracing::debug!(
                    evaluated = stats.evaluated,
                    total = stats.total,
                    ms = t0.elapsed().as_secs_f64() * 1000.0,
                    "evaluated ahead"
                );
            }
        }
        Ok(())
    }

    /// Evaluate the next answer's prompt between turns (see
    /// [`crate::agent::Manager::evaluate_ahead`]): for live sessions, where the time
    /// between turns is the user's; a scripted replay has none to spare.
    pub fn evaluate_ahead(mut self, on: bool) -> Self {
        self.ahead = on;
        self
    }

    /// What memory gave the greeting and the plan, for the console.
    fn recalled_event(&mut self, name: &str) -> Result<(), SessionError> {
        let recollection = self.manager.recollection().map(event::Recollected::from);
        self.out(SessionEvent::Recalled {
            name: name.to_string(),
            recollection,
        })
    }

    /// End the session: close a pose cut short, write the summary, ingest.
    pub fn finish(mut self) -> Result<SessionReport, SessionError> {
        let info = self.manager.llm().info();
        if let Some(active) = self.pose.take() {
            self.end_pose(active, false, None)?;
        }
        self.enroll_face()?;
        let body = self.settle_body()?;
        self.dataset.finish_anonymous()?;
        let (summary_written, summary_error) = self.summarise()?;
        let ingest = if summary_written {
            self.ingest_session()?
        } else {
            None
        };
        let mean = |v: &[f64]| {
            if v.is_empty() {
                0.0
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
        let t = std::mem::take(&mut self.tally);
        Ok(SessionReport {
            script: self.source.clone(),
            model: info.name,
            turns: t.turns,
            annotated: t.annotated,
            matched: t.matched,
            interaction_success: ratio(t.matched, t.annotated),
            oracle_judged: t.judged,
            oracle_matched: t.judged_right,
            latency_ms: Percentiles::of(&t.lat),
            first_sentence_ms: Percentiles::of(&t.first),
            prompt_tokens_evaluated: mean(&t.evaluated),
            prompt_tokens_total: mean(&t.total),
            refusals: t.refusals,
            poses: std::mem::take(&mut self.poses),
            summary_written,
            summary_error,
            session_dir: self.dataset.dir().display().to_string(),
            user: self.manager.wm.user_name.clone(),
            level: self.manager.wm.training_level,
            ingest,
            body,
        })
    }

    /// Write `Summary.txt`, retrying; a failure never touches the raw files.
    fn summarise(&mut self) -> Result<(bool, Option<String>), SessionError> {
        let transcript = self.manager.transcript().to_string();
        if transcript.is_empty() {
            return Ok((false, Some(NO_CONVERSATION.into())));
        }
        let lang = self.manager.wm.language;
        if self.cfg.second_reader && self.manager.wm.stages_by_code {
            let t = std::time::Instant::now();
            let (candidates, filed, error) = match self.manager.read_again(None) {
                Ok(r) => (r.candidates, r.filed, None),
                Err(e) => (0, Vec::new(), Some(e.to_string())),
            };
            self.out(SessionEvent::Reread {
                candidates,
                filed,
                ms: (t.elapsed().as_secs_f64() * 1e4).round() / 10.0,
                error,
            })?;
        }
        let mut last_err = None;
        for attempt in 1..=self.cfg.summary_attempts.max(1) {
            let prompts = self.manager.prompts().clone();
            let fields = if self.manager.wm.stages_by_code {
                Ok(summary::fields_from_facts(&self.manager.wm))
            } else {
                summary::write_fields(self.manager.llm(), &prompts, lang, &transcript)
            };
            match fields {
                Ok(fields) => {
                    let text = render(&summary::head(&self.manager.wm, &self.session_id), &fields);
                    self.dataset.write_summary(&text)?;
                    let path = self
                        .dataset
                        .dir()
                        .join(crate::memory::dataset::SUMMARY)
                        .display()
                        .to_string();
                    self.out(SessionEvent::Summary { attempt, path })?;
                    return Ok((true, None));
                }
                Err(e) => {
                    self.out(SessionEvent::SummaryError {
                        attempt,
                        error: e.to_string(),
                    })?;
                    last_err = Some(e.to_string());
                }
            }
        }
        Ok((false, last_err))
    }
}

#[cfg(test)]
mod seed_tests {
    use super::*;

    #[test]
    fn seeding_copies_regular_files_and_never_follows_a_symlink_out() {
        let seed = tempfile::tempdir().unwrap();
        let outside = tempfile::tempdir().unwrap();
        let home = tempfile::tempdir().unwrap();
        let secret = outside.path().join("secret.txt");
        std::fs::write(&secret, "someone else's file").unwrap();
        let s1 = seed.path().join("anna").join("s1");
        std::fs::create_dir_all(&s1).unwrap();
        std::fs::write(s1.join("Summary.txt"), "Name: Anna\n").unwrap();
        std::os::unix::fs::symlink(&secret, s1.join("leak.txt")).unwrap();
        std::os::unix::fs::symlink(outside.path(), s1.join("leakdir")).unwrap();
        std::os::unix::fs::symlink(s1.join("Summary.txt"), s1.join("copy.txt")).unwrap();
        std::os::unix::fs::symlink(outside.path(), seed.path().join("bob")).unwrap();
        let fifo = std::process::Command::new("mkfifo")
            .arg(s1.join("pipe.txt"))
            .status()
            .is_ok_and(|s| s.success());
        if !fifo {
            println!("mkfifo is not available: the FIFO case is not checked");
        }

        let (tx, rx) = std::sync::mpsc::channel();
        let (from, to) = (seed.path().to_path_buf(), home.path().to_path_buf());
        std::thread::spawn(move || {
            let _ = tx.send(seed_memories(&from, &to).map_err(|e| e.to_string()));
        });
        let seeded = rx
            .recv_timeout(std::time::Duration::from_secs(20))
            .expect("seeding blocked on something that is not a regular file")
            .unwrap();
        assert_eq!(seeded, ["anna"], "a symlinked user folder is not seeded");
        let d = home.path().join("anna").join("s1");
        assert_eq!(
            std::fs::read_to_string(d.join("Summary.txt")).unwrap(),
            "Name: Anna\n"
        );
        assert_eq!(
            std::fs::read_to_string(d.join("copy.txt")).unwrap(),
            "Name: Anna\n"
        );
        assert!(!d.join("copy.txt").is_symlink(), "copied, not linked");
        for absent in ["leak.txt", "leakdir", "pipe.txt"] {
            assert!(
                std::fs::symlink_metadata(d.join(absent)).is_err(),
                "{absent} was copied"
            );
        }
        assert!(!home.path().join("bob").exists());
    }
}
