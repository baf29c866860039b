//! FAKE senses for tests: named as fakes, used only by tests or an explicit
//! flag. Each gives back what it was given, in order, and fails when it runs
//! out, so a test that asks for more than it scripted fails.

use crate::perception::{
    FaceEncoder, FaceObservation, FrameReader, Frames, HearingEvent, Image, PerceptionError,
    Person, PoseEstimator, Segment, SpeechToText, Transcript, VideoFrame, VisualSource,
};
use std::collections::VecDeque;
use std::path::Path;

/// FAKE speech to text: returns the scripted transcripts in order.
pub struct FakeSpeech {
    texts: VecDeque<String>,
}

impl FakeSpeech {
    pub fn new(texts: impl IntoIterator<Item = impl Into<String>>) -> Self {
        FakeSpeech {
            texts: texts.into_iter().map(Into::into).collect(),
        }
    }

    fn next(&mut self, on: &mut dyn FnMut(&HearingEvent)) -> Result<Transcript, PerceptionError> {
        let text = self
            .texts
            .pop_front()
            .ok_or_else(|| PerceptionError::Model("FakeSpeech: no transcripts left".into()))?;
        on(&HearingEvent::Listening);
        on(&HearingEvent::Thinking { t: 1.0 });
        Ok(Transcript {
            segments: vec![Segment {
                start_s: 0.0,
                end_s: 1.0,
                text: text.clone(),
            }],
            text,
            audio_s: 1.0,
            elapsed_s: 0.0,
            end_to_final_s: None,
            final_s: None,
        })
    }
}

impl SpeechToText for FakeSpeech {
    fn name(&self) -> String {
        "scripted-speech (FAKE)".into()
    }

    fn transcribe(
        &mut self,
        wav: &Path,
        _lang: Option<&str>,
        _stream: bool,
        on: &mut dyn FnMut(&HearingEvent),
    ) -> Result<Transcript, PerceptionError> {
        if !wav.exists() {
            return Err(PerceptionError::bad(wav.display(), "no such file"));
        }
        self.next(on)
    }

    fn listen(
        &mut self,
        _device: Option<&str>,
        _lang: Option<&str>,
        _max_wait_s: f64,
        on: &mut dyn FnMut(&HearingEvent),
    ) -> Result<Transcript, PerceptionError> {
        self.next(on)
    }
}

/// FAKE pose estimator: the scripted people for each frame, in order; the
/// last entry repeats.
pub struct FakePose {
    frames: VecDeque<Vec<Person>>,
    last: Vec<Person>,
}

impl FakePose {
    pub fn new(frames: Vec<Vec<Person>>) -> Self {
        FakePose {
            frames: frames.into(),
            last: vec![],
        }
    }
}

impl PoseEstimator for FakePose {
    fn name(&self) -> String {
        "scripted-pose (FAKE)".into()
    }

    fn estimate(&mut self, _image: &Image) -> Result<Vec<Person>, PerceptionError> {
        if let Some(f) = self.frames.pop_front() {
            self.last = f;
        }
        Ok(self.last.clone())
    }
}

/// FAKE face encoder: the scripted observations for each image, in order.
pub struct FakeFaces {
    images: VecDeque<Vec<FaceObservation>>,
}

impl FakeFaces {
    pub fn new(images: Vec<Vec<FaceObservation>>) -> Self {
        FakeFaces {
            images: images.into(),
        }
    }
}

impl FaceEncoder for FakeFaces {
    fn name(&self) -> String {
        "scripted-faces (FAKE)".into()
    }

    fn observe(&mut self, _image: &Image) -> Result<Vec<FaceObservation>, PerceptionError> {
        Ok(self.images.pop_front().unwrap_or_default())
    }
}

/// FAKE frames: `count` blank images `1/fps` apart for any source.
pub struct FakeFrames {
    pub count: usize,
    pub fps: f64,
}

impl FrameReader for FakeFrames {
    fn open(&mut self, _source: &VisualSource) -> Result<Frames, PerceptionError> {
        let fps = self.fps;
        Ok(Box::new((0..self.count).map(move |i| {
            Ok(VideoFrame {
                t: i as f64 / fps,
                image: Image::blank(64, 64),
                label: format!("blank {i}"),
            })
        })))
    }
}
