//! `tutor say TEXT --wav OUT`: the Piper voice into a WAV file. Playing to
//! the sound card and to the robot comes with the robot drivers (issue 6).

use crate::home::Home;
use crate::senses::model_file;
use anyhow::{anyhow, Result};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;
use tutor_models::tts::piper::{write_wav, Piper};
use tutor_models::vision::init_runtime;

#[derive(Args)]
pub struct SayArgs {
    /// What to say
    pub text: String,
    /// Write the speech to this WAV file (16-bit mono, 22.05 kHz)
    #[arg(long)]
    pub wav: Option<PathBuf>,
    /// CPU threads for the voice
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
}

pub fn run(home: &Home, args: SayArgs) -> Result<()> {
    let Some(out) = args.wav else {
        return Err(anyhow!(
            "speaking to the sound card is not built yet; use --wav OUT.wav"
        ));
    };
    init_runtime(&model_file(home, "onnxruntime")?).map_err(|e| anyhow!("{e}"))?;
    let mut voice = Piper::load(
        &model_file(home, "piper-joe-medium")?,
        &model_file(home, "piper-joe-medium-config")?,
        args.threads,
    )
    .map_err(|e| anyhow!("{e}"))?;
    let t0 = Instant::now();
    let audio = voice.synthesize(&args.text).map_err(|e| anyhow!("{e}"))?;
    let s = t0.elapsed().as_secs_f64();
    write_wav(&out, &audio, voice.sample_rate).map_err(|e| anyhow!("{e}"))?;
    let secs = audio.len() as f64 / voice.sample_rate as f64;
    eprintln!(
        "{}: {secs:.1} s of speech in {s:.2} s (RTF {:.2})",
        out.display(),
        s / secs.max(1e-9)
    );
    Ok(())
}
