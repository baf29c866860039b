//! `--robot` and `--speak`: the session's body. The robot (YARP, serial or
//! the simulator) performs the stages; the voice (Piper, espeak-ng as the
//! fallback) speaks to the sound card, a WAV file, or the robot itself.

use crate::wiring::home::Home;
use crate::wiring::senses::model_file;
use anyhow::{anyhow, Context, Result};
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};
use std::time::Duration;
use tutor_engine::robot::{Backoff, RobotDriver, SimRobot, Supervised};
use tutor_engine::voice::{AudioSink, Fallback, Speaker, Synthesizer};
use tutor_models::robot::serial::SerialTransport;
use tutor_models::robot::yarp::{YarpConfig, YarpTransport};
use tutor_models::tts::{card::CardSink, espeak::Espeak, piper::Piper, wav::WavSink};

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RobotKind {
    None,
    Sim,
    Yarp,
    Serial,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum VoiceKind {
    /// Piper (ONNX), with espeak-ng when Piper fails
    Piper,
    /// espeak-ng only
    Espeak,
}

#[derive(Args, Clone)]
pub struct VoiceArgs {
    /// The voice
    #[arg(long, value_enum, default_value = "piper")]
    pub voice: VoiceKind,
    /// CPU threads for the voice
    #[arg(long, default_value_t = 1)]
    pub voice_threads: usize,
    /// Output device (a part of its name) for the sound card
    #[arg(long)]
    pub audio_device: Option<String>,
}

#[derive(Args, Clone)]
pub struct BodyArgs {
    /// The robot that performs the session
    #[arg(long, value_enum, default_value = "none")]
    pub robot: RobotKind,
    /// YARP settings (TOML: nameserver, robot, prefix, carrier, face, gaze,
    /// ctp, speech, ip, timeout_ms)
    #[arg(long)]
    pub robot_config: Option<PathBuf>,
    /// The YARP name server, HOST:PORT [default: from `yarp conf`, else 127.0.0.1:10000]
    #[arg(long)]
    pub yarp_nameserver: Option<String>,
    /// The robot's name in its YARP ports
    #[arg(long)]
    pub yarp_robot: Option<String>,
    /// text, tcp (YARP 3 binary) or tcp4 (YARP 4 binary)
    #[arg(long)]
    pub yarp_carrier: Option<String>,
    /// The serial device for --robot serial
    #[arg(long, default_value = "/dev/ttyUSB0")]
    pub serial_port: String,
    #[arg(long, default_value_t = 115_200)]
    pub serial_baud: u32,
    /// Milliseconds a serial robot has to answer each line
    #[arg(long, default_value_t = 1000)]
    pub serial_timeout_ms: u64,
    /// Where the tutor's words go: off, card (the sound card), wav:FILE, or
    /// robot (iSpeak / the serial robot's SAY)
    #[arg(long, default_value = "off")]
    pub speak: String,
    #[command(flatten)]
    pub voice: VoiceArgs,
}

pub fn yarp_config(args: &BodyArgs) -> Result<YarpConfig> {
    let mut cfg = match &args.robot_config {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            toml::from_str(&text).map_err(|e| anyhow!("{}: {e}", p.display()))?
        }
        None => YarpConfig::default(),
    };
    if let Some(n) = &args.yarp_nameserver {
        cfg.nameserver = n.clone();
    }
    if let Some(r) = &args.yarp_robot {
        cfg.robot = r.clone();
    }
    if let Some(c) = &args.yarp_carrier {
        cfg.carrier = c.clone();
    }
    Ok(cfg)
}

pub fn robot(args: &BodyArgs) -> Result<Option<Box<dyn RobotDriver>>> {
    Ok(match args.robot {
        RobotKind::None => None,
        RobotKind::Sim => Some(Box::new(SimRobot::new())),
        RobotKind::Yarp => {
            let t = YarpTransport::new(yarp_config(args)?).map_err(|e| anyhow!("{e}"))?;
            let d = t.describe();
            Some(Box::new(Supervised::start(
                "yarp",
                d,
                t,
                Backoff::default(),
            )))
        }
        RobotKind::Serial => {
            let t = SerialTransport::new(
                &args.serial_port,
                args.serial_baud,
                Duration::from_millis(args.serial_timeout_ms),
            );
            let d = t.describe();
            Some(Box::new(Supervised::start(
                "serial",
                d,
                t,
                Backoff::default(),
            )))
        }
    })
}

