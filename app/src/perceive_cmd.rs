//! `tutor listen` and `tutor pose`: the ear and the eye on their own.

use crate::home::Home;
use crate::senses::{ears, pose_model, SenseArgs};
use anyhow::{anyhow, Result};
use clap::Args;
use serde_json::{json, Value};
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;
use tutor_engine::agent::lang::Lang;
use tutor_engine::perception::track::Tracker;
use tutor_engine::perception::{
    FrameReader, HearingEvent, PerceptionError, Person, PoseEstimator, Transcript, VisualSource,
};
use tutor_engine::trainer::angles::{angle_deg, segment_direction, KEYPOINT_NAMES};
use tutor_engine::trainer::Joint;
use tutor_models::vision::frames::FrameFiles;

#[derive(Args)]
pub struct ListenArgs {
    /// A WAV file (any rate, any channels); absent with --mic
    #[arg(required_unless_present = "mic")]
    pub wav: Option<PathBuf>,
    /// Listen on the microphone for one utterance instead
    #[arg(long, conflicts_with = "wav")]
    pub mic: bool,
    /// Input device (a part of its name) for --mic
    #[arg(long)]
    pub device: Option<String>,
    /// Endpoint the file as if it were live: partial results and the
    /// end-of-speech to transcript latency
    #[arg(long)]
    pub stream: bool,
    /// Language (en, it); Italian needs the multilingual whisper-base
    #[arg(long)]
    pub lang: Option<Lang>,
    /// Print one JSON object: text, segments, audio_s, elapsed_s
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub senses: SenseArgs,
}

fn progress(json: bool) -> impl FnMut(&HearingEvent) {
    move |e| {
        if json {
            return;
        }
        match e {
            HearingEvent::Listening => eprintln!("(listening…)"),
            HearingEvent::Thinking { .. } => eprintln!("(thinking…)"),
            HearingEvent::Partial { text } => eprintln!("… {text}"),
            HearingEvent::Restarted { reason } => {
                eprintln!("(the speech process restarted: {reason})")
            }
            HearingEvent::SpeechStart { .. } | HearingEvent::Level { .. } => {}
        }
    }
}

/// What to do when there is no microphone: ask for the words instead.
pub fn typed_fallback(why: &str) -> Result<Option<String>> {
    eprintln!("no microphone ({why}); type what you would say instead, then Enter:");
    let mut line = String::new();
    if std::io::stdin().read_line(&mut line)? == 0 {
        return Ok(None);
    }
    Ok(Some(line.trim().to_string()))
}

pub fn listen(home: &Home, args: ListenArgs) -> Result<()> {
    let mut ear = ears(home, &args.senses, args.lang)?;
    let lang = args.lang.map(|l| l.code());
    let mut on = progress(args.json);
    let result = match &args.wav {
        Some(w) => ear.transcribe(w, lang, args.stream, &mut on),
        None => ear.listen(args.device.as_deref(), lang, 30.0, &mut on),
    };
    let (t, typed): (Transcript, bool) = match result {
        Ok(t) => (t, false),
        Err(PerceptionError::NoDevice(why)) => match typed_fallback(&why)? {
            Some(text) => (
                Transcript {
                    text,
                    segments: vec![],
                    audio_s: 0.0,
                    elapsed_s: 0.0,
                    end_to_final_s: None,
                },
                true,
            ),
            None => return Err(anyhow!("no microphone and no typed input")),
        },
        Err(e) => return Err(anyhow!("{e}")),
    };
    if args.json {
        let mut v = serde_json::to_value(&t)?;
        if typed {
            v["typed"] = json!(true);
        }
        println!("{v}");
    } else {
        println!("{}", t.text);
    }
    Ok(())
}

#[derive(Args)]
pub struct PoseArgs {
    /// An image, a directory of images, a video file or a camera (/dev/video0)
    pub source: PathBuf,
    /// Frames a second to take from a video or camera [default: the video's own]
    #[arg(long)]
    pub fps: Option<f64>,
    /// Seconds to watch a camera
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Print one JSON object a frame
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub senses: SenseArgs,
}

