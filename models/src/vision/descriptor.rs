//! Face embeddings: BlazeFace finds the face, a similarity transform puts
//! the eyes and mouth where dlib's face chips have them, and the dlib ResNet
//! (ONNX, built by models/convert/faceapi_onnx.py) gives 128 numbers whose
//! Euclidean distance tells people apart.

use super::blazeface::{BlazeFace, Detection};
use super::image_ops::{sharpness, warp, Similarity};
use crate::onnx::{load_session, model_err};
use ort::session::Session;
use ort::value::Tensor;
use std::path::Path;
use tutor_engine::perception::{FaceEncoder, FaceObservation, FaceQuality, Image, PerceptionError};

pub const CHIP: u32 = 150;
/// dlib's mean face (get_face_chip_details, padding 0.25) in a 150 px chip:
/// the centres of the eye contours and of the outer lip contour, as the
/// person's right eye (image left), left eye, mouth.
const TEMPLATE: [(f64, f64); 3] = [(47.55, 46.60), (100.48, 46.60), (74.01, 106.57)];

pub struct FaceNet {
    detector: BlazeFace,
    session: Session,
}

/// The model name stored with embeddings: others are not comparable.
pub const MODEL: &str = "dlib-resnet-v1@blazeface-align";

impl FaceNet {
    pub fn load(
        detector: &Path,
        descriptor: &Path,
        threads: usize,
    ) -> Result<Self, PerceptionError> {
        Ok(FaceNet {
            detector: BlazeFace::load(detector, threads)?,
            session: load_session(descriptor, threads)?,
        })
    }

    /// The aligned chip (RGB f32 0–255) of a detection, and its quality.
    pub fn chip(image: &Image, d: &Detection) -> (Vec<f32>, FaceQuality) {
        let [re, le, nose, mouth, _, _] = d.keypoints;
        let to_chip = Similarity::fit(&[re, le, mouth], &TEMPLATE);
        let chip = warp(image, &to_chip.inverse(), CHIP);
        // Frontal: the nose tip halfway between the eyes (in chip space,
        // where roll is already undone).
        let (nx, _) = to_chip.apply(nose.0, nose.1);
        let mid = (TEMPLATE[0].0 + TEMPLATE[1].0) / 2.0;
        let half = (TEMPLATE[1].0 - TEMPLATE[0].0) / 2.0;
        let frontal = (1.0 - (nx - mid).abs() / half).clamp(0.0, 1.0);
        let q = FaceQuality {
            size_px: d.bbox.x1 - d.bbox.x0,
            sharpness: sharpness(&chip, CHIP as usize),
            frontal,
        };
        (chip, q)
    }

    pub fn embed(&mut self, chips: &[&[f32]]) -> Result<Vec<Vec<f32>>, PerceptionError> {
        if chips.is_empty() {
            return Ok(vec![]);
        }
        let c = CHIP as usize;
        let data: Vec<f32> = chips.iter().flat_map(|c| c.iter()).copied().collect();
        let input = Tensor::from_array(([chips.len(), c, c, 3], data)).map_err(model_err)?;
        let out = self.session.run(ort::inputs![input]).map_err(model_err)?;
        let (_, d) = out[0].try_extract_tensor::<f32>().map_err(model_err)?;
        Ok(d.chunks(128).map(|v| v.to_vec()).collect())
    }
}

impl FaceEncoder for FaceNet {
    fn name(&self) -> String {
        MODEL.into()
    }

    fn observe(&mut self, image: &Image) -> Result<Vec<FaceObservation>, PerceptionError> {
        let mut dets = self.detector.detect(image)?;
        dets.sort_by(|a, b| b.bbox.area().total_cmp(&a.bbox.area()));
        let chips: Vec<(Vec<f32>, FaceQuality)> =
            dets.iter().map(|d| Self::chip(image, d)).collect();
        let emb = self.embed(&chips.iter().map(|c| c.0.as_slice()).collect::<Vec<_>>())?;
        Ok(dets
            .into_iter()
            .zip(chips)
            .zip(emb)
            .map(|((d, (_, quality)), embedding)| FaceObservation {
                bbox: d.bbox,
                score: d.score,
                embedding,
                quality,
            })
            .collect())
    }
}