/// The voice: Piper with espeak-ng behind it, or espeak-ng alone.
pub fn synthesizer(home: &Home, v: &VoiceArgs) -> Result<Box<dyn Synthesizer>> {
    let espeak = Box::new(Espeak::new("en-us"));
    if v.voice == VoiceKind::Espeak {
        return Ok(espeak);
    }
    let piper = (|| -> Result<Piper> {
        tutor_models::onnx::init_runtime(&model_file(home, "onnxruntime")?)
            .map_err(|e| anyhow!("{e}"))?;
        Piper::load(
            &model_file(home, "piper-joe-medium")?,
            &model_file(home, "piper-joe-medium-config")?,
            v.voice_threads,
        )
        .map_err(|e| anyhow!("{e}"))
    })();
    Ok(match piper {
        Ok(p) => Box::new(Fallback {
            primary: Box::new(p),
            secondary: espeak,
        }),
        Err(e) => {
            eprintln!("note: the Piper voice is not available ({e:#}); speaking with espeak-ng");
            espeak
        }
    })
}

pub enum Speech {
    Off,
    Robot,
    Speaker(Box<Speaker>),
}

pub fn sink(target: &str, v: &VoiceArgs) -> Result<Box<dyn AudioSink>> {
    if target == "card" {
        return Ok(Box::new(
            CardSink::open(v.audio_device.as_deref()).map_err(|e| anyhow!("{e}"))?,
        ));
    }
    match target.strip_prefix("wav:") {
        Some(p) if !p.is_empty() => {
            // Refused before any synthesis, not after the first sentence.
            tutor_engine::util::check_replaceable(Path::new(p))
                .map_err(|e| anyhow!("--speak wav:{p}: {e}"))?;
            Ok(Box::new(WavSink::new(PathBuf::from(p))))
        }
        _ => Err(anyhow!(
            "--speak {target:?}: use off, card, wav:FILE or robot"
        )),
    }
}

pub fn speech(home: &Home, args: &BodyArgs) -> Result<Speech> {
    match args.speak.as_str() {
        "off" => Ok(Speech::Off),
        "robot" => {
            if args.robot == RobotKind::None {
                return Err(anyhow!("--speak robot needs a --robot"));
            }
            Ok(Speech::Robot)
        }
        target => {
            let sink = match sink(target, &args.voice) {
                Ok(s) => s,
                Err(e) if target == "card" => {
                    eprintln!("note: {e:#}; the tutor will not be heard (try --speak wav:FILE)");
                    return Ok(Speech::Off);
                }
                Err(e) => return Err(e),
            };
            Ok(Speech::Speaker(Box::new(Speaker::new(
                synthesizer(home, &args.voice)?,
                sink,
            ))))
        }
    }
}

/// Give a runner its robot and voice.
pub fn equip<'a>(
    home: &Home,
    args: &BodyArgs,
    runner: tutor_engine::session::Runner<'a>,
) -> Result<tutor_engine::session::Runner<'a>> {
    equip_with(home, args, runner, |r| r)
}

/// As [`equip`], with the robot driver wrapped first (the console's approve
/// mode).
pub fn equip_with<'a>(
    home: &Home,
    args: &BodyArgs,
    mut runner: tutor_engine::session::Runner<'a>,
    wrap: impl FnOnce(Box<dyn RobotDriver>) -> Box<dyn RobotDriver>,
) -> Result<tutor_engine::session::Runner<'a>> {
    if let Some(r) = robot(args)? {
        runner = runner.with_robot(wrap(r));
    }
    Ok(match speech(home, args)? {
        Speech::Off => runner,
        Speech::Robot => runner.robot_speaks(),
        Speech::Speaker(s) => runner.with_speaker(*s),
    })
}
