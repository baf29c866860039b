//! `tutor bench …`: benchmarks that print figures, each with a reference
//! measured in the same run. One file per bench.

pub mod agent;
pub mod ask;
pub mod fuzz;
pub mod llm;
pub mod memory;
pub mod memory_server;
pub mod perception;
pub mod robot;
pub mod tui;
pub mod turn;
pub mod voice;

use crate::wiring::engine::EngineArgs;
use crate::wiring::home::Home;
use anyhow::{anyhow, Context, Result};
use clap::Subcommand;
use std::path::{Path, PathBuf};
use std::process::Command;
use tutor_engine::voice::{AudioSink, VoiceError};

/// A sink that keeps nothing: the benches time the voice, not a device (the
/// speaker reports when the first sample reached it).
pub(crate) struct Discard;
impl AudioSink for Discard {
    fn name(&self) -> String {
        "nothing".into()
    }
    fn play(&mut self, _a: &[f32], _rate: u32) -> Result<(), VoiceError> {
        Ok(())
    }
}

/// `text` spoken by espeak-ng into `out` (a voice unlike the tutor's, for
/// the user's side of a bench).
pub(crate) fn espeak(voice: &str, words_per_minute: u32, text: &str, out: &Path) -> Result<()> {
    let o = Command::new("espeak-ng")
        .args(["-v", voice, "-s", &words_per_minute.to_string(), "-w"])
        .arg(out)
        .arg(text)
        .output()
        .context("espeak-ng (./setup.sh installs it)")?;
    if !o.status.success() {
        return Err(anyhow!("espeak-ng: {}", String::from_utf8_lossy(&o.stderr)));
    }
    Ok(())
}

#[derive(Subcommand)]
pub enum BenchCommand {
    /// Run a scripted session and print per-turn latency and evaluated prompt tokens
    Agent {
        /// The script [default: data/scripts/new_user.jsonl]
        #[arg(long, default_value = "data/scripts/new_user.jsonl")]
        script: PathBuf,
        /// Keep the memories written by the benchmark in --home (default: a temporary home)
        #[arg(long)]
        keep: bool,
        #[command(flatten)]
        engine: EngineArgs,
    },
    /// Sampling under a grammar on the real model: each token picked and
    /// then matched alone against the grammar, against the grammar matched
    /// over the whole vocabulary at every step (the reference), alternating
    /// in the same run; a chat answer and a Cypher query
    Llm {
        /// Runs per span and setting
        #[arg(long, default_value_t = 7)]
        runs: usize,
        #[command(flatten)]
        engine: EngineArgs,
    },
    /// A spoken turn end to end: the scripts' user lines spoken (espeak-ng)
    /// into the real ear in real time, the session, and Piper's first audio;
    /// last voiced sample to first reply audio, with its breakdown, against
    /// the earlier pipeline (stages and words by the model) in the same run
    Turn {
        /// Scripts whose `say` lines are spoken [default: new_user, digression
        /// and stop_early: 27 turns]
        #[arg(long)]
        script: Vec<PathBuf>,
        /// Leave out the reference pipelines
        #[arg(long)]
        no_reference: bool,
        #[command(flatten)]
        engine: EngineArgs,
        #[command(flatten)]
        senses: crate::wiring::senses::SenseArgs,
        #[command(flatten)]
        voice: crate::wiring::body::VoiceArgs,
    },
    /// `tutor ask` as new processes on a temporary home with DIR ingested:
    /// per method, a question the model helps with, with the home's prompt
    /// cache and without it (the reference) in the same run, and one the code
    /// answers; wall time per process, median and p95
    Ask {
        /// Summaries to ingest [default: the paper fixtures' dev part]
        #[arg(long, default_value = "data/fixtures/paper/dev")]
        memory: PathBuf,
        /// Runs per method and setting (each run asks another question; at most 5)
        #[arg(long, default_value_t = 5)]
        runs: usize,
        #[command(flatten)]
        engine: EngineArgs,
    },
    /// Long-term memory on a generated population: identity retrieval, a
    /// two-hop Cypher aggregation, a RAG query, ingesting one session; with
    /// `--graph falkordb://…` the same on that server beside the embedded
    /// store (an empty graph: it is deleted after)
    Memory {
        /// Users to generate
        #[arg(long, default_value_t = 10_000)]
        users: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Time this Cypher query instead of the built-in two-hop aggregation
        #[arg(long)]
        query: Option<String>,
    },
    /// Speech to text (real-time factor, end-of-speech latency), pose frames
    /// a second and face identification per frame, on the real models
    Perception {
        /// Frames to time for pose and faces
        #[arg(long, default_value_t = 30)]
        frames: usize,
        /// Leave out speech (it takes minutes)
        #[arg(long)]
        no_speech: bool,
        #[command(flatten)]
        senses: crate::wiring::senses::SenseArgs,
    },
    /// YARP rpc round trips on loopback (a real yarpserver and `yarp
    /// rpcserver --echo`, in a private network namespace)
    Robot {
        /// Where yarpserver and yarp are [default: what ./setup-yarp.sh built]
        #[arg(long)]
        yarp_bin: Option<PathBuf>,
        /// Round trips per measurement
        #[arg(long, default_value_t = 500)]
        n: usize,
    },
    /// Text to speech: time to first audio and real-time factor, Piper and espeak-ng
    Voice {
        #[command(flatten)]
        voice: crate::wiring::body::VoiceArgs,
    },
    /// Fuzz the parsers of outside input (scripts, Cypher, summaries, pose,
    /// keys and manifest TOML, the STT protocol, WAV headers) with
    /// mutations of the checkout's files; a crash saves its input and fails
    Fuzz {
        /// A parser (repeatable): script, cypher, summary, pose, keys,
        /// manifest, stt, wav [default: all, in that order]
        #[arg(long)]
        target: Vec<String>,
        /// Seconds per target
        #[arg(long, default_value_t = 600)]
        seconds: u64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Where a crashing input is saved, per target [default: ./fuzz-artifacts]
        #[arg(long)]
        artifacts: Option<PathBuf>,
    },
    /// The console: milliseconds to draw one frame at 200x60, 100x30, 80x24
    Tui {
        /// Frames to time per size
        #[arg(long, default_value_t = 300)]
        frames: usize,
    },
}

