//! The session's senses: WAV files heard as user turns, frames seen through
//! the pose model, faces identified and, at the end, enrolled.

use super::event::{FaceSeen, ThinkingStage};
use super::{Runner, SessionError, SessionEvent};
use crate::agent::tools::Tool;
use crate::perception::faces::{Identity, QualityGate};
use crate::perception::track::Tracker;
use crate::perception::{FaceObservation, HearingEvent, PerceptionError, Senses, VisualSource};
use crate::trainer::{Frame, Keypoint};
use std::path::Path;
use std::time::Instant;

/// Faces kept for enrolment, and how often frames are looked at for them.
const MAX_CANDIDATES: usize = 24;
const FACE_EVERY: usize = 5;

#[derive(Default)]
pub(super) struct Sight {
    tracker: Tracker,
    candidates: Vec<FaceObservation>,
    /// Recognised by face: there is nobody to enrol.
    known: Option<String>,
}

/// A hearing event as the session's event.
pub fn hearing_event(e: &HearingEvent, line: usize) -> SessionEvent {
    match e {
        HearingEvent::Listening => SessionEvent::Listening { line },
        HearingEvent::SpeechStart { t } => SessionEvent::SpeechStart { line, t: *t },
        HearingEvent::Partial { text } => SessionEvent::Partial {
            line,
            text: text.clone(),
        },
        HearingEvent::Level { dbfs } => SessionEvent::MicLevel { dbfs: *dbfs },
        HearingEvent::Thinking { t } => SessionEvent::Thinking {
            line,
            stage: Some(ThinkingStage::Transcribing),
            t: Some(*t),
        },
        HearingEvent::Restarted { reason } => SessionEvent::SttRestarted {
            line,
            reason: reason.clone(),
        },
    }
}

impl<'a> Runner<'a> {
    /// The senses to run with (speech, pose, faces, frames, face database).
    pub fn with_senses(mut self, senses: Senses) -> Self {
        self.senses = senses;
        self
    }

    pub fn senses_mut(&mut self) -> &mut Senses {
        &mut self.senses
    }

    fn event_err(path: &Path, line: usize, message: String) -> SessionError {
        SessionError::Event {
            path: path.into(),
            line,
            message,
        }
    }

