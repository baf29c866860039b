//! The session's senses: WAV files heard as user turns, frames seen through
//! the pose model, faces identified and, at the end, enrolled.

use super::event::{FaceSeen, ThinkingStage};
use super::{Runner, SessionError, SessionEvent};
use crate::agent::tools::Tool;
use crate::perception::faces::{Identity, QualityGate};
use crate::perception::track::Tracker;
use crate::perception::watch::{next_look, FaceWatch, Settled, Who};
use crate::perception::{FaceObservation, HearingEvent, PerceptionError, Senses, VisualSource};
use crate::trainer::{Frame, Keypoint};
use std::path::Path;
use std::time::Instant;

/// Faces kept for enrolment, a person.
const MAX_CANDIDATES: usize = 24;

#[derive(Default)]
pub(super) struct Sight {
    tracker: Tracker,
    /// Faces kept for enrolment, with who each one was.
    candidates: Vec<(Who, FaceObservation)>,
    /// Recognised by face: there is nobody to enrol.
    known: Option<String>,
    watch: FaceWatch,
    /// The session's user by face: the first person settled (or shown in a
    /// photo). Someone else settling later is a change, not the user.
    person: Option<Who>,
    /// Stream time of the next look for faces.
    next_look: f64,
    /// The looks of the stream under way: ms each.
    looks_ms: Vec<f64>,
    /// Where the frames come from, for the events.
    source: String,
    /// The face models failed on this stream: no more looks.
    faces_off: bool,
    /// The stream is a camera's: frames do not wait for the models.
    live: bool,
}

/// Median and p95 of the looks' latency, to 0.1 ms; none without looks.
fn median_p95(ms: &[f64]) -> (Option<f64>, Option<f64>) {
    if ms.is_empty() {
        return (None, None);
    }
    let p = super::Percentiles::of(ms);
    let r = |v: f64| (v * 10.0).round() / 10.0;
    (Some(r(p.median)), Some(r(p.p95)))
}