/// Keypoints and segment angles of one person, as JSON.
pub fn person_json(p: &Person) -> Value {
    let keypoints: Vec<Value> = p
        .keypoints
        .iter()
        .zip(KEYPOINT_NAMES)
        .map(|(k, name)| json!({"name": name, "x": round1(k.x), "y": round1(k.y), "score": round3(k.score)}))
        .collect();
    let angles: serde_json::Map<String, Value> = Joint::ALL
        .iter()
        .map(|j| {
            let a = segment_direction(&p.keypoints, *j, 0.3).map(|d| round1(angle_deg(&d)));
            (j.name().to_string(), json!(a))
        })
        .collect();
    json!({"score": round3(p.score), "bbox": [round1(p.bbox.x0), round1(p.bbox.y0), round1(p.bbox.x1), round1(p.bbox.y1)],
        "keypoints": keypoints, "angles": angles})
}

fn round1(x: f64) -> f64 {
    (x * 10.0).round() / 10.0
}

fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

pub fn pose(home: &Home, args: PoseArgs) -> Result<()> {
    let mut model = pose_model(home, &args.senses)?;
    let src = match VisualSource::guess(&args.source) {
        VisualSource::Camera { device, fps, .. } => VisualSource::Camera {
            device,
            seconds: args.seconds,
            fps: args.fps.unwrap_or(fps),
        },
        VisualSource::Video { path, .. } => VisualSource::Video {
            path,
            fps: args.fps,
        },
        VisualSource::Images { path, fps } => VisualSource::Images {
            path,
            fps: args.fps.unwrap_or(fps),
        },
    };
    let frames = FrameFiles.open(&src).map_err(|e| anyhow!("{e}"))?;
    let mut tracker = Tracker::default();
    let started = Instant::now();
    let mut model_s = 0.0;
    let mut n = 0usize;
    let stdout = std::io::stdout();
    for f in frames {
        let f = f.map_err(|e| anyhow!("{e}"))?;
        let t0 = Instant::now();
        let people = model.estimate(&f.image).map_err(|e| anyhow!("{e}"))?;
        model_s += t0.elapsed().as_secs_f64();
        n += 1;
        let tracked = tracker
            .pick(&people)
            .and_then(|p| people.iter().position(|q| std::ptr::eq(p, q)));
        let mut out = stdout.lock();
        if args.json {
            let v = json!({"frame": f.label, "t": round3(f.t), "width": f.image.width, "height": f.image.height,
                "people": people.iter().map(person_json).collect::<Vec<_>>(), "tracked": tracked});
            writeln!(out, "{v}")?;
        } else {
            writeln!(
                out,
                "{} (t={:.2}s): {} {}",
                f.label,
                f.t,
                people.len(),
                if people.len() == 1 {
                    "person"
                } else {
                    "people"
                }
            )?;
            for (i, p) in people.iter().enumerate() {
                let v = person_json(p);
                writeln!(
                    out,
                    "  person {}{} score {:.2}",
                    i + 1,
                    if tracked == Some(i) { " (tracked)" } else { "" },
                    p.score
                )?;
                for k in v["keypoints"].as_array().into_iter().flatten() {
                    writeln!(
                        out,
                        "    {:<15} x {:>7.1}  y {:>7.1}  score {:.2}",
                        k["name"].as_str().unwrap_or(""),
                        k["x"].as_f64().unwrap_or(0.0),
                        k["y"].as_f64().unwrap_or(0.0),
                        k["score"].as_f64().unwrap_or(0.0)
                    )?;
                }
                let angles: Vec<String> = v["angles"]
                    .as_object()
                    .into_iter()
                    .flatten()
                    .map(|(j, a)| match a.as_f64() {
                        Some(a) => format!("{j} {a:.0}°"),
                        None => format!("{j} -"),
                    })
                    .collect();
                writeln!(out, "    angles: {}", angles.join(", "))?;
            }
        }
    }
    let wall = started.elapsed().as_secs_f64();
    eprintln!(
        "{n} frame(s) with {}: {:.1} frames/s overall, {:.1} ms a frame in the model",
        model.name(),
        if wall > 0.0 { n as f64 / wall } else { 0.0 },
        if n > 0 {
            model_s * 1000.0 / n as f64
        } else {
            0.0
        }
    );
    Ok(())
}
