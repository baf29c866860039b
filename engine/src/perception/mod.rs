//! Perception as event sources: hearing (speech to text), seeing (pose
//! keypoints) and recognising (face embeddings). Each sense is a trait so the
//! engine never links a model: the real adapters live in `tutor-models` (pose,
//! faces) and in the `tutor-stt` child process (speech), and the fakes in
//! [`crate::testing`] stand in for them in tests.

pub mod faces;
pub mod stt_child;
pub mod track;
pub mod watch;
pub mod wer;

use crate::trainer::Keypoint;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum PerceptionError {
    /// No microphone or camera: the caller falls back (typed input, no pose).
    #[error("{0}")]
    NoDevice(String),
    #[error("{what}: {message}")]
    BadInput { what: String, message: String },
    #[error("{0}")]
    Model(String),
    /// The speech process could not be started or kept alive.
    #[error("speech process: {0}")]
    Child(String),
    #[error("{0}")]
    NoSpeech(String),
}

impl PerceptionError {
    pub fn bad(what: impl std::fmt::Display, message: impl std::fmt::Display) -> Self {
        PerceptionError::BadInput {
            what: what.to_string(),
            message: message.to_string(),
        }
    }
}

/// An RGB frame, 8 bits a channel, row-major.
#[derive(Clone)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl std::fmt::Debug for Image {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Image({}x{})", self.width, self.height)
    }
}

impl Image {
    pub fn new(width: u32, height: u32, rgb: Vec<u8>) -> Self {
        debug_assert_eq!(rgb.len(), (width * height * 3) as usize);
        Image { width, height, rgb }
    }

    pub fn blank(width: u32, height: u32) -> Self {
        Image::new(width, height, vec![0; (width * height * 3) as usize])
    }
}

/// A box in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BBox {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
}

impl BBox {
    pub fn area(&self) -> f64 {
        (self.x1 - self.x0).max(0.0) * (self.y1 - self.y0).max(0.0)
    }

    pub fn centre(&self) -> (f64, f64) {
        ((self.x0 + self.x1) / 2.0, (self.y0 + self.y1) / 2.0)
    }

    pub fn iou(&self, o: &BBox) -> f64 {
        let i = BBox {
            x0: self.x0.max(o.x0),
            y0: self.y0.max(o.y0),
            x1: self.x1.min(o.x1),
            y1: self.y1.min(o.y1),
        }
        .area();
        let u = self.area() + o.area() - i;
        if u <= 0.0 {
            0.0
        } else {
            i / u
        }
    }
}

/// One person the pose model found: 17 COCO keypoints in pixels.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Person {
    pub keypoints: [Keypoint; 17],
    pub score: f64,
    pub bbox: BBox,
}

pub trait PoseEstimator {
    fn name(&self) -> String;
    fn estimate(&mut self, image: &Image) -> Result<Vec<Person>, PerceptionError>;
}

/// Why a face image is or is not good enough to remember someone by.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct FaceQuality {
    /// Face width in the source image, pixels.
    pub size_px: f64,
    /// Variance of the Laplacian of the aligned grey face: low is blurred.
    pub sharpness: f64,
    /// 1 when the nose sits midway between the eyes, 0 in profile.
    pub frontal: f64,
}

/// A detected, aligned and embedded face.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FaceObservation {
    pub bbox: BBox,
    pub score: f64,
    pub embedding: Vec<f32>,
    pub quality: FaceQuality,
}

pub trait FaceEncoder {
    fn name(&self) -> String;
    /// Every face in the image, largest first.
    fn observe(&mut self, image: &Image) -> Result<Vec<FaceObservation>, PerceptionError>;
}

/// Where frames come from.
#[derive(Debug, Clone, PartialEq)]
pub enum VisualSource {
    /// One image file, or a directory of them in name order, `fps` apart.
    Images { path: PathBuf, fps: f64 },
    /// A video file; `fps` resamples it (default: the file's own rate).
    Video { path: PathBuf, fps: Option<f64> },
    /// A V4L2 camera such as /dev/video0, for `seconds`.
    Camera {
        device: String,
        seconds: f64,
        fps: f64,
    },
}

