//! `tutor bench perception`: speech real-time factor and end-of-speech
//! latency, pose frames a second, face identification per frame, on the
//! real models. Speech is made by espeak-ng from the test sentences; the
//! photos come from `tutor models fetch --with photos`.

use crate::wiring::home::Home;
use crate::wiring::senses::{face_model, model_file, pose_model, stt_command, SenseArgs};
use anyhow::{anyhow, Context, Result};
use std::path::Path;
use std::time::Instant;
use tutor_engine::perception::faces::{FaceDb, QualityGate};
use tutor_engine::perception::stt_child::SttChild;
use tutor_engine::perception::wer::wer;
use tutor_engine::perception::{FaceEncoder, PoseEstimator, SpeechToText};
use tutor_engine::session::Percentiles;
use tutor_models::vision::image_ops::load;

fn sentences() -> Result<Vec<String>> {
    let p = Path::new("data/speech/sentences.en.txt");
    let text = std::fs::read_to_string(p)
        .with_context(|| format!("{} (run from the repository root)", p.display()))?;
    Ok(text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(String::from)
        .collect())
}

pub fn run(home: &Home, args: &SenseArgs, frames: usize, speech: bool) -> Result<()> {
    let tmp = std::env::temp_dir().join(format!("tutor-bench-perception-{}", std::process::id()));
    std::fs::create_dir_all(&tmp)?;
    let result = (if speech {
        bench_speech(home, args, &tmp)
    } else {
        Ok(())
    })
    .and_then(|_| bench_vision(home, args, frames, &tmp));
    let _ = std::fs::remove_dir_all(&tmp);
    result
}

fn bench_speech(home: &Home, args: &SenseArgs, tmp: &Path) -> Result<()> {
    let refs = sentences()?;
    let mut wavs = vec![];
    for (i, s) in refs.iter().enumerate() {
        let w = tmp.join(format!("s{i:02}.wav"));
        super::espeak("en-us", 150, s, &w)?;
        wavs.push(w);
    }
    // tiny.en with whisper's full 30 s window is the reference the cut
    // window is measured against; the 6 s floor beside the default (10 s).
    for (id, full, floor) in [
        ("whisper-tiny.en", false, None),
        ("whisper-tiny.en", false, Some(6.0)),
        ("whisper-tiny.en", true, None),
        ("whisper-base", false, None),
    ] {
        let a = SenseArgs {
            stt_model: Some(id.into()),
            stt_window_floor_s: floor.or(args.stt_window_floor_s),
            ..args.clone()
        };
        let mut cmd = stt_command(home, &a, None)?;
        if full {
            cmd.args.push("--full-window".into());
        }
        let mut ear = SttChild::new(cmd);
        let t0 = Instant::now();
        ear.start().map_err(|e| anyhow!("{e}"))?;
        let load_s = t0.elapsed().as_secs_f64();
        let (mut audio, mut elapsed) = (0.0, 0.0);
        let mut hyps = vec![];
        let mut latency = vec![];
        for w in &wavs {
            let t = ear
                .transcribe(w, Some("en"), false, &mut |_| {})
                .map_err(|e| anyhow!("{e}"))?;
            audio += t.audio_s;
            elapsed += t.elapsed_s;
            hyps.push(t.text);
            let s = ear
                .transcribe(w, Some("en"), true, &mut |_| {})
                .map_err(|e| anyhow!("{e}"))?;
            if let Some(l) = s.end_to_final_s {
                latency.push(l * 1000.0);
            }
        }
        let w = wer(refs
            .iter()
            .map(|s| s.as_str())
            .zip(hyps.iter().map(|s| s.as_str())));
        let p = Percentiles::of(&latency);
        let id = match (full, a.stt_window_floor_s) {
            (true, _) => format!("{id} (30 s window)"),
            (false, Some(f)) => format!("{id} ({f} s floor)"),
            (false, None) => id.to_string(),
        };
        println!(
            "stt {id:<31} threads {}  RTF {:.3} ({:.1} s audio in {:.1} s)  WER {:.1}%  end-of-speech→final median {:.0} ms p95 {:.0} ms (incl. {:.0} ms VAD hangover)  load {:.2} s",
            a.sense_threads,
            elapsed / audio,
            audio,
            elapsed,
            w * 100.0,
            p.median,
            p.p95,
            700.0,
            load_s
        );
    }

    Ok(())
}

