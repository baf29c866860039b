//! Building the senses from the fetched models: the speech child process,
//! the pose model, the face models and the face database.

use crate::wiring::home::Home;
use anyhow::{anyhow, Context, Result};
use clap::Args;
use std::path::PathBuf;
use tutor_engine::lang::Lang;
use tutor_engine::perception::faces::FaceDb;
use tutor_engine::perception::stt_child::{SttChild, SttCommand};
use tutor_engine::perception::{Senses, SpeechToText};
use tutor_engine::session::script::{Event, FrameSource, Script};
use tutor_engine::testing::FakeSpeech;
use tutor_models::fetch::manifest::Manifest;
use tutor_models::onnx::init_runtime;
use tutor_models::vision::{descriptor::FaceNet, frames::FrameFiles, movenet::MoveNet};

#[derive(Args, Clone, Debug)]
pub struct SenseArgs {
    /// Speech model: whisper-tiny.en (English) or whisper-base (multilingual)
    /// [default: tiny.en; base for Italian]
    #[arg(long, value_name = "ID")]
    pub stt_model: Option<String>,
    /// Use the FAKE speech to text: a text file of transcripts, one a line,
    /// given back in order. For tests only.
    #[arg(long, value_name = "TRANSCRIPTS")]
    pub fake_stt: Option<PathBuf>,
    /// Pose model input size in pixels (a multiple of 32)
    #[arg(long, default_value_t = 256)]
    pub pose_size: u32,
    /// Face match threshold: Euclidean distance between embeddings
    #[arg(long, default_value_t = tutor_engine::perception::faces::DEFAULT_THRESHOLD)]
    pub face_threshold: f32,
    /// CPU threads for speech and vision models
    #[arg(long, default_value_t = 2)]
    pub sense_threads: u32,
    /// Play streamed WAV files (`"stream": true` hear lines) into the ear in
    /// real time, as a microphone delivers them, and time the end of speech
    /// from the last voiced sample
    #[arg(long)]
    pub stt_realtime: bool,
    /// Run the final speech pass only after the whole end-of-speech silence
    /// (the earlier behaviour) instead of starting it early and keeping its
    /// text when no speech follows
    #[arg(long)]
    pub stt_no_early_final: bool,
    /// The least encoder window of whisper's final pass, in seconds (0-30);
    /// default 10. A turn is a few seconds long and the window is padded up
    /// to this: 6 was faster at the same WER (`tutor bench turn`) but failed
    /// two CI runs (a loop, now retried on 10 s, and the tutor's echo heard
    /// once), so it is not the default yet
    #[arg(long, value_name = "SECONDS")]
    pub stt_window_floor_s: Option<f64>,
}

impl Default for SenseArgs {
    fn default() -> Self {
        SenseArgs {
            stt_model: None,
            fake_stt: None,
            pose_size: 256,
            face_threshold: tutor_engine::perception::faces::DEFAULT_THRESHOLD,
            sense_threads: 2,
            stt_realtime: false,
            stt_no_early_final: false,
            stt_window_floor_s: None,
        }
    }
}

/// A fetched model's file, or an error saying how to fetch it.
pub fn model_file(home: &Home, id: &str) -> Result<PathBuf> {
    let m = Manifest::load(None)?;
    let e = m
        .get(id)
        .ok_or_else(|| anyhow!("no model {id:?} in the manifest; see `tutor models list`"))?;
    let p = home.models().join(&e.file);
    if !p.is_file() {
        return Err(anyhow!(
            "model {id} is not at {}; run `tutor models fetch`",
            p.display()
        ));
    }
    Ok(p)
}

/// `tutor-stt`, beside this executable (cargo puts them together), unless
/// `TUTOR_STT` names another.
pub fn stt_binary() -> Result<PathBuf> {
    if let Some(p) = std::env::var_os("TUTOR_STT") {
        return Ok(PathBuf::from(p));
    }
    let exe = std::env::current_exe().context("locating the tutor executable")?;
    let p = exe.with_file_name("tutor-stt");
    if !p.is_file() {
        return Err(anyhow!(
            "{} is missing: build it with `cargo build --workspace`",
            p.display()
        ));
    }
    Ok(p)
}

