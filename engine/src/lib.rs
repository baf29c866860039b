//! The tutor's engine: the interaction manager, trainer, scripts, sessions and
//! the memory dataset. No UI crate and no native model crate: models come in
//! through the traits in [`llm`] and [`recall`].

pub mod dataset;
pub mod embed;
pub mod eval;
pub mod fake_llm;
pub mod graph;
pub mod lang;
pub mod llm;
pub mod manager;
pub mod memory;
pub mod perception;
pub mod prompts;
pub mod qa;
pub mod rag;
pub mod recall;
pub mod robot;
pub mod script;
pub mod session;
pub mod stage;
pub mod summary;
pub mod timing;
pub mod tools;
pub mod trainer;
pub mod voice;
pub mod working_memory;
