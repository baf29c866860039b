//! Poses in a session: showing one, scoring the frames against it, and
//! ending it (held, or out of time).

use super::{ActivePose, Runner, SessionError, SessionEvent};
use crate::session::script::{load_frames_file, FrameSource};
use crate::trainer::{synth, Coach, CoachEvent, Frame, PoseSpec};
use std::path::Path;

/// One pose of the session, as the report lists it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PoseResult {
    pub pose: String,
    pub success: bool,
    pub time_to_success_s: Option<f64>,
}

impl<'a> Runner<'a> {
    pub(super) fn start_pose(&mut self, spec: PoseSpec) -> Result<(), SessionError> {
        let lang = self.manager.wm.language;
        let instruction = spec.instruction.get(lang).to_string();
        self.show_pose_acts(&spec);
        self.utter(&instruction)?;
        self.out(SessionEvent::PoseStart {
            pose: spec.name.clone(),
            level: spec.level,
            utterance: instruction,
        })?;
        let coach = Coach::new(spec.clone(), self.cfg.trainer.clone(), lang);
        self.pose = Some(ActivePose { coach, spec });
        Ok(())
    }

    pub(super) fn frames(
        &mut self,
        src: &FrameSource,
        line: usize,
        path: &Path,
    ) -> Result<(), SessionError> {
        let Some(frames) = self.frames_for(src, line, path)? else {
            return Ok(());
        };
        for f in frames {
            if !self.observe_frame(f)? {
                break;
            }
        }
        self.dataset.flush_frames()?;
        Ok(())
    }

    /// The frames of a keypoint source, timed from now on the session clock;
    /// `None` (and an `ignored` event) when no pose is in progress. A console
    /// that paces a script feeds them to [`Runner::observe`] one by one.
    pub fn frames_for(
        &mut self,
        src: &FrameSource,
        line: usize,
        path: &Path,
    ) -> Result<Option<Vec<Frame>>, SessionError> {
        let Some(active) = self.pose.as_ref() else {
            self.out(SessionEvent::Ignored {
                line: Some(line),
                reason: "frames arrived with no pose in progress".into(),
            })?;
            return Ok(None);
        };
        let event_err = |message: String| SessionError::Event {
            path: path.into(),
            line,
            message,
        };
        let mut frames: Vec<Frame> = match src {
            FrameSource::Inline(f) => f.clone(),
            FrameSource::Visual(_) => {
                return Err(event_err(
                    "frames from pixels go through the pose model, not frames_for".into(),
                ))
            }
            FrameSource::File(p) => load_frames_file(p)?,
            FrameSource::Synth(spec) => {
                let pose = match &spec.pose {
                    Some(n) => self
                        .manager
                        .poses()
                        .get(n)
                        .map_err(|e| event_err(e.to_string()))?
                        .clone(),
                    None => active.spec.clone(),
                };
                synth::frames(&pose, spec, 0.0).map_err(|e| event_err(e.to_string()))?
            }
        };
        // Frames keep their spacing but start now on the session clock.
        let base = frames.first().map(|f| f.t).unwrap_or(0.0);
        for f in &mut frames {
            f.t = self.clock + (f.t - base);
        }
        Ok(Some(frames))
    }

    /// Score one frame of keypoints against the pose in progress. False when
    /// no pose is in progress (it ended on an earlier frame).
    pub(crate) fn observe_frame(&mut self, f: Frame) -> Result<bool, SessionError> {
        self.clock = f.t;
        let Some(active) = self.pose.as_mut() else {
            return Ok(false);
        };
        let score = active.coach.observe(&f);
        if let Some(hook) = self.on_frame.as_mut() {
            hook(&f);
        }
        let name = active.spec.name.clone();
        self.dataset.frame(&name, &score)?;
        let errors = crate::trainer::Joint::ALL
            .into_iter()
            .zip(score.errors)
            .map(|(j, e)| (j, e.map(|v| (v * 10.0).round() / 10.0)))
            .collect();
        self.out(SessionEvent::Frame {
            t: (f.t * 100.0).round() / 100.0,
            pose: name.clone(),
            errors,
            worst_joint: score.worst,
            within: score.within,
            held_s: (score.held_s * 100.0).round() / 100.0,
            elapsed_s: (score.elapsed_s * 100.0).round() / 100.0,
        })?;
        for ev in score.events {
            match ev {
                CoachEvent::Correction {
                    joint,
                    error_deg,
                    text,
                } => {
                    self.utter(&text)?;
                    // The pose in progress is the one corrected (a
                    // correction never ends the attempt).
                    let gestures = self
                        .pose
                        .as_ref()
                        .map(|a| a.spec.gestures(joint).to_vec())
                        .unwrap_or_default();
                    self.correction_acts(&gestures);
                    self.out(SessionEvent::Correction {
                        pose: name.clone(),
                        joint,
                        error_deg: (error_deg * 10.0).round() / 10.0,
                        utterance: text,
                    })?;
                }
                CoachEvent::CantSee { text } => {
                    self.utter(&text)?;
                    self.act(crate::robot::Action::Expression {
                        expression: crate::robot::Expression::Surprised,
                    });
                    self.out(SessionEvent::CantSee {
                        pose: name.clone(),
                        utterance: text,
                    })?;
                }
                CoachEvent::Done {
                    time_to_success_s, ..
                } => {
                    let active = self.pose.take().expect("active");
                    self.end_pose(active, true, Some(time_to_success_s))?;
                }
                CoachEvent::Failed { .. } => {
                    let active = self.pose.take().expect("active");
                    self.end_pose(active, false, None)?;
                }
            }
        }
        Ok(true)
    }

    pub(super) fn end_pose(
        &mut self,
        active: ActivePose,
        success: bool,
        tts: Option<f64>,
    ) -> Result<(), SessionError> {
        let outcome = active.coach.outcome(success, tts);
        let p = &self
            .manager
            .prompts()
            .lang(self.manager.wm.language)
            .phrases;
        let display = active
            .spec
            .display
            .get(self.manager.wm.language)
            .to_string();
        let template = if success {
            &p.pose_done
        } else {
            &p.pose_failed
        };
        let text = crate::agent::prompts::fill(template, &[("pose", &display)]);
        self.utter(&text)?;
        self.pose_end_acts(success);
        let ev = SessionEvent::PoseEnd {
            pose: outcome.pose.clone(),
            success,
            time_to_success_s: outcome.time_to_success_s,
            held_s: outcome.held_s,
            utterance: text,
        };
        self.poses.push(PoseResult {
            pose: outcome.pose.clone(),
            success,
            time_to_success_s: outcome.time_to_success_s,
        });
        self.manager.pose_finished(&outcome);
        self.dataset.pose_outcome(outcome)?;
        self.out(ev)
    }
}