pub fn stt_command(home: &Home, args: &SenseArgs, lang: Option<Lang>) -> Result<SttCommand> {
    let id = match (&args.stt_model, lang) {
        (Some(id), _) => id.clone(),
        (None, Some(Lang::It)) => "whisper-base".into(),
        (None, _) => "whisper-tiny.en".into(),
    };
    let model = model_file(home, &id)?;
    let vad = model_file(home, "silero-vad")?;
    let ort = model_file(home, "onnxruntime")?;
    // Checked here: a truncated library kills the child by SIGBUS, which
    // the parent sees only as a death, three times over.
    tutor_models::onnx::check_library(&ort).map_err(|e| anyhow!("{e}"))?;
    let mut cmd = SttCommand::new(
        &stt_binary()?,
        &model,
        Some((&vad, &ort)),
        args.sense_threads,
    );
    cmd.log = Some(home.root.join("logs").join("tutor-stt.log"));
    if args.stt_realtime {
        cmd.args.push("--realtime".into());
    }
    if args.stt_no_early_final {
        cmd.args.push("--no-early-final".into());
    }
    if let Some(f) = args.stt_window_floor_s {
        cmd.args.push("--window-floor-s".into());
        cmd.args.push(f.to_string());
    }
    Ok(cmd)
}

pub fn ears(home: &Home, args: &SenseArgs, lang: Option<Lang>) -> Result<Box<dyn SpeechToText>> {
    if let Some(f) = &args.fake_stt {
        let text = std::fs::read_to_string(f)
            .with_context(|| format!("reading fake transcripts {}", f.display()))?;
        eprintln!("note: using the FAKE speech to text from {}", f.display());
        return Ok(Box::new(FakeSpeech::new(
            text.lines()
                .filter(|l| !l.trim().is_empty())
                .map(String::from),
        )));
    }
    let mut child = SttChild::new(stt_command(home, args, lang)?);
    child.start().map_err(|e| anyhow!("{e}"))?;
    Ok(Box::new(child))
}

fn runtime(home: &Home) -> Result<()> {
    init_runtime(&model_file(home, "onnxruntime")?).map_err(|e| anyhow!("{e}"))
}

pub fn pose_model(home: &Home, args: &SenseArgs) -> Result<MoveNet> {
    runtime(home)?;
    MoveNet::load(
        &model_file(home, "movenet-multipose")?,
        args.pose_size,
        args.sense_threads as usize,
    )
    .map_err(|e| anyhow!("{e}"))
}

pub fn face_model(home: &Home, args: &SenseArgs) -> Result<FaceNet> {
    runtime(home)?;
    FaceNet::load(
        &model_file(home, "blazeface-back")?,
        &model_file(home, "face-descriptor")?,
        args.sense_threads as usize,
    )
    .map_err(|e| anyhow!("{e}"))
}

pub fn faces_dir(home: &Home) -> PathBuf {
    home.root.join("faces")
}

pub fn face_db(home: &Home, args: &SenseArgs) -> Result<FaceDb> {
    let mut db = FaceDb::open(&faces_dir(home), tutor_models::vision::descriptor::MODEL)
        .map_err(|e| anyhow!("{e}"))?;
    db.threshold = args.face_threshold;
    Ok(db)
}

/// Only the senses a script uses, so a typed-text script needs no models.
/// A live camera's senses: the frame reader, the pose model, and the face
/// models with the database, so whoever stands in front of the robot is
/// known before they speak. Without the face models the camera still
/// watches poses; the reason is logged and given back for the console.
pub fn for_camera(home: &Home, args: &SenseArgs) -> Result<(Senses, Option<String>)> {
    let mut s = Senses {
        frames: Some(Box::new(FrameFiles)),
        pose: Some(Box::new(pose_model(home, args)?)),
        ..Default::default()
    };
    let faces = face_model(home, args).and_then(|m| Ok((m, face_db(home, args)?)));
    let off = match faces {
        Ok((m, db)) => {
            s.faces = Some(Box::new(m));
            s.face_db = Some(db);
            None
        }
        Err(e) => {
            tracing::warn!("the camera will not look for faces: {e:#}");
            Some(format!("no faces from the camera: {e:#}"))
        }
    };
    Ok((s, off))
}

pub fn for_script(
    home: &Home,
    args: &SenseArgs,
    script: &Script,
    lang: Option<Lang>,
) -> Result<Senses> {
    let mut hears = false;
    let mut sees = false;
    let mut faces = false;
    for l in &script.events {
        match &l.event {
            Event::Hear { .. } => hears = true,
            Event::Frames(FrameSource::Visual(_)) => sees = true,
            Event::FaceImage { .. } | Event::FaceStream(_) => faces = true,
            _ => {}
        }
    }
    let mut s = Senses::default();
    if hears {
        s.ears = Some(ears(home, args, lang.or(script.meta.lang))?);
    }
    if sees || faces {
        s.frames = Some(Box::new(FrameFiles));
    }
    if sees {
        s.pose = Some(Box::new(pose_model(home, args)?));
    }
    if faces {
        s.faces = Some(Box::new(face_model(home, args)?));
        s.face_db = Some(face_db(home, args)?);
    }
    Ok(s)
}
