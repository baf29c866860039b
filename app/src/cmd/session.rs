//! `tutor session --script FILE`: a whole session headless, as JSON lines.

use crate::wiring::engine::{load_llm, new_runner, run_script, EngineArgs};
use crate::wiring::home::Home;
use anyhow::Result;
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use tutor_engine::session::IngestTarget;
use tutor_engine::SessionEvent;

#[derive(Args)]
pub struct SessionArgs {
    /// The script to run (JSON lines; see data/scripts/)
    #[arg(long, required_unless_present = "interactive")]
    pub script: Option<PathBuf>,
    /// Talk to the tutor yourself: through the microphone with --mic, else
    /// by typing (also when there is no microphone)
    #[arg(long, conflicts_with = "script")]
    pub interactive: bool,
    /// With --interactive: speak instead of typing
    #[arg(long, requires = "interactive")]
    pub mic: bool,
    /// Input device (a part of its name) for --mic
    #[arg(long, requires = "mic")]
    pub device: Option<String>,
    /// With --interactive: watch through this camera (/dev/videoN) the
    /// whole session: who is there before the first word, and each pose
    #[arg(long, requires = "interactive")]
    pub camera: Option<String>,
    /// Frames a second from --camera, in (0, 120]
    #[arg(long, default_value_t = 10.0, requires = "camera")]
    pub camera_fps: f64,
    #[command(flatten)]
    pub senses: crate::wiring::senses::SenseArgs,
    #[command(flatten)]
    pub body: crate::wiring::body::BodyArgs,
    /// Print only the final report line
    #[arg(long)]
    pub quiet: bool,
    /// Do not ingest the finished session into the knowledge graph and the RAG index
    #[arg(long)]
    pub no_ingest: bool,
    #[command(flatten)]
    pub embed: crate::wiring::embed::EmbedArgs,
    #[command(flatten)]
    pub engine: EngineArgs,
}

pub fn run(home: &Home, args: SessionArgs) -> Result<()> {
    if let Some(camera) = &args.camera {
        if !(args.camera_fps > 0.0 && args.camera_fps <= 120.0) {
            anyhow::bail!(
                "--camera-fps {}: expected frames a second in (0, 120]",
                args.camera_fps
            );
        }
        let report = super::interactive::run_live(home, &args, camera)?;
        println!("{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    let llm = load_llm(home, &args.engine)?;
    let stdout = std::io::stdout();
    let quiet = args.quiet;
    let interactive = args.interactive;
    let mut emit = |ev: &SessionEvent| {
        if interactive {
            // People read this one: what the tutor says, and that it heard.
            super::interactive::show(ev);
        } else if !quiet {
            let mut out = stdout.lock();
            let _ = writeln!(out, "{ev}");
            let _ = out.flush();
        }
    };
    let ingest = if args.no_ingest {
        None
    } else {
        let embedder = match crate::wiring::embed::load_embedder(home, &args.embed) {
            Ok(e) => Some(e),
            Err(e) => {
                eprintln!("note: the RAG index will not be updated: {e:#}");
                None
            }
        };
        Some(IngestTarget {
            home: home.root.clone(),
            embedder,
        })
    };
    let report = match &args.script {
        Some(script) => run_script(
            home,
            &args.engine,
            script,
            llm,
            ingest,
            Some((&args.senses, &args.body)),
            &mut emit,
        )?,
        None => {
            let runner = new_runner(
                home,
                &args.engine,
                llm,
                ingest,
                args.engine.lang,
                None,
                &mut emit,
            )?
            .evaluate_ahead(args.engine.ahead(true));
            let runner = crate::wiring::body::equip(home, &args.body, runner)?;
            super::interactive::run(
                home,
                &args.senses,
                args.engine.lang,
                args.mic,
                args.device.as_deref(),
                runner,
            )?
        }
    };
    println!("{}", serde_json::to_string(&report)?);
    match report.memory_failure() {
        Some(e) => Err(anyhow::anyhow!(
            "{e}; the session's raw files are in {}",
            report.session_dir
        )),
        None => Ok(()),
    }
}
