//! `tutor pose`: the eye on its own.

use crate::wiring::home::Home;
use crate::wiring::senses::{pose_model, SenseArgs};
use anyhow::{anyhow, Result};
use clap::Args;
use serde_json::{json, Value};
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;
use tutor_engine::perception::track::Tracker;
use tutor_engine::perception::{FrameReader, Person, PoseEstimator, VisualSource};
use tutor_engine::trainer::angles::{angle_deg, segment_direction, KEYPOINT_NAMES};
use tutor_engine::trainer::Joint;
use tutor_models::vision::frames::FrameFiles;

#[derive(Args)]
pub struct PoseArgs {
    /// An image, a directory of images, a video file or a camera (/dev/video0)
    pub source: PathBuf,
    /// Frames a second to take from a video or camera, in (0, 120] [default: the video's own]
    #[arg(long, value_parser = fps_flag)]
    pub fps: Option<f64>,
    /// Seconds to watch a camera, in (0, 86400]
    #[arg(long, default_value_t = 10.0, value_parser = seconds_flag)]
    pub seconds: f64,
    /// Print one JSON object a frame
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub senses: SenseArgs,
}

fn fps_flag(text: &str) -> Result<f64, String> {
    crate::wiring::engine::positive_up_to(
        text,
        "frames a second",
        tutor_engine::trainer::synth::MAX_SYNTH_FPS,
    )
}

fn seconds_flag(text: &str) -> Result<f64, String> {
    crate::wiring::engine::positive_up_to(
        text,
        "seconds",
        tutor_engine::trainer::synth::MAX_SYNTH_SECONDS,
    )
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

pub fn run(home: &Home, args: PoseArgs) -> Result<()> {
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
