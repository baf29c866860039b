//! The simulator: a robot that does everything at once and remembers it.
//! Every action is recorded with its time, and the body's state (face, gaze,
//! joints per part) is kept so a console can draw it.

use super::{Action, Expression, Gaze, LinkState, RobotDriver, RobotReport, Sent};
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Serialize)]
pub struct SimRecord {
    /// Seconds since the simulator started.
    pub t: f64,
    pub action: Action,
}

#[derive(Debug, Clone, Default, Serialize)]
pub struct SimState {
    pub expression: Option<Expression>,
    pub gaze: Option<Gaze>,
    pub joints: BTreeMap<String, Vec<f64>>,
    pub pose: Option<String>,
    pub spoken: usize,
    /// The motion sequence the body played last (a pose's or a gesture);
    /// cleared by the home posture.
    pub sequence: Option<String>,
    /// Gestures played so far.
    pub gestures: usize,
}

#[derive(Default)]
struct Inner {
    records: Vec<SimRecord>,
    state: SimState,
}

pub struct SimRobot {
    start: Instant,
    inner: Arc<Mutex<Inner>>,
    reports: Vec<RobotReport>,
}

impl Default for SimRobot {
    fn default() -> Self {
        Self::new()
    }
}

/// A view of the simulator that outlives handing the driver to a session.
#[derive(Clone)]
pub struct SimHandle(Arc<Mutex<Inner>>);

impl SimHandle {
    pub fn records(&self) -> Vec<SimRecord> {
        self.0.lock().expect("sim lock").records.clone()
    }
    pub fn state(&self) -> SimState {
        self.0.lock().expect("sim lock").state.clone()
    }
}

impl SimRobot {
    pub fn new() -> Self {
        Self {
            start: Instant::now(),
            inner: Default::default(),
            reports: vec![],
        }
    }

    pub fn handle(&self) -> SimHandle {
        SimHandle(self.inner.clone())
    }
}

impl RobotDriver for SimRobot {
    fn kind(&self) -> &str {
        "sim"
    }

    fn describe(&self) -> String {
        "simulator".into()
    }

    fn act(&mut self, action: Action) {
        let t = self.start.elapsed().as_secs_f64();
        let mut g = self.inner.lock().expect("sim lock");
        let s = &mut g.state;
        match &action {
            Action::Speak { .. } => s.spoken += 1,
            Action::Expression { expression } => s.expression = Some(*expression),
            Action::Look { gaze } => s.gaze = Some(*gaze),
            Action::ShowPose {
                pose,
                moves,
                sequence,
            } => {
                s.pose = Some(pose.clone());
                for m in moves {
                    s.joints.insert(m.part.clone(), m.positions.clone());
                }
                if sequence.is_some() {
                    s.sequence = sequence.clone();
                }
            }
            Action::Rest { moves } => {
                s.pose = None;
                s.sequence = None;
                for m in moves {
                    s.joints.insert(m.part.clone(), m.positions.clone());
                }
            }
            Action::Gesture { name } => {
                s.sequence = Some(name.clone());
                s.gestures += 1;
            }
        }
        g.records.push(SimRecord {
            t,
            action: action.clone(),
        });
        let sent = vec![Sent {
            target: "sim".into(),
            command: action.label(),
            reply: None,
        }];
        self.reports.push(RobotReport::Done {
            action,
            sent,
            ms: 0.0,
        });
    }

    fn poll(&mut self) -> Vec<RobotReport> {
        std::mem::take(&mut self.reports)
    }

    fn flush(&mut self, _timeout: Duration) -> Vec<RobotReport> {
        self.poll()
    }

    fn link(&self) -> LinkState {
        LinkState::Connected
    }
}
