//! The action side: what the tutor does with a body. A session turns its
//! stages into [`Action`]s and hands them to a [`RobotDriver`] (YARP for iCub,
//! a serial line for small robots, or the simulator). Drivers never block the
//! session: `act` queues, and what happened comes back from `poll` as
//! [`RobotReport`]s, so a robot that is gone is shown and retried, never fatal.

use serde::{Deserialize, Serialize};
use std::time::Duration;

pub mod approve;
pub mod icub;
pub mod sim;
pub mod supervisor;

pub use sim::SimRobot;
pub use supervisor::{Backoff, Supervised, Transport};

/// iCub's face expressions (emotionInterface's names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Expression {
    Neutral,
    Happy,
    Sad,
    Surprised,
    Angry,
    Evil,
    Shy,
    Cunning,
}

impl Expression {
    /// The three-letter code `set all <code>` takes.
    pub fn code(self) -> &'static str {
        match self {
            Expression::Neutral => "neu",
            Expression::Happy => "hap",
            Expression::Sad => "sad",
            Expression::Surprised => "sur",
            Expression::Angry => "ang",
            Expression::Evil => "evi",
            Expression::Shy => "shy",
            Expression::Cunning => "cun",
        }
    }
}

/// Where the robot looks: angles in degrees (azimuth, elevation, vergence)
/// relative to straight ahead.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gaze {
    pub azimuth: f64,
    pub elevation: f64,
    pub vergence: f64,
}

impl Gaze {
    /// At the trainee, who stands in front of the robot.
    pub const USER: Gaze = Gaze {
        azimuth: 0.0,
        elevation: 5.0,
        vergence: 3.0,
    };
    /// Down at its own body, while it shows a pose.
    pub const DEMO: Gaze = Gaze {
        azimuth: 0.0,
        elevation: -25.0,
        vergence: 3.0,
    };
}

/// One body part's joint targets (degrees, iCub joint order from joint 0)
/// reached in `time_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartMove {
    pub part: String,
    pub time_s: f64,
    pub positions: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "action", rename_all = "snake_case")]
pub enum Action {
    /// The robot speaks for itself (iSpeak), when the voice goes to the robot.
    Speak {
        text: String,
    },
    Expression {
        expression: Expression,
    },
    Look {
        gaze: Gaze,
    },
    /// Show a pose with the body: the joint targets, then the motion
    /// sequence when the pose names one (`[icub] sequence`, played by the
    /// robot's motion player, see [`Action::Gesture`]).
    ShowPose {
        pose: String,
        moves: Vec<PartMove>,
        /// Absent (and left out of the JSON) for poses shown by joints only,
        /// so their events read as they always did.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        sequence: Option<String>,
    },
    /// Back to the home posture.
    Rest {
        moves: Vec<PartMove>,
    },
    /// Play one of the robot's own motion sequences by name (the paper's
    /// `show_correction` gestures: `aeroplano_armL`, `rest_position`): how
    /// the robot shows a correction. The drivers hand the name to whatever
    /// plays sequences on the robot (YARP: `play <name>` to the motion
    /// player's rpc port; serial: `PLAY <name>`).
    Gesture {
        name: String,
    },
}

impl Action {
    /// State the robot holds (a face, a gaze, a posture) rather than an event:
    /// replayed when a lost link comes back, so the robot shows the present.
    /// A gesture is an event too: one that missed its moment (the link was
    /// down) would show a correction for a mistake already past.
    pub fn is_state(&self) -> bool {
        !matches!(self, Action::Speak { .. } | Action::Gesture { .. })
    }

    /// Which state slot it fills (a later one of the same kind replaces it).
    pub fn slot(&self) -> &'static str {
        match self {
            Action::Speak { .. } => "speech",
            Action::Expression { .. } => "face",
            Action::Look { .. } => "gaze",
            Action::ShowPose { .. } | Action::Rest { .. } => "body",
            Action::Gesture { .. } => "gesture",
        }
    }

    pub fn label(&self) -> String {
        match self {
            Action::Speak { text } => format!("speak {:?}", preview(text, 40)),
            Action::Expression { expression } => format!("expression {}", expression.code()),
            Action::Look { gaze } => format!(
                "look {:.0} {:.0} {:.0}",
                gaze.azimuth, gaze.elevation, gaze.vergence
            ),
            Action::ShowPose {
                pose,
                sequence: None,
                ..
            } => format!("show pose {pose}"),
            Action::ShowPose {
                pose,
                sequence: Some(s),
                ..
            } => format!("show pose {pose} sequence {s}"),
            Action::Rest { .. } => "rest".into(),
            Action::Gesture { name } => format!("gesture {name}"),
        }
    }
}

fn preview(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        format!("{}…", s.chars().take(n).collect::<String>())
    }
}

/// What one wire command got back.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sent {
    /// The port or device it went to.
    pub target: String,
    pub command: String,
    pub reply: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum LinkState {
    Connected,
    /// Lost: the error, which try this is, and when the next one is.
    Retrying {
        error: String,
        attempt: u32,
        retry_in_ms: u64,
    },
    Closed,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "report", rename_all = "snake_case")]
pub enum RobotReport {
    Done {
        action: Action,
        sent: Vec<Sent>,
        ms: f64,
    },
    /// The robot refused (`[nack]`, `ERR ...`): the link is fine.
    Refused {
        action: Action,
        sent: Vec<Sent>,
        reason: String,
    },
    /// Not done: the link is down. State actions are kept and replayed.
    Skipped {
        action: Action,
        reason: String,
    },
    Link {
        link: LinkState,
    },
    /// Replayed after the link came back.
    Restored {
        actions: usize,
    },
}

#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// The peer is gone or unreachable: retried with backoff.
    #[error("{0}")]
    Link(String),
    /// The peer answered no: not retried.
    #[error("{target} refused {command:?}: {reply}")]
    Refused {
        target: String,
        command: String,
        reply: String,
        sent: Vec<Sent>,
    },
    #[error("{0}")]
    Config(String),
}

impl RobotError {
    /// A refusal in the middle of a multi-command action also reports the
    /// commands that went through before it.
    pub fn after(self, mut earlier: Vec<Sent>) -> Self {
        match self {
            RobotError::Refused {
                target,
                command,
                reply,
                sent,
            } => {
                earlier.extend(sent);
                RobotError::Refused {
                    target,
                    command,
                    reply,
                    sent: earlier,
                }
            }
            e => e,
        }
    }
}

/// A robot the session can drive. Implementations queue and return at once.
pub trait RobotDriver: Send {
    /// `yarp`, `serial`, `sim`.
    fn kind(&self) -> &str;
    /// Where it is (`/icub via 127.0.0.1:10000`, `/dev/ttyUSB0`).
    fn describe(&self) -> String;
    fn act(&mut self, action: Action);
    /// What happened since the last call.
    fn poll(&mut self) -> Vec<RobotReport>;
    /// Wait (up to `timeout`) until every queued action has been tried.
    fn flush(&mut self, timeout: Duration) -> Vec<RobotReport>;
    fn link(&self) -> LinkState;
}
