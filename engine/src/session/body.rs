//! The session's body: robot actions and the voice. Stages become actions
//! (a face, a gaze, a pose shown with the arms and legs), everything the tutor
//! says is spoken, and what the robot and the voice report goes out as
//! `robot`, `robot_link` and `speech` events. None of it can stop a session.

use super::event::{RobotInfo, SessionEvent};
use super::{Runner, SessionError};
use crate::agent::tools::Tool;
use crate::robot::{icub, Action, Expression, Gaze, LinkState, RobotDriver, RobotReport};
use crate::session::timing::Percentiles;
use crate::voice::{Speaker, SpeechEvent};
use std::time::Duration;

#[derive(Default)]
pub(crate) struct Body {
    pub robot: Option<Box<dyn RobotDriver>>,
    pub speaker: Option<Speaker>,
    /// The robot speaks for itself (iSpeak, `SAY`): replies go to it as text.
    pub robot_speaks: bool,
    pub tally: BodyTally,
}

/// The report's account of the body (its `body` field).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BodyReport {
    /// The robot's kind, when there was one.
    pub robot: Option<String>,
    pub actions_done: usize,
    pub refused: usize,
    pub skipped: usize,
    pub link_changes: usize,
    /// The link at the end.
    pub link: Option<LinkState>,
    pub utterances: usize,
    pub audio_s: f64,
    pub first_audio_ms: Percentiles,
    pub speech_errors: usize,
    /// Times the user's voice cut the tutor's (one cut ends every
    /// utterance begun by then).
    #[serde(skip_serializing_if = "is_none_cut")]
    pub voice_cut: usize,
}

fn is_none_cut(n: &usize) -> bool {
    *n == 0
}

#[derive(Default)]
pub(crate) struct BodyTally {
    pub done: usize,
    pub refused: usize,
    pub skipped: usize,
    pub link_changes: usize,
    pub utterances: usize,
    pub first_audio_ms: Vec<f64>,
    pub audio_s: f64,
    pub speech_errors: usize,
    pub voice_cut: usize,
}

impl<'a> Runner<'a> {
    /// Drive a robot: every stage acts on it from now on.
    pub fn with_robot(mut self, robot: Box<dyn RobotDriver>) -> Self {
        self.body.robot = Some(robot);
        self
    }

    /// The handle that stops the voice (a user talking over it), when the
    /// session speaks through a speaker.
    pub fn voice_stop(&self) -> Option<crate::voice::VoiceStop> {
        self.body.speaker.as_ref().map(|s| s.stopper())
    }

    /// Tell `tap` what the voice plays (the ear, to take it out of what
    /// the microphone hears); false when nothing speaks through a speaker.
    pub fn tap_voice(&self, tap: std::sync::Arc<dyn crate::voice::PlaybackTap>) -> bool {
        match self.body.speaker.as_ref() {
            Some(s) => {
                s.tap(tap);
                true
            }
            None => false,
        }
    }

    /// Wait until the voice has said everything queued: an ear that would
    /// hear it must not listen before.
    pub fn wait_voice(&mut self) -> Result<(), SessionError> {
        let events = match self.body.speaker.as_mut() {
            Some(s) => s.wait(Duration::from_secs(120)),
            None => vec![],
        };
        for e in events {
            self.speech_event(e)?;
        }
        Ok(())
    }

    /// Speak through `speaker` (Piper or espeak-ng, to the card or a file).
    pub fn with_speaker(mut self, speaker: Speaker) -> Self {
        self.body.speaker = Some(speaker);
        self
    }

    /// Let the robot speak for itself: the text goes to it as an action.
    pub fn robot_speaks(mut self) -> Self {
        self.body.robot_speaks = true;
        self
    }

    pub fn robot_link(&self) -> Option<LinkState> {
        self.body.robot.as_ref().map(|r| r.link())
    }

    pub(crate) fn act(&mut self, a: Action) {
        if let Some(r) = self.body.robot.as_mut() {
            r.act(a);
        }
    }

    /// Speak a whole text the tutor says outside a turn (pose instructions,
    /// corrections, results).
    pub(crate) fn speak(&mut self, text: &str) {
        if self.body.robot_speaks {
            self.act(Action::Speak { text: text.into() });
        } else if let Some(s) = self.body.speaker.as_mut() {
            s.say(text);
        }
    }

    pub(crate) fn announce_body(&mut self) -> Result<(), SessionError> {
        let robot = self.body.robot.as_ref().map(|r| RobotInfo {
            kind: r.kind().to_string(),
            at: r.describe(),
            link: r.link(),
        });
        let voice = self.body.speaker.as_ref().map(|s| s.describe());
        if robot.is_some() || voice.is_some() || self.body.robot_speaks {
            self.out(SessionEvent::Body {
                robot,
                voice,
                robot_speaks: self.body.robot_speaks,
            })?;
        }
        self.act(Action::Rest {
            moves: icub::home(2.0),
        });
        self.act(Action::Look { gaze: Gaze::USER });
        self.act(Action::Expression {
            expression: Expression::Neutral,
        });
        self.body_events()
    }

