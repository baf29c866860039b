//! BlazeFace, the back-camera (full-range, 256×256) model from MediaPipe:
//! face boxes and six keypoints (eyes, nose tip, mouth, ears).

use super::image_ops::letterbox;
use crate::onnx::{load_session, model_err};
use ort::session::Session;
use ort::value::Tensor;
use std::path::Path;
use tutor_engine::perception::{BBox, Image, PerceptionError};

const SIDE: usize = 256;

/// A detected face in source pixels. Keypoints: the subject's right eye,
/// left eye, nose tip, mouth centre, right ear, left ear.
#[derive(Debug, Clone)]
pub struct Detection {
    pub bbox: BBox,
    pub score: f64,
    pub keypoints: [(f64, f64); 6],
}

pub struct BlazeFace {
    session: Session,
    anchors: Vec<(f64, f64)>,
    pub min_score: f64,
}

/// The SSD anchors of the back model: a 16×16 grid with two anchors a cell,
/// then an 8×8 grid with six, centred in their cells.
fn anchors() -> Vec<(f64, f64)> {
    let mut a = Vec::with_capacity(896);
    for (grid, per) in [(16usize, 2usize), (8, 6)] {
        for y in 0..grid {
            for x in 0..grid {
                for _ in 0..per {
                    a.push((
                        (x as f64 + 0.5) / grid as f64,
                        (y as f64 + 0.5) / grid as f64,
                    ));
                }
            }
        }
    }
    a
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x.clamp(-100.0, 100.0)).exp())
}

impl BlazeFace {
    pub fn load(model: &Path, threads: usize) -> Result<Self, PerceptionError> {
        Ok(BlazeFace {
            session: load_session(model, threads)?,
            anchors: anchors(),
            min_score: 0.6,
        })
    }

    /// Faces, best first, after non-maximum suppression.
    pub fn detect(&mut self, image: &Image) -> Result<Vec<Detection>, PerceptionError> {
        let lb = letterbox(image, SIDE as u32);
        let input: Vec<f32> = lb.rgb.iter().map(|v| *v as f32 / 127.5 - 1.0).collect();
        let input = Tensor::from_array(([1usize, SIDE, SIDE, 3], input)).map_err(model_err)?;
        let out = self.session.run(ort::inputs![input]).map_err(model_err)?;
        // Outputs by shape: scores [1,N,1] and boxes [1,N,16] for N = 512, 384.
        let mut scores: Vec<(usize, Vec<f32>)> = vec![];
        let mut boxes: Vec<(usize, Vec<f32>)> = vec![];
        for (_, v) in out.iter() {
            let (shape, data) = v.try_extract_tensor::<f32>().map_err(model_err)?;
            let n = shape[1] as usize;
            match shape[2] {
                1 => scores.push((n, data.to_vec())),
                16 => boxes.push((n, data.to_vec())),
                _ => {
                    return Err(PerceptionError::Model(format!(
                        "unexpected BlazeFace output {shape:?}"
                    )))
                }
            }
        }
        // The 16×16 grid (512 anchors) comes first in anchor order.
        scores.sort_by_key(|s| std::cmp::Reverse(s.0));
        boxes.sort_by_key(|s| std::cmp::Reverse(s.0));
        let scores: Vec<f32> = scores.into_iter().flat_map(|s| s.1).collect();
        let boxes: Vec<f32> = boxes.into_iter().flat_map(|s| s.1).collect();
        if scores.len() != self.anchors.len() || boxes.len() != self.anchors.len() * 16 {
            return Err(PerceptionError::Model(
                "BlazeFace outputs do not match its anchors".into(),
            ));
        }
        let s = SIDE as f64;
        let mut found: Vec<Detection> = vec![];
        for (i, (ax, ay)) in self.anchors.iter().enumerate() {
            let score = sigmoid(scores[i] as f64);
            if score < self.min_score {
                continue;
            }
            let r = &boxes[i * 16..i * 16 + 16];
            let cx = ax + r[0] as f64 / s;
            let cy = ay + r[1] as f64 / s;
            let (w, h) = (r[2] as f64 / s, r[3] as f64 / s);
            let to_src = |x: f64, y: f64| lb.to_source(x * s, y * s);
            let (x0, y0) = to_src(cx - w / 2.0, cy - h / 2.0);
            let (x1, y1) = to_src(cx + w / 2.0, cy + h / 2.0);
            let mut keypoints = [(0.0, 0.0); 6];
            for (k, kp) in keypoints.iter_mut().enumerate() {
                *kp = to_src(ax + r[4 + 2 * k] as f64 / s, ay + r[5 + 2 * k] as f64 / s);
            }
            found.push(Detection {
                bbox: BBox { x0, y0, x1, y1 },
                score,
                keypoints,
            });
        }
        found.sort_by(|a, b| b.score.total_cmp(&a.score));
        let mut kept: Vec<Detection> = vec![];
        for d in found {
            if kept.iter().all(|k| k.bbox.iou(&d.bbox) < 0.3) {
                kept.push(d);
            }
        }
        Ok(kept)
    }
}
