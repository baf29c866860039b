//! `tutor`: a robot yoga tutor on local models. A thin binary over the engine.

// The arrows go one way: `cmd`, `bench` and `tui` use `wiring`; `wiring`
// uses only the engine and the model adapters.
mod bench;
mod cmd;
mod tui;
mod wiring;

use cmd::{ask, eval, face, forget, graph, listen, memory, models, pose, poses, say, session};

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
    /// Where the knowledge graph lives: `embedded` (the home's own store) or
    /// falkordb://HOST:PORT/GRAPH, a lab's server shared by its robots
    /// [env: TUTOR_GRAPH; default: embedded]
    #[arg(long, global = true, value_name = "LOCATION")]
    graph: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fetch, verify and list local models
    Models {
        #[command(subcommand)]
        command: models::ModelsCommand,
    },
    /// Run a whole tutoring session headless from a script, printing JSON lines
    Session(session::SessionArgs),
    /// Long-term memory: ingest memory datasets into the knowledge graph and the RAG index
    Memory {
        #[command(subcommand)]
        command: memory::MemoryCommand,
    },
    /// Answer a question from long-term memory (rag, naive-graph, graph-query, hybrid)
    Ask(ask::AskArgs),
    /// Query, export or describe the knowledge graph
    Graph {
        #[command(subcommand)]
        command: graph::GraphCommand,
    },
    /// Remove a person's facts, sessions and index entries everywhere
    Forget(forget::ForgetArgs),
    /// The virtual study: synthetic users, simulated sessions, retrieval evaluation
    Eval {
        #[command(subcommand)]
        command: eval::EvalCommand,
    },
    /// Transcribe a WAV file (or one utterance from the microphone) with whisper
    Listen(listen::ListenArgs),
    /// Keypoints and segment angles from an image, a directory, a video or a camera
    Pose(pose::PoseArgs),
    /// Pose libraries: import the paper's (level_N/<name>_pose.JSON), list one
    Poses {
        #[command(subcommand)]
        command: poses::PosesCommand,
    },
    /// Speak text with the Piper voice into a WAV file
    Say(say::SayArgs),
    /// The face database: enroll, identify, list
    Face {
        #[command(subcommand)]
        command: face::FaceCommand,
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
        // Colour only for a person at a terminal: logs and pipes get text.
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let cli = Cli::parse();
    let home = match wiring::home::resolve(cli.home) {
        Ok(h) => h,
        Err(e) => {
            eprintln!("error: {}", chain(e.as_ref()));
            return std::process::ExitCode::FAILURE;
        }
    };
    if matches!(cli.command, Command::Eval { .. }) {
        // An evaluation's synthetic people live in its own homes; they never
        // go into a lab's shared memory.
        if cli.graph.is_some() {
            eprintln!("error: --graph: evaluations run on homes of their own, each with an embedded graph; leave --graph out");
            return std::process::ExitCode::from(2);
        }
        std::env::remove_var(tutor_engine::memory::graph::backend::GRAPH_ENV);
    }
    if let Some(g) = &cli.graph {
        // Checked once here; set for this process and every process it
        // starts (a study's sessions, the speech child), before any thread.
        if let Err(e) = tutor_engine::memory::graph::backend::GraphTarget::parse(g, &home.root) {
            eprintln!("error: --graph: {e}");
            return std::process::ExitCode::from(2);
        }
        std::env::set_var(tutor_engine::memory::graph::backend::GRAPH_ENV, g);
    }
    let result = match cli.command {
        Command::Models { command } => models::run(&home, command),
        Command::Session(args) => session::run(&home, args),
        Command::Memory { command } => memory::run(&home, command),
        Command::Ask(args) => ask::run(&home, args),
        Command::Graph { command } => graph::run(&home, command),
        Command::Forget(args) => forget::run(&home, args),
        Command::Eval { command } => eval::run(&home, command),
        Command::Bench { command } => bench::run(&home, command),
        Command::Listen(args) => listen::run(&home, args),
        Command::Pose(args) => pose::run(&home, args),
        Command::Poses { command } => poses::run(&home, command),
        Command::Face { command } => face::run(&home, command),
        Command::Say(args) => say::run(&home, args),
        Command::Tui(args) => tui::run(&home, args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", chain(e.as_ref()));
            std::process::ExitCode::FAILURE
        }
    }
}

/// An error and its causes, each said once: many library errors already put
/// their cause in their own message ("x.wav: No such file (os error 2)"), and
/// printing the cause again after it only repeats it.
fn chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let s = c.to_string();
        if !out.contains(&s) {
            out.push_str(": ");
            out.push_str(&s);
        }
        cause = c.source();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::chain;

    /// An error that says its cause in its message and also as its source.
    #[derive(Debug)]
    struct Repeats(std::io::Error);

    impl std::fmt::Display for Repeats {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "x.wav: {}", self.0)
        }
    }

    impl std::error::Error for Repeats {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.0)
        }
    }

    #[test]
    fn each_cause_is_said_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file");
        assert_eq!(chain(&Repeats(io)), "x.wav: No such file");
        let e = anyhow::anyhow!("inner").context("reading the script");
        assert_eq!(chain(e.as_ref()), "reading the script: inner");
    }
}