    /// What a turn's stage does to the face and the gaze.
    pub(crate) fn stage_acts(&mut self, stage: Tool) {
        let face = match stage {
            Tool::Identify | Tool::Goodbye => Some(Expression::Happy),
            Tool::Feedback => Some(Expression::Neutral),
            _ => None,
        };
        if let Some(expression) = face {
            self.act(Action::Expression { expression });
        }
        if stage != Tool::ShowPose {
            self.act(Action::Look { gaze: Gaze::USER });
        }
        if stage == Tool::Goodbye {
            self.act(Action::Rest {
                moves: icub::home(2.0),
            });
        }
    }

    pub(crate) fn show_pose_acts(&mut self, spec: &crate::trainer::PoseSpec) {
        self.act(Action::Look { gaze: Gaze::DEMO });
        if let Some(icub) = &spec.icub {
            self.act(Action::ShowPose {
                pose: spec.name.clone(),
                moves: icub.moves(),
                sequence: icub.sequence.clone(),
            });
        }
        self.act(Action::Look { gaze: Gaze::USER });
    }

    /// A correction: the robot looks at the user, then plays the gestures
    /// the pose file gives the corrected joint (`[gestures]`), in order.
    /// Poses without gestures only look, as they always did.
    pub(crate) fn correction_acts(&mut self, gestures: &[String]) {
        self.act(Action::Look { gaze: Gaze::USER });
        for name in gestures {
            self.act(Action::Gesture { name: name.clone() });
        }
    }

    pub(crate) fn pose_end_acts(&mut self, success: bool) {
        self.act(Action::Expression {
            expression: if success {
                Expression::Happy
            } else {
                Expression::Shy
            },
        });
        self.act(Action::Rest {
            moves: icub::home(2.0),
        });
    }

    fn robot_event(&mut self, r: RobotReport) -> Result<(), SessionError> {
        let t = &mut self.body.tally;
        match &r {
            RobotReport::Done { .. } | RobotReport::Restored { .. } => t.done += 1,
            RobotReport::Refused { .. } => t.refused += 1,
            RobotReport::Skipped { .. } => t.skipped += 1,
            RobotReport::Link { .. } => t.link_changes += 1,
        }
        let clock = (self.clock * 100.0).round() / 100.0;
        self.out(SessionEvent::robot(r, clock))
    }

    fn speech_event(&mut self, e: SpeechEvent) -> Result<(), SessionError> {
        let t = &mut self.body.tally;
        match &e {
            SpeechEvent::Started { first_audio_ms, .. } => t.first_audio_ms.push(*first_audio_ms),
            SpeechEvent::Finished { audio_s, .. } => {
                t.utterances += 1;
                t.audio_s += audio_s;
            }
            SpeechEvent::Error { .. } => t.speech_errors += 1,
            SpeechEvent::Cut { .. } => t.voice_cut += 1,
        }
        self.out(SessionEvent::Speech { speech: e })
    }

    /// Report what the robot and the voice did since the last call.
    pub(crate) fn body_events(&mut self) -> Result<(), SessionError> {
        self.gather(false)
    }

    /// Emit the robot's and the voice's reports; with `settle`, first let the
    /// robot finish its queue and the voice its words.
    fn gather(&mut self, settle: bool) -> Result<(), SessionError> {
        let reports = match self.body.robot.as_mut() {
            Some(r) if settle => r.flush(Duration::from_secs(5)),
            Some(r) => r.poll(),
            None => vec![],
        };
        for r in reports {
            self.robot_event(r)?;
        }
        let speech = match self.body.speaker.as_mut() {
            Some(s) if settle => s.wait(Duration::from_secs(120)),
            Some(s) => s.poll(),
            None => vec![],
        };
        for e in speech {
            self.speech_event(e)?;
        }
        Ok(())
    }

    /// At the end: let the robot finish its queue and the voice its words.
    pub(crate) fn settle_body(&mut self) -> Result<Option<BodyReport>, SessionError> {
        if self.body.robot.is_none() && self.body.speaker.is_none() {
            return Ok(None);
        }
        self.gather(true)?;
        let t = &self.body.tally;
        Ok(Some(BodyReport {
            robot: self.body.robot.as_ref().map(|r| r.kind().to_string()),
            actions_done: t.done,
            refused: t.refused,
            skipped: t.skipped,
            link_changes: t.link_changes,
            link: self.robot_link(),
            utterances: t.utterances,
            audio_s: (t.audio_s * 100.0).round() / 100.0,
            first_audio_ms: Percentiles::of(&t.first_audio_ms),
            speech_errors: t.speech_errors,
            voice_cut: t.voice_cut,
        }))
    }
}
