//! The tutor's engine: no UI crate and no native model crate. Models and
//! devices come in through the seams (traits) named below; the adapters live
//! in `tutor-models`.
//!
//! | module | owns | seams |
//! |---|---|---|
//! | [`agent`] | the interaction manager, the stage machine, intents, facts, tools, working memory, prompts, what goes into the summary | |
//! | [`lang`] | the session language and its detection, used by the agent and the trainer | |
//! | [`llm`] | the language model seam and its grammars | [`llm::LanguageModel`] |
//! | [`memory`] | long-term memory: the memory dataset, the knowledge graph, RAG, recall, embeddings, questions | [`memory::embed::Embedder`], [`memory::recall::MemoryRecall`] |
//! | [`session`] | the session runner, scripts, timing, senses, the body, the operator's controls | |
//! | [`perception`] | speech, faces, tracking | [`perception::SpeechToText`], [`perception::PoseEstimator`], [`perception::FaceEncoder`], [`perception::FrameReader`] |
//! | [`trainer`] | poses (and the paper's pose library read into them), angles, the coach, synthetic frames | |
//! | [`robot`] | actions, drivers, the supervised link, the simulator, approval | [`robot::RobotDriver`], [`robot::supervisor::Transport`] |
//! | [`voice`] | the speaker: sentences, synthesis, sinks | [`voice::Synthesizer`], [`voice::AudioSink`] |
//! | [`eval`] | synthetic users, the study, questions and scores | |
//! | [`shared`] | one loaded model lent to several owners ([`shared::Shared`]) | |
//! | [`testing`] | every FAKE (`Fake*`), and the contract suite of each seam | |
//! | [`util`] | atomic writes, hashing and the clock, used by all | |
//!
//! Arrows go one way: `eval` → `session` → `agent` → `llm`/`memory`/`trainer` →
//! `lang`/`util`; `testing` uses the seams (and the seams' own unit tests use
//! `testing`).

pub mod agent;
pub mod eval;
pub mod lang;
pub mod llm;
pub mod memory;
pub mod perception;
pub mod robot;
pub mod session;
pub mod shared;
pub mod testing;
pub mod trainer;
pub mod util;
pub mod voice;

pub use agent::tools::{Reply, Tool, ToolCall};
pub use agent::working_memory::{Status, WorkingMemory};
pub use agent::{Manager, ManagerConfig};
pub use lang::Lang;
pub use llm::LanguageModel;
pub use memory::dataset::Dataset;
pub use session::event::SessionEvent;
pub use session::script::Script;
pub use session::Runner;
