//! What an operator does to a running session from the console: force a
//! stage (the stage rules still apply), skip or repeat a pose, mark a moment;
//! and what a console needs to pace a script itself: frames one at a time,
//! the body polled while nothing else happens, the reply as it streams.

use super::{Runner, SessionError, SessionEvent};
use crate::agent::tools::Tool;
use crate::agent::working_memory::Status;
use crate::trainer::Frame;

impl<'a> Runner<'a> {
    /// Hand every piece of a reply to `f` as the LLM writes it.
    pub fn with_stream(mut self, f: impl FnMut(&str) + 'a) -> Self {
        self.on_piece = Some(Box::new(f));
        self
    }

    /// Hand every frame's keypoints to `f` (the console's stick figure);
    /// they stay out of the session log.
    pub fn with_frame_hook(mut self, f: impl FnMut(&Frame) + 'a) -> Self {
        self.on_frame = Some(Box::new(f));
        self
    }

    /// Report what the robot and the voice did since the last call.
    pub fn poll_body(&mut self) -> Result<(), SessionError> {
        self.body_events()
    }

    /// The voice is still saying something (a microphone should not listen).
    pub fn speaking(&self) -> bool {
        self.body.speaker.as_ref().is_some_and(|s| s.speaking())
    }

    /// The session clock in seconds (script time: waits, frames, turns).
    pub fn clock(&self) -> f64 {
        self.clock
    }

    /// Score one frame against the pose in progress, then report the body.
    /// False once no pose is in progress.
    pub fn observe(&mut self, f: Frame) -> Result<bool, SessionError> {
        let going = self.observe_frame(f)?;
        if !going || self.pose.is_none() {
            self.dataset.flush_frames()?;
        }
        self.body_events()?;
        Ok(going && self.pose.is_some())
    }

    /// A turn on `tool` now, without the user's words. False when the stage
    /// rules refused it (a `force_refused` event says why) or the session is
    /// closed.
    pub fn force_stage(&mut self, tool: Tool) -> Result<bool, SessionError> {
        if self.closed() {
            self.out(SessionEvent::ForceRefused {
                tool,
                reason: "the session is closed".into(),
            })?;
            return Ok(false);
        }
        self.out(SessionEvent::Force { tool })?;
        self.out(SessionEvent::Thinking {
            line: 0,
            stage: None,
            t: None,
        })?;
        match self.run_turn(|m, on_say| m.forced_turn(tool, on_say))? {
            Err(refusal) => {
                self.out(SessionEvent::ForceRefused {
                    tool,
                    reason: refusal.to_string(),
                })?;
                self.body_events()?;
                Ok(false)
            }
            Ok(r) => {
                self.after_turn(0, "(operator)", None, None, r)?;
                self.body_events()?;
                Ok(true)
            }
        }
    }

    /// End the pose in progress now; it counts as not held.
    pub fn skip_pose(&mut self) -> Result<bool, SessionError> {
        let Some(active) = self.pose.take() else {
            self.out(SessionEvent::Ignored {
                line: None,
                reason: "skip: no pose in progress".into(),
            })?;
            return Ok(false);
        };
        self.out(SessionEvent::PoseSkipped {
            pose: active.spec.name.clone(),
            clock: self.clock,
        })?;
        self.end_pose(active, false, None)?;
        self.dataset.flush_frames()?;
        self.body_events()?;
        Ok(true)
    }

    /// Show the pose in progress again from the start (its timer restarts),
    /// or the last pose shown when none is in progress.
    pub fn repeat_pose(&mut self) -> Result<bool, SessionError> {
        let status = self.manager.wm.status.clone();
        let name = match (&self.pose, self.poses.last()) {
            (Some(p), _) => Some(p.spec.name.clone()),
            (None, Some(last)) => Some(last.pose.clone()),
            (None, None) => None,
        };
        let allowed = matches!(
            &status,
            Status::TrainingStarted | Status::PoseInProgress | Status::TrainingFinished
        );
        let (Some(name), true) = (name, allowed) else {
            self.out(SessionEvent::Ignored {
                line: None,
                reason: format!("repeat: no pose to repeat while {status:?}"),
            })?;
            return Ok(false);
        };
        let spec = match self.manager.poses().get(&name) {
            Ok(s) => s.clone(),
            Err(e) => {
                self.out(SessionEvent::Ignored {
                    line: None,
                    reason: format!("repeat: {e}"),
                })?;
                return Ok(false);
            }
        };
        self.pose = None;
        self.manager.pose_again(&name);
        self.out(SessionEvent::PoseRepeat {
            pose: name,
            clock: self.clock,
        })?;
        self.start_pose(spec)?;
        self.body_events()?;
        Ok(true)
    }

    /// What the operator did (pause, resume, approve mode), in the log.
    pub fn log_operator(&mut self, action: &str) -> Result<(), SessionError> {
        self.out(SessionEvent::Operator {
            action: action.to_string(),
            clock: (self.clock * 100.0).round() / 100.0,
        })
    }

    /// A moment the operator marked, with a note, in the session's log.
    pub fn mark(&mut self, note: &str) -> Result<(), SessionError> {
        let wall = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs_f64())
            .unwrap_or(0.0);
        self.out(SessionEvent::Mark {
            clock: (self.clock * 100.0).round() / 100.0,
            unix_s: (wall * 1000.0).round() / 1000.0,
            note: note.to_string(),
            stage: self.last_stage,
            pose: self.pose.as_ref().map(|p| p.spec.name.clone()),
        })
    }
}
