//! Frames from image files, a directory of images, a video file or a V4L2
//! camera. Video and camera frames are decoded by ffmpeg, piped as raw RGB,
//! so no codec is linked into the tutor.

use super::image_ops::load;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use tutor_engine::perception::{
    FrameReader, Frames, Image, PerceptionError, VideoFrame, VisualSource, IMAGE_EXTS,
};

#[derive(Default)]
pub struct FrameFiles;

fn images_in(path: &Path) -> Result<Vec<PathBuf>, PerceptionError> {
    if path.is_file() {
        return Ok(vec![path.into()]);
    }
    if !path.is_dir() {
        return Err(PerceptionError::bad(
            path.display(),
            "no such image file or directory",
        ));
    }
    let mut v: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(|e| PerceptionError::bad(path.display(), e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .map(|e| IMAGE_EXTS.contains(&e.to_string_lossy().to_lowercase().as_str()))
                .unwrap_or(false)
        })
        .collect();
    v.sort();
    if v.is_empty() {
        return Err(PerceptionError::bad(
            path.display(),
            "no .jpg or .png images in this directory",
        ));
    }
    Ok(v)
}

/// Width, height and frame rate of a video's first stream, by ffprobe.
fn probe(path: &Path) -> Result<(u32, u32, f64), PerceptionError> {
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-show_entries",
            "stream=width,height,r_frame_rate",
            "-of",
            "csv=p=0",
        ])
        .arg(path)
        .output()
        .map_err(|e| {
            PerceptionError::bad(
                path.display(),
                format!("cannot run ffprobe ({e}); install ffmpeg (./setup.sh does)"),
            )
        })?;
    let text = String::from_utf8_lossy(&out.stdout);
    let f: Vec<&str> = text.trim().split(',').collect();
    if !out.status.success() || f.len() < 3 {
        return Err(PerceptionError::bad(
            path.display(),
            format!(
                "not a video ffmpeg can read: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ),
        ));
    }
    let w = f[0]
        .parse()
        .map_err(|_| PerceptionError::bad(path.display(), "no width"))?;
    let h = f[1]
        .parse()
        .map_err(|_| PerceptionError::bad(path.display(), "no height"))?;
    let fps = match f[2].split_once('/') {
        Some((a, b)) => a.parse::<f64>().unwrap_or(0.0) / b.parse::<f64>().unwrap_or(1.0).max(1.0),
        None => f[2].parse().unwrap_or(0.0),
    };
    Ok((w, h, if fps > 0.0 { fps } else { 25.0 }))
}

struct Piped {
    child: Child,
    width: u32,
    height: u32,
    fps: f64,
    n: usize,
    what: String,
}

impl Iterator for Piped {
    type Item = Result<VideoFrame, PerceptionError>;

    fn next(&mut self) -> Option<Self::Item> {
        let mut buf = vec![0u8; (self.width * self.height * 3) as usize];
        let out = self.child.stdout.as_mut()?;
        match out.read_exact(&mut buf) {
            Ok(()) => {
                let t = self.n as f64 / self.fps;
                self.n += 1;
                Some(Ok(VideoFrame {
                    t,
                    image: Image::new(self.width, self.height, buf),
                    label: format!("{}#{}", self.what, self.n - 1),
                }))
            }
            Err(_) => {
                let status = self.child.wait().ok();
                if self.n == 0 && !status.map(|s| s.success()).unwrap_or(false) {
                    let mut err = String::new();
                    if let Some(mut e) = self.child.stderr.take() {
                        let _ = e.read_to_string(&mut err);
                    }
                    self.n = usize::MAX / 2;
                    return Some(Err(PerceptionError::bad(
                        &self.what,
                        format!("ffmpeg gave no frames: {}", err.trim()),
                    )));
                }
                None
            }
        }
    }
}

impl Drop for Piped {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn ffmpeg(
    input: &[String],
    vf: &str,
    what: &str,
    w: u32,
    h: u32,
    fps: f64,
) -> Result<Frames, PerceptionError> {
    let child = Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin"])
        .args(input)
        .args(["-vf", vf, "-f", "rawvideo", "-pix_fmt", "rgb24", "-"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            PerceptionError::bad(
                what,
                format!("cannot run ffmpeg ({e}); install ffmpeg (./setup.sh does)"),
            )
        })?;
    Ok(Box::new(Piped {
        child,
        width: w,
        height: h,
        fps,
        n: 0,
        what: what.into(),
    }))
}

impl FrameReader for FrameFiles {
    fn open(&mut self, source: &VisualSource) -> Result<Frames, PerceptionError> {
        match source {
            VisualSource::Images { path, fps } => {
                let files = images_in(path)?;
                let fps = *fps;
                Ok(Box::new(files.into_iter().enumerate().map(
                    move |(i, p)| {
                        Ok(VideoFrame {
                            t: i as f64 / fps,
                            image: load(&p)?,
                            label: p.display().to_string(),
                        })
                    },
                )))
            }
            VisualSource::Video { path, fps } => {
                if !path.is_file() {
                    return Err(PerceptionError::bad(path.display(), "no such video file"));
                }
                let (w, h, native) = probe(path)?;
                let rate = fps.unwrap_or(native);
                let input = vec!["-i".to_string(), path.display().to_string()];
                ffmpeg(
                    &input,
                    &format!("fps={rate}"),
                    &path.display().to_string(),
                    w,
                    h,
                    rate,
                )
            }
            VisualSource::Camera {
                device,
                seconds,
                fps,
            } => {
                if !Path::new(device).exists() {
                    return Err(PerceptionError::NoDevice(format!("no camera at {device}")));
                }
                // Scaled to a known size: cameras pick their own.
                let input = vec![
                    "-f".into(),
                    "v4l2".into(),
                    "-framerate".into(),
                    fps.to_string(),
                    "-t".into(),
                    seconds.to_string(),
                    "-i".into(),
                    device.clone(),
                ];
                ffmpeg(
                    &input,
                    &format!("fps={fps},scale=640:480"),
                    device,
                    640,
                    480,
                    *fps,
                )
            }
        }
    }
}