    /// The language to ask the ear for: none before the first turn, so a
    /// multilingual model can tell for itself.
    pub fn hearing_lang(&self) -> Option<&'static str> {
        (self.tally.turns > 0).then(|| self.manager.wm.language.code())
    }

    /// Feed a transcript to the manager as a user turn; an empty one (noise,
    /// a cough) is reported and is no turn.
    pub fn heard(
        &mut self,
        line: usize,
        result: Result<crate::perception::Transcript, PerceptionError>,
        expect: Option<Tool>,
        path: &Path,
    ) -> Result<(), SessionError> {
        match result {
            Ok(t) if t.text.trim().is_empty() => self.out(SessionEvent::NotHeard {
                line,
                audio_s: t.audio_s,
            }),
            Ok(t) => {
                self.out(SessionEvent::Heard {
                    line,
                    text: t.text.clone(),
                    segments: t.segments,
                    audio_s: t.audio_s,
                    elapsed_s: t.elapsed_s,
                    end_to_final_s: t.end_to_final_s,
                    final_s: t.final_s,
                })?;
                self.say(line, &t.text, expect)
            }
            Err(e @ PerceptionError::BadInput { .. }) => {
                Err(Self::event_err(path, line, e.to_string()))
            }
            // The ear is gone for good: say so; the session (and its data) goes on.
            Err(e) => self.out(SessionEvent::HearError {
                line,
                error: e.to_string(),
            }),
        }
    }

    pub(crate) fn hear(
        &mut self,
        line: usize,
        wav: &Path,
        expect: Option<Tool>,
        stream: bool,
        path: &Path,
    ) -> Result<(), SessionError> {
        let lang = self.hearing_lang();
        let Some(mut ears) = self.senses.ears.take() else {
            return Err(Self::event_err(
                path,
                line,
                "a `hear` event needs speech to text: fetch the models (`tutor models fetch`) or pass --fake-stt".into(),
            ));
        };
        let mut events = vec![];
        let result = {
            let emit = &mut *self.emit;
            ears.transcribe(wav, lang, stream, &mut |e| {
                let ev = hearing_event(e, line);
                emit(&ev);
                events.push(ev);
            })
        };
        self.senses.ears = Some(ears);
        for ev in events {
            self.dataset.log(&ev.to_json())?;
        }
        self.heard(line, result, expect, path)
    }

    /// Frames from pixels: each through the pose model, the trainee picked
    /// out, the keypoints scored like any other frame.
    pub(crate) fn see(
        &mut self,
        src: &VisualSource,
        line: usize,
        path: &Path,
    ) -> Result<(), SessionError> {
        if self.pose.is_none() {
            return self.out(SessionEvent::Ignored {
                line: Some(line),
                reason: "frames arrived with no pose in progress".into(),
            });
        }
        let (Some(mut reader), Some(mut model)) =
            (self.senses.frames.take(), self.senses.pose.take())
        else {
            return Err(Self::event_err(
                path,
                line,
                "frames from images, video or a camera need the pose model: fetch the models (`tutor models fetch`)".into(),
            ));
        };
        let mut faces = self.senses.faces.take();
        let result = self.see_with(src, line, path, reader.as_mut(), model.as_mut(), &mut faces);
        self.senses.frames = Some(reader);
        self.senses.pose = Some(model);
        self.senses.faces = faces;
        self.dataset.flush_frames()?;
        let ev = result?;
        self.out(ev)
    }

    fn see_with(
        &mut self,
        src: &VisualSource,
        line: usize,
        path: &Path,
        reader: &mut dyn crate::perception::FrameReader,
        model: &mut dyn crate::perception::PoseEstimator,
        faces: &mut Option<Box<dyn crate::perception::FaceEncoder>>,
    ) -> Result<SessionEvent, SessionError> {
        let err = |e: PerceptionError| Self::event_err(path, line, e.to_string());
        let frames = reader.open(src).map_err(err)?;
        let base = self.clock;
        let started = Instant::now();
        let (mut n, mut missing, mut most) = (0usize, 0usize, 0usize);
        let mut model_s = 0.0;
        for fr in frames {
            let fr = fr.map_err(err)?;
            let t0 = Instant::now();
            let step = self.see_one(&fr.image, base + fr.t, n, model, faces);
            model_s += t0.elapsed().as_secs_f64();
            let (going, people) = step.map_err(err)?;
            most = most.max(people);
            missing += (people == 0) as usize;
            n += 1;
            if !going? {
                break;
            }
        }
        let wall = started.elapsed().as_secs_f64();
        Ok(SessionEvent::Vision {
            line,
            model: model.name(),
            frames: n,
            trainee_missing: missing,
            most_people: most,
            fps: if wall > 0.0 {
                (n as f64 / wall * 10.0).round() / 10.0
            } else {
                0.0
            },
            model_ms_per_frame: if n > 0 {
                (model_s * 1000.0 / n as f64 * 10.0).round() / 10.0
            } else {
                0.0
            },
        })
    }

    /// One image through the pose model (and, every few frames, the face
    /// encoder while a face is wanted), its trainee's keypoints scored.
    /// Gives whether the pose goes on, and how many people were seen.
    #[allow(clippy::type_complexity)]
    fn see_one(
        &mut self,
        image: &crate::perception::Image,
        t: f64,
        n: usize,
        model: &mut dyn crate::perception::PoseEstimator,
        faces: &mut Option<Box<dyn crate::perception::FaceEncoder>>,
    ) -> Result<(Result<bool, SessionError>, usize), PerceptionError> {
        let people = model.estimate(image)?;
        let keypoints = match self.sight.tracker.pick(&people) {
            Some(p) => p.keypoints,
            None => {
                [Keypoint {
                    x: 0.0,
                    y: 0.0,
                    score: 0.0,
                }; 17]
            }
        };
        if let Some(f) = faces.as_mut() {
            if self.gathering_faces() && n.is_multiple_of(FACE_EVERY) {
                if let Some(o) = f.observe(image)?.into_iter().next() {
                    self.sight.candidates.push(o);
                }
            }
        }
        Ok((self.observe_frame(Frame { t, keypoints }), people.len()))
    }

    /// Open a source of pixels (images, a video, a camera) with the
    /// session's frame reader, for a console that paces it frame by frame.
    pub fn open_visual(
        &mut self,
        src: &VisualSource,
    ) -> Result<crate::perception::Frames, PerceptionError> {
        match self.senses.frames.as_mut() {
            Some(r) => r.open(src),
            None => Err(PerceptionError::NoDevice(
                "no frame reader: frames from pixels need the pose model (`tutor models fetch`)"
                    .into(),
            )),
        }
    }

    /// One frame of pixels at session time `t`: pose model, trainee, score,
    /// then the body's reports. False once no pose is in progress.
    pub fn see_frame(
        &mut self,
        image: &crate::perception::Image,
        t: f64,
        n: usize,
    ) -> Result<bool, SessionError> {
        let Some(mut model) = self.senses.pose.take() else {
            return Ok(false);
        };
        let mut faces = self.senses.faces.take();
        let r = self.see_one(image, t, n, model.as_mut(), &mut faces);
        self.senses.pose = Some(model);
        self.senses.faces = faces;
        let going = match r {
            Ok((going, _)) => going?,
            Err(e) => {
                self.out(SessionEvent::VisionError {
                    error: e.to_string(),
                })?;
                false
            }
        };
        if !going || self.pose.is_none() {
            self.dataset.flush_frames()?;
        }
        self.body_events()?;
        Ok(going && self.pose.is_some())
    }

    fn gathering_faces(&self) -> bool {
        self.senses.face_db.is_some()
            && self.sight.known.is_none()
            && self.sight.candidates.len() < MAX_CANDIDATES
    }

    /// A photo of whoever is in front of the robot: a known face is greeted
    /// by name (with recall); an unknown one is kept for enrolment.
    pub(crate) fn face_image(
        &mut self,
        line: usize,
        image: &Path,
        path: &Path,
    ) -> Result<(), SessionError> {
        let err = |e: PerceptionError| Self::event_err(path, line, e.to_string());
        let (Some(reader), Some(enc)) = (self.senses.frames.as_mut(), self.senses.faces.as_mut())
        else {
            return Err(Self::event_err(
                path,
                line,
                "a face image needs the face models: fetch the models (`tutor models fetch`)"
                    .into(),
            ));
        };
        let mut frames = reader
            .open(&VisualSource::Images {
                path: image.into(),
                fps: 1.0,
            })
            .map_err(err)?;
        let frame = frames
            .next()
            .ok_or_else(|| err(PerceptionError::bad(image.display(), "no image")))?
            .map_err(err)?;
        let t0 = Instant::now();
        let found = enc.observe(&frame.image).map_err(err)?;
        let ms = t0.elapsed().as_secs_f64() * 1000.0;
        let image_s = image.display().to_string();
        let Some(obs) = found.into_iter().next() else {
            return self.out(SessionEvent::Face {
                line,
                seen: FaceSeen::NotFound { image: image_s, ms },
            });
        };
        let identity = match &self.senses.face_db {
            Some(db) => db.identify(&obs.embedding),
            None => Identity::Unknown { nearest: None },
        };
        match identity {
            Identity::Known(m) => {
                let known = self.manager.face_seen(&m.name)?;
                self.dataset.assign_user(&m.name)?;
                self.sight.known = Some(m.name.clone());
                let recalled = self.manager.recollection().map(|r| r.facts.clone());
                self.out(SessionEvent::Face {
                    line,
                    seen: FaceSeen::Known {
                        image: image_s,
                        name: m.name,
                        distance: m.distance,
                        known,
                        recalled,
                        ms,
                    },
                })
            }
            Identity::Unknown { nearest } => {
                let gate = QualityGate::default().reject(&obs.quality);
                let quality = obs.quality;
                if self.sight.candidates.len() < MAX_CANDIDATES {
                    self.sight.candidates.push(obs);
                }
                self.out(SessionEvent::Face {
                    line,
                    seen: FaceSeen::Stranger {
                        image: image_s,
                        nearest,
                        quality,
                        enrol_gate: gate,
                        ms,
                    },
                })
            }
        }
    }

    /// At the end of a session with a face nobody knew and a user who gave
    /// a name: remember the face from the best frames that pass the gate.
    pub(super) fn enroll_face(&mut self) -> Result<(), SessionError> {
        if self.sight.known.is_some() || self.sight.candidates.is_empty() {
            return Ok(());
        }
        let Some(db) = self.senses.face_db.as_mut() else {
            return Ok(());
        };
        let candidates = std::mem::take(&mut self.sight.candidates);
        let ev = match self.manager.wm.user_name.clone() {
            None => SessionEvent::FaceNotEnrolled {
                name: None,
                reason: "the user gave no name".into(),
                candidates: candidates.len(),
            },
            Some(name) => match db.enroll(&name, &candidates, &QualityGate::default()) {
                Ok(kept) => SessionEvent::FaceEnrolled {
                    name,
                    embeddings: kept,
                    candidates: candidates.len(),
                },
                Err(e) => SessionEvent::FaceNotEnrolled {
                    name: Some(name),
                    reason: e.to_string(),
                    candidates: candidates.len(),
                },
            },
        };
        self.out(ev)
    }
}