impl VisualSource {
    /// An image, directory, video file or /dev/video* device, by its path.
    pub fn guess(path: &Path) -> VisualSource {
        let s = path.to_string_lossy();
        if s.starts_with("/dev/video") {
            return VisualSource::Camera {
                device: s.into_owned(),
                seconds: 10.0,
                fps: 15.0,
            };
        }
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_lowercase())
            .unwrap_or_default();
        if path.is_dir() || IMAGE_EXTS.contains(&ext.as_str()) {
            VisualSource::Images {
                path: path.into(),
                fps: 1.0,
            }
        } else {
            VisualSource::Video {
                path: path.into(),
                fps: None,
            }
        }
    }
}

pub const IMAGE_EXTS: &[&str] = &["jpg", "jpeg", "png"];

pub struct VideoFrame {
    /// Seconds from the start of the source.
    pub t: f64,
    pub image: Image,
    /// The file name, or the frame number.
    pub label: String,
}

pub type Frames = Box<dyn Iterator<Item = Result<VideoFrame, PerceptionError>>>;

pub trait FrameReader {
    fn open(&mut self, source: &VisualSource) -> Result<Frames, PerceptionError>;
}

/// What the ear reports while a turn is under way, so the operator (and the
/// user) sees at once that the tutor is listening and then thinking.
#[derive(Debug, Clone, PartialEq)]
pub enum HearingEvent {
    Listening,
    SpeechStart {
        t: f64,
    },
    Partial {
        text: String,
    },
    /// The microphone's loudness (dBFS) while listening.
    Level {
        dbfs: f64,
    },
    Thinking {
        t: f64,
    },
    /// The speech process died and was started again; the request is resent.
    Restarted {
        reason: String,
    },
}

/// One piece of a transcript: the speech protocol's type, so the child's
/// `final` events read straight into a [`Transcript`].
pub use tutor_stt_protocol::Segment;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Transcript {
    pub text: String,
    pub segments: Vec<Segment>,
    pub audio_s: f64,
    pub elapsed_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_to_final_s: Option<f64>,
    /// Of `end_to_final_s`, the final transcription pass.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub final_s: Option<f64>,
}

pub trait SpeechToText {
    fn name(&self) -> String;
    /// A WAV file. `stream`: endpoint it as if live (partials, latency).
    fn transcribe(
        &mut self,
        wav: &Path,
        lang: Option<&str>,
        stream: bool,
        on: &mut dyn FnMut(&HearingEvent),
    ) -> Result<Transcript, PerceptionError>;
    /// A WAV file recorded while the tutor's voice (`voice`, a WAV file)
    /// played from `at_s` seconds into it: the voice is taken out of the
    /// recording before anything is heard. An ear that cannot says so.
    fn transcribe_over_voice(
        &mut self,
        wav: &Path,
        voice: &Path,
        at_s: f64,
        lang: Option<&str>,
        stream: bool,
        on: &mut dyn FnMut(&HearingEvent),
    ) -> Result<Transcript, PerceptionError> {
        let _ = (wav, voice, at_s, lang, stream, on);
        Err(PerceptionError::NoDevice(format!(
            "{} cannot take the tutor's voice out of a recording",
            self.name()
        )))
    }
    /// What the loudspeaker plays, for an ear that takes the tutor's voice
    /// out of what the microphone hears while it plays (and so can listen
    /// over it: a user who talks over the tutor is heard). `None`: this ear
    /// cannot, and must not listen while the voice plays. (An ear started
    /// with `--no-echo-cancel`, the reference run, still offers one.)
    fn voice_tap(&self) -> Option<std::sync::Arc<dyn crate::voice::PlaybackTap>> {
        None
    }
    /// One utterance from a microphone.
    fn listen(
        &mut self,
        device: Option<&str>,
        lang: Option<&str>,
        max_wait_s: f64,
        on: &mut dyn FnMut(&HearingEvent),
    ) -> Result<Transcript, PerceptionError>;
}

/// The senses a session runs with; any may be absent.
#[derive(Default)]
pub struct Senses {
    pub ears: Option<Box<dyn SpeechToText>>,
    pub pose: Option<Box<dyn PoseEstimator>>,
    pub faces: Option<Box<dyn FaceEncoder>>,
    pub frames: Option<Box<dyn FrameReader>>,
    pub face_db: Option<faces::FaceDb>,
}