fn source_label(src: &VisualSource) -> String {
    match src {
        VisualSource::Images { path, .. } | VisualSource::Video { path, .. } => {
            path.display().to_string()
        }
        VisualSource::Camera { device, .. } => device.clone(),
    }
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
        self.stream_opened(src);
        let base = self.clock;
        let started = Instant::now();
        let (mut n, mut missing, mut most) = (0usize, 0usize, 0usize);
        let mut model_s = 0.0;
        for fr in frames {
            let fr = fr.map_err(err)?;
            let t0 = Instant::now();
            let step = self.see_one(&fr.image, base + fr.t, model, faces);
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
        let (face_ms_median, face_ms_p95) = median_p95(&self.sight.looks_ms);
        Ok(SessionEvent::Vision {
            line,
            face_looks: self.sight.looks_ms.len(),
            face_ms_median,
            face_ms_p95,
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

    /// One image through the pose model (and, when one is due, a look for
    /// faces), its trainee's keypoints scored. Gives whether the pose goes
    /// on, and how many people were seen.
    #[allow(clippy::type_complexity)]
    fn see_one(
        &mut self,
        image: &crate::perception::Image,
        t: f64,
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
            if self.look_due(t) {
                if let Err(e) = self.look(image, t, f.as_mut()) {
                    return Ok((Err(e), people.len()));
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
        let frames = match self.senses.frames.as_mut() {
            Some(r) => r.open(src),
            None => Err(PerceptionError::NoDevice(
                "no frame reader: frames from pixels need the pose model (`tutor models fetch`)"
                    .into(),
            )),
        }?;
        self.stream_opened(src);
        Ok(frames)
    }

    fn stream_opened(&mut self, src: &VisualSource) {
        self.sight.source = source_label(src);
        self.sight.looks_ms.clear();
        self.sight.faces_off = false;
        self.sight.live = matches!(src, VisualSource::Camera { .. });
        self.sight.next_look = f64::NEG_INFINITY;
    }

    /// One frame from a camera that stays open all session: through the
    /// pose model while a pose is in progress, and looked at for faces
    /// (rate-limited) all the time, so the person in front of the robot is
    /// known before they speak.
    pub fn camera_frame(
        &mut self,
        image: &crate::perception::Image,
        t: f64,
    ) -> Result<(), SessionError> {
        if self.pose.is_some() && self.senses.pose.is_some() {
            self.see_frame(image, t)?;
            return Ok(());
        }
        if self.look_due(t) {
            let mut faces = self.senses.faces.take();
            let r = match faces.as_mut() {
                Some(f) => self.look(image, t, f.as_mut()),
                None => Ok(()),
            };
            self.senses.faces = faces;
            r?;
        }
        self.body_events()
    }

    /// Whether a look for faces is due at stream time `t`.
    fn look_due(&self, t: f64) -> bool {
        self.senses.face_db.is_some()
            && !self.sight.faces_off
            && t >= self.sight.next_look
            && self.manager.wm.status != crate::agent::working_memory::Status::Closed
    }

    /// Look for the largest face in `image` (stream time `t`), tell who it
    /// is, and act on whoever settles.
    fn look(
        &mut self,
        image: &crate::perception::Image,
        t: f64,
        enc: &mut dyn crate::perception::FaceEncoder,
    ) -> Result<(), SessionError> {
        let Some(db) = self.senses.face_db.as_ref() else {
            return Ok(());
        };
        let t0 = Instant::now();
        let found = match enc.observe(image) {
            Ok(f) => f,
            Err(e) => {
                self.sight.faces_off = true;
                return self.out(SessionEvent::VisionError {
                    error: format!(
                        "face models: {e}; no more looks for faces in {}",
                        self.sight.source
                    ),
                });
            }
        };
        let ms = t0.elapsed().as_secs_f64() * 1000.0;
        self.sight.next_look = next_look(t, self.pose.is_some(), self.sight.live, ms);
        self.sight.looks_ms.push(ms);
        let obs = found.into_iter().next();
        self.sight.watch.threshold = db.threshold;
        let label = obs.as_ref().map(|o| {
            let id = db.identify(&o.embedding);
            self.sight.watch.label(&id, &o.embedding)
        });
        if let (Some(o), Some((who @ Who::Stranger(_), _))) = (obs, &label) {
            self.keep_candidate(who.clone(), o);
        }
        match self.sight.watch.look(label) {
            Some(settled) => self.settled(settled, t, ms),
            None => Ok(()),
        }
    }

    /// A stranger's face, kept for enrolment: at most [`MAX_CANDIDATES`] a
    /// person, the worst-ranked one making room.
    fn keep_candidate(&mut self, who: Who, o: FaceObservation) {
        let c = &mut self.sight.candidates;
        let theirs: Vec<usize> = (0..c.len()).filter(|&i| c[i].0 == who).collect();
        if theirs.len() < MAX_CANDIDATES {
            c.push((who, o));
            return;
        }
        let worst = theirs.into_iter().min_by(|&a, &b| {
            QualityGate::rank(&c[a].1.quality).total_cmp(&QualityGate::rank(&c[b].1.quality))
        });
        if let Some(w) = worst {
            if QualityGate::rank(&o.quality) > QualityGate::rank(&c[w].1.quality) {
                c[w] = (who, o);
            }
        }
    }

    /// Someone settled in front of the robot (or nobody did): say so; the
    /// first person is the session's user (a known face greeted by name,
    /// with their recollection), anyone after them a change.
    fn settled(&mut self, s: Settled, t: f64, ms: f64) -> Result<(), SessionError> {
        self.out(SessionEvent::Seen {
            t,
            who: s.who.clone(),
            votes: s.votes,
            of: s.of,
            distance: s.distance,
            ms: (ms * 10.0).round() / 10.0,
        })?;
        let Some(who) = s.who else {
            return Ok(());
        };
        if let Some(p) = &self.sight.person {
            if *p != who {
                let from = p.to_string();
                return self.out(SessionEvent::FaceChanged { t, from, to: who });
            }
            return Ok(());
        }
        // Nobody settled yet, but the user may have given a name: a known
        // face under another name is someone else.
        if let (Who::Known(n), Some(u)) = (&who, self.manager.wm.user_name.clone()) {
            if !n.trim().eq_ignore_ascii_case(u.trim()) {
                return self.out(SessionEvent::FaceChanged {
                    t,
                    from: u,
                    to: who,
                });
            }
        }
        self.sight.person = Some(who.clone());
        let Who::Known(name) = who else {
            return Ok(());
        };
        let known = self.manager.face_seen(&name)?;
        self.dataset.assign_user(&name)?;
        self.sight.known = Some(name.clone());
        let recalled = self.manager.recollection().map(|r| r.facts.clone());
        self.out(SessionEvent::Face {
            line: 0,
            seen: FaceSeen::Known {
                image: format!("{} at {t:.1} s", self.sight.source),
                name: name.clone(),
                distance: s.distance.unwrap_or(0.0),
                known,
                recalled,
                ms: (ms * 10.0).round() / 10.0,
            },
        })?;
        if known {
            self.recalled_event(&name)?;
        }
        Ok(())
    }

    /// A script's `face` stream: every frame looked at for faces when one
    /// is due, whether or not a pose is in progress (the pose is scored
    /// only by `frames`).
    pub(crate) fn face_stream(
        &mut self,
        src: &VisualSource,
        line: usize,
        path: &Path,
    ) -> Result<(), SessionError> {
        let err = |e: PerceptionError| Self::event_err(path, line, e.to_string());
        let (Some(mut reader), Some(mut enc)) =
            (self.senses.frames.take(), self.senses.faces.take())
        else {
            return Err(Self::event_err(
                path,
                line,
                "a face stream needs the face models: fetch the models (`tutor models fetch`)"
                    .into(),
            ));
        };
        let r = self.face_stream_with(src, reader.as_mut(), enc.as_mut(), err);
        self.senses.frames = Some(reader);
        self.senses.faces = Some(enc);
        let (frames, wall) = r?;
        let (face_ms_median, face_ms_p95) = median_p95(&self.sight.looks_ms);
        self.out(SessionEvent::FaceStream {
            line,
            source: self.sight.source.clone(),
            frames,
            looks: self.sight.looks_ms.len(),
            fps: if wall > 0.0 {
                (frames as f64 / wall * 10.0).round() / 10.0
            } else {
                0.0
            },
            face_ms_median,
            face_ms_p95,
            seen: self.sight.watch.settled().map(|w| w.to_string()),
        })
    }

    fn face_stream_with(
        &mut self,
        src: &VisualSource,
        reader: &mut dyn crate::perception::FrameReader,
        enc: &mut dyn crate::perception::FaceEncoder,
        err: impl Fn(PerceptionError) -> SessionError,
    ) -> Result<(usize, f64), SessionError> {
        let frames = reader.open(src).map_err(&err)?;
        self.stream_opened(src);
        let base = self.clock;
        let started = Instant::now();
        let mut n = 0;
        for fr in frames {
            let fr = fr.map_err(&err)?;
            n += 1;
            if self.look_due(base + fr.t) {
                self.look(&fr.image, base + fr.t, enc)?;
            }
            if self.manager.wm.status == crate::agent::working_memory::Status::Closed {
                break;
            }
        }
        Ok((n, started.elapsed().as_secs_f64()))
    }

    /// One frame of pixels at session time `t`: pose model, trainee, score,
    /// then the body's reports. False once no pose is in progress.
    pub fn see_frame(
        &mut self,
        image: &crate::perception::Image,
        t: f64,
    ) -> Result<bool, SessionError> {
        let Some(mut model) = self.senses.pose.take() else {
            return Ok(false);
        };
        let mut faces = self.senses.faces.take();
        let r = self.see_one(image, t, model.as_mut(), &mut faces);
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
        // A photo is shown on purpose: it settles who is there at once.
        let (who, d) = self.sight.watch.label(&identity, &obs.embedding);
        self.sight.watch.settle_now(who.clone(), d);
        if let Some(p) = self.sight.person.clone().filter(|p| *p != who) {
            return self.out(SessionEvent::FaceChanged {
                t: self.clock,
                from: p.to_string(),
                to: who,
            });
        }
        self.sight.person = Some(who.clone());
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
                self.keep_candidate(who, obs);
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
        // Only the user's own faces: the first stranger settled (or shown).
        let all = std::mem::take(&mut self.sight.candidates);
        let seen = all.len();
        let candidates: Vec<FaceObservation> = all
            .into_iter()
            .filter(|(w, _)| Some(w) == self.sight.person.as_ref())
            .map(|(_, o)| o)
            .collect();
        if candidates.is_empty() {
            return self.out(SessionEvent::FaceNotEnrolled {
                name: self.manager.wm.user_name.clone(),
                reason: format!(
                    "no face stayed in front of the robot long enough to be the user's ({seen} seen)"
                ),
                candidates: 0,
            });
        }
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
