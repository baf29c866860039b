//! `tutor`: a robot yoga tutor on local models. A thin binary over the engine.

mod ask_cmd;
mod bench;
mod bench_memory;
mod bench_perception;
mod bench_robot;
mod bench_tui;
mod body;
mod charts;
mod eval_cmd;
mod eval_dialogues;
mod eval_qa;
mod eval_study;
mod face_cmd;
mod graph_cmd;
mod home;
mod interactive;
mod memory_cmd;
mod models_cmd;
mod perceive_cmd;
mod say_cmd;
mod senses;
mod session_cmd;
mod tui;

use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "tutor",
    version,
    about = "A robot yoga tutor that runs entirely on local models",
    long_about = "A robot yoga tutor (after the iCub yoga trainer) that runs entirely on local models.\n\
Start with `tutor models fetch`, then `tutor session --script data/scripts/new_user.jsonl`."
)]
struct Cli {
    /// Data directory for models and memories [env: TUTOR_HOME; default: $XDG_DATA_HOME/tutor]
    #[arg(long, global = true)]
    home: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fetch, verify and list local models
    Models {
        #[command(subcommand)]
        command: models_cmd::ModelsCommand,
    },
    /// Run a whole tutoring session headless from a script, printing JSON lines
    Session(session_cmd::SessionArgs),
    /// Long-term memory: ingest memory datasets into the knowledge graph and the RAG index
    Memory {
        #[command(subcommand)]
        command: memory_cmd::MemoryCommand,
    },
    /// Answer a question from long-term memory (rag, naive-graph, graph-query, hybrid)
    Ask(ask_cmd::AskArgs),
    /// Query, export or describe the knowledge graph
    Graph {
        #[command(subcommand)]
        command: graph_cmd::GraphCommand,
    },
    /// Remove a person's facts, sessions and index entries everywhere
    Forget(memory_cmd::ForgetArgs),
    /// The virtual study: synthetic users, simulated sessions, retrieval evaluation
    Eval {
        #[command(subcommand)]
        command: eval_cmd::EvalCommand,
    },
    /// Transcribe a WAV file (or one utterance from the microphone) with whisper
    Listen(perceive_cmd::ListenArgs),
    /// Keypoints and segment angles from an image, a directory, a video or a camera
    Pose(perceive_cmd::PoseArgs),
    /// Speak text with the Piper voice into a WAV file
    Say(say_cmd::SayArgs),
    /// The face database: enroll, identify, list
    Face {
        #[command(subcommand)]
        command: face_cmd::FaceCommand,
    },
    /// The operator's console: run and steer a session in the terminal
    Tui(tui::TuiArgs),
    /// Benchmarks that print figures
    Bench {
        #[command(subcommand)]
        command: bench::BenchCommand,
    },
}

fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("TUTOR_LOG")
                .unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let home = home::resolve(cli.home);
    let result = match cli.command {
        Command::Models { command } => models_cmd::run(&home, command),
        Command::Session(args) => session_cmd::run(&home, args),
        Command::Memory { command } => memory_cmd::run(&home, command),
        Command::Ask(args) => ask_cmd::run(&home, args),
        Command::Graph { command } => graph_cmd::run(&home, command),
        Command::Forget(args) => memory_cmd::forget(&home, args),
        Command::Eval { command } => eval_cmd::run(&home, command),
        Command::Bench { command } => bench::run(&home, command),
        Command::Listen(args) => perceive_cmd::listen(&home, args),
        Command::Pose(args) => perceive_cmd::pose(&home, args),
        Command::Face { command } => face_cmd::run(&home, command),
        Command::Say(args) => say_cmd::run(&home, args),
        Command::Tui(args) => tui::run(&home, args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