pub fn run(home: &Home, cmd: BenchCommand) -> Result<()> {
    match cmd {
        BenchCommand::Agent {
            script,
            keep,
            engine,
        } => agent::run(home, &script, keep, &engine),
        BenchCommand::Llm { runs, engine } => llm::run(home, runs.max(1), &engine),
        BenchCommand::Turn {
            script,
            no_reference,
            engine,
            senses,
            voice,
        } => {
            let scripts = if script.is_empty() {
                ["new_user", "digression", "stop_early"]
                    .iter()
                    .map(|s| PathBuf::from(format!("data/scripts/{s}.jsonl")))
                    .collect()
            } else {
                script
            };
            turn::run(home, &scripts, !no_reference, &engine, &senses, &voice)
        }
        BenchCommand::Ask {
            memory,
            runs,
            engine,
        } => ask::run(home, &memory, runs, &engine),
        BenchCommand::Memory { users, seed, query } => {
            let minilm = tutor_models::minilm::MiniLm::load(&home.models())
                .map(|m| Box::new(m) as Box<dyn tutor_engine::memory::embed::Embedder>)
                .map_err(|e| eprintln!("note: no MiniLM query embedding timing: {e}"))
                .ok();
            // `--graph falkordb://…`: the same workload on the server too.
            let target = tutor_engine::memory::graph::backend::GraphTarget::for_home(&home.root)?;
            let server = (!target.is_embedded()).then_some(target);
            memory::run(users, seed, query.as_deref(), minilm, server)
        }
        BenchCommand::Robot { yarp_bin, n } => {
            let dir = yarp_bin.unwrap_or_else(|| {
                let cache = std::env::var_os("XDG_CACHE_HOME")
                    .map(PathBuf::from)
                    .unwrap_or_else(|| {
                        PathBuf::from(std::env::var_os("HOME").unwrap_or_default()).join(".cache")
                    });
                std::env::var_os("TUTOR_YARP_DIR")
                    .map(PathBuf::from)
                    .unwrap_or_else(|| cache.join("tutor/yarp"))
                    .join("bin")
            });
            robot::run(&dir, n)
        }
        BenchCommand::Voice { voice } => voice::run(home, &voice),
        BenchCommand::Tui { frames } => tui::run(frames),
        BenchCommand::Fuzz {
            target,
            seconds,
            seed,
            artifacts,
        } => fuzz::run(&target, seconds, seed, artifacts.as_deref()),
        BenchCommand::Perception {
            frames,
            no_speech,
            senses,
        } => perception::run(home, &senses, frames, !no_speech),
    }
}
