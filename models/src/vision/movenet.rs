//! MoveNet MultiPose Lightning (converted from the TFLite file in its npm
//! package): up to six people, 17 COCO keypoints each.

use super::image_ops::letterbox;
use crate::onnx::{load_session, model_err};
use ort::session::Session;
use ort::value::Tensor;
use std::path::Path;
use tutor_engine::perception::{BBox, Image, PerceptionError, Person, PoseEstimator};
use tutor_engine::trainer::Keypoint;

pub struct MoveNet {
    session: Session,
    /// Input side in pixels, a multiple of 32. 256 is the speed target.
    pub side: u32,
    /// People whose detection score is below this are dropped.
    pub min_person_score: f64,
}

impl MoveNet {
    pub fn load(model: &Path, side: u32, threads: usize) -> Result<Self, PerceptionError> {
        if !side.is_multiple_of(32) || side < 128 {
            return Err(PerceptionError::bad(
                "pose input size",
                format!("{side}: must be a multiple of 32, at least 128"),
            ));
        }
        Ok(MoveNet {
            session: load_session(model, threads)?,
            side,
            min_person_score: 0.2,
        })
    }
}

impl PoseEstimator for MoveNet {
    fn name(&self) -> String {
        format!("movenet-multipose-lightning@{}", self.side)
    }

    fn estimate(&mut self, image: &Image) -> Result<Vec<Person>, PerceptionError> {
        let mut lb = letterbox(image, self.side);
        let s = self.side as usize;
        let input = Tensor::from_array(([1usize, s, s, 3], std::mem::take(&mut lb.rgb)))
            .map_err(model_err)?;
        let out = self.session.run(ort::inputs![input]).map_err(model_err)?;
        let (shape, data) = out[0].try_extract_tensor::<f32>().map_err(model_err)?;
        let (n, width) = (shape[1] as usize, shape[2] as usize);
        if width != 56 {
            return Err(PerceptionError::Model(format!(
                "unexpected MoveNet output shape {shape:?}"
            )));
        }
        let side = self.side as f64;
        let mut people = vec![];
        for p in data.chunks(width).take(n) {
            let score = p[55] as f64;
            if score < self.min_person_score {
                continue;
            }
            let mut keypoints = [Keypoint {
                x: 0.0,
                y: 0.0,
                score: 0.0,
            }; 17];
            for (k, kp) in keypoints.iter_mut().enumerate() {
                let (x, y) = lb.to_source(p[k * 3 + 1] as f64 * side, p[k * 3] as f64 * side);
                *kp = Keypoint {
                    x,
                    y,
                    score: p[k * 3 + 2] as f64,
                };
            }
            let (x0, y0) = lb.to_source(p[52] as f64 * side, p[51] as f64 * side);
            let (x1, y1) = lb.to_source(p[54] as f64 * side, p[53] as f64 * side);
            people.push(Person {
                keypoints,
                score,
                bbox: BBox { x0, y0, x1, y1 },
            });
        }
        people.sort_by(|a, b| b.score.total_cmp(&a.score));
        Ok(people)
    }
}
