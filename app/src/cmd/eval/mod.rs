//! `tutor eval users|study|qa|dialogues`: the virtual study and the dialogue corpus.

pub mod charts;
pub mod dialogues;
pub mod qa;
pub mod study;
pub mod users;

use crate::wiring::home::Home;
use anyhow::Result;
use clap::Subcommand;

#[derive(Subcommand)]
pub enum EvalCommand {
    /// Generate more synthetic users with the LLM, validated, as TOML bios
    Users(users::UsersArgs),
    /// Run every synthetic user's session headless with the user simulator,
    /// write their memory datasets and ingest them
    Study(study::StudyArgs),
    /// Ask the study's questions with each method and write report.md,
    /// results.csv and charts
    Qa(qa::QaArgs),
    /// Replay an annotated dialogue corpus: stages against the annotation,
    /// utterance checks, summary field recall and precision, latency
    Dialogues(dialogues::DialoguesArgs),
}

pub fn run(home: &Home, cmd: EvalCommand) -> Result<()> {
    match cmd {
        EvalCommand::Users(a) => users::run(home, a),
        EvalCommand::Study(a) => study::run(home, a),
        EvalCommand::Qa(a) => qa::run(home, a),
        EvalCommand::Dialogues(a) => dialogues::run(home, a),
    }
}