fn bench_vision(home: &Home, args: &SenseArgs, frames: usize, tmp: &Path) -> Result<()> {
    let photo = load(
        &model_file(home, "photo-messi5")
            .context("the test photos: tutor models fetch --with photos")?,
    )
    .map_err(|e| anyhow!("{e}"))?;
    for side in [256u32, 320, 384] {
        let a = SenseArgs {
            pose_size: side,
            ..args.clone()
        };
        let mut m = pose_model(home, &a)?;
        m.estimate(&photo).map_err(|e| anyhow!("{e}"))?;
        let t0 = Instant::now();
        for _ in 0..frames {
            m.estimate(&photo).map_err(|e| anyhow!("{e}"))?;
        }
        let s = t0.elapsed().as_secs_f64();
        println!(
            "pose movenet-multipose@{side:<4} threads {}  {:.1} frames/s  ({:.1} ms a frame incl. letterbox, {}x{} source, {frames} frames)",
            a.sense_threads,
            frames as f64 / s,
            s * 1000.0 / frames as f64,
            photo.width,
            photo.height
        );
    }

    // Faces: detect, align, embed, identify against a database of one.
    let mut enc = face_model(home, args)?;
    let obama = load(&model_file(home, "photo-obama")?).map_err(|e| anyhow!("{e}"))?;
    let probe = load(&model_file(home, "photo-obama2")?).map_err(|e| anyhow!("{e}"))?;
    let mut db = FaceDb::open(&tmp.join("faces"), "bench").map_err(|e| anyhow!("{e}"))?;
    let seen = enc.observe(&obama).map_err(|e| anyhow!("{e}"))?;
    db.enroll(
        "Obama",
        &seen,
        &QualityGate {
            min_size_px: 0.0,
            min_sharpness: 0.0,
            min_frontal: 0.0,
        },
    )
    .map_err(|e| anyhow!("{e}"))?;
    let t0 = Instant::now();
    let n = frames.max(1);
    let mut last = None;
    for _ in 0..n {
        let o = enc.observe(&probe).map_err(|e| anyhow!("{e}"))?;
        last = o.first().map(|f| db.identify(&f.embedding));
    }
    let s = t0.elapsed().as_secs_f64();
    println!(
        "face blazeface+dlib-resnet threads {}  {:.1} ms a frame to detect, align, embed and identify ({}x{} photo, {n} frames): {:?}",
        args.sense_threads,
        s * 1000.0 / n as f64,
        probe.width,
        probe.height,
        last
    );
    pose_and_faces(home, args, frames, &photo, &probe, &mut enc)
}

/// A live camera during a pose: every frame through the pose model and, as
/// the session does it, a look for faces when one is due (every
/// `LOOK_EVERY_POSE_S` of stream time, never more often than five times a
/// look's cost). The pose alone is measured in the same run as the
/// reference; a look's latency is the identification latency.
fn pose_and_faces(
    home: &Home,
    args: &SenseArgs,
    frames: usize,
    body: &tutor_engine::perception::Image,
    face: &tutor_engine::perception::Image,
    enc: &mut dyn tutor_engine::perception::FaceEncoder,
) -> Result<()> {
    use tutor_engine::perception::watch::{next_look, LOOK_EVERY_POSE_S, LOOK_EVERY_S};
    let mut m = pose_model(home, args)?;
    let fps = 15.0;
    let n = frames.max(15);
    // None: the pose alone; Some(posing): looks as the session takes them
    // from a camera, during a pose or between poses.
    for mode in [None, Some(true), Some(false)] {
        let mut next = 0.0;
        let mut looks = vec![];
        let t0 = Instant::now();
        for i in 0..n {
            m.estimate(body).map_err(|e| anyhow!("{e}"))?;
            let t = i as f64 / fps;
            if let Some(posing) = mode.filter(|_| t >= next) {
                let l0 = Instant::now();
                enc.observe(face).map_err(|e| anyhow!("{e}"))?;
                let ms = l0.elapsed().as_secs_f64() * 1000.0;
                looks.push(ms);
                next = next_look(t, posing, true, ms);
            }
        }
        let s = t0.elapsed().as_secs_f64();
        let p = Percentiles::of(&looks);
        match mode {
            None => println!(
                "pose+faces  pose alone (reference)      {:.1} frames/s ({n} frames)",
                n as f64 / s
            ),
            Some(posing) => println!(
                "pose+faces  a look every {:.1} s of stream {:.1} frames/s ({n} frames); {} looks, identification median {:.1} ms, p95 {:.1} ms",
                if posing { LOOK_EVERY_POSE_S } else { LOOK_EVERY_S },
                n as f64 / s,
                looks.len(),
                p.median,
                p.p95
            ),
        }
    }
    Ok(())
}
