//! Approve mode: each robot action waits for the operator's key before it
//! goes to the robot. A wrapper over any driver, so the simulator, YARP and
//! the serial line all get it, and the console holds only a handle.

use super::{Action, LinkState, RobotDriver, RobotReport};
use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

#[derive(Default)]
struct Gate {
    on: bool,
    pending: VecDeque<Action>,
    /// Rejected (or never approved) actions, reported on the next poll.
    dropped: Vec<RobotReport>,
}

type Locked<T> = Arc<Mutex<T>>;

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic elsewhere must not take the robot's gate with it.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// The driver a session gets: actions pass through, or wait while approve
/// mode is on. Locks are always taken gate first, then the driver.
pub struct Approval {
    inner: Locked<Box<dyn RobotDriver>>,
    gate: Locked<Gate>,
    kind: String,
}

/// The operator's side of an [`Approval`].
#[derive(Clone)]
pub struct ApprovalHandle {
    inner: Locked<Box<dyn RobotDriver>>,
    gate: Locked<Gate>,
}

impl Approval {
    pub fn new(driver: Box<dyn RobotDriver>) -> (Self, ApprovalHandle) {
        let kind = driver.kind().to_string();
        let inner = Arc::new(Mutex::new(driver));
        let gate = Arc::new(Mutex::new(Gate::default()));
        (
            Approval {
                inner: inner.clone(),
                gate: gate.clone(),
                kind,
            },
            ApprovalHandle { inner, gate },
        )
    }
}

impl RobotDriver for Approval {
    fn kind(&self) -> &str {
        &self.kind
    }

    fn describe(&self) -> String {
        lock(&self.inner).describe()
    }

    fn act(&mut self, action: Action) {
        let mut g = lock(&self.gate);
        if g.on {
            g.pending.push_back(action);
        } else {
            lock(&self.inner).act(action);
        }
    }

    fn poll(&mut self) -> Vec<RobotReport> {
        let mut out = std::mem::take(&mut lock(&self.gate).dropped);
        out.extend(lock(&self.inner).poll());
        out
    }

    /// The end of a session: what the operator never approved is not done.
    fn flush(&mut self, timeout: Duration) -> Vec<RobotReport> {
        let mut out = {
            let mut g = lock(&self.gate);
            let left: Vec<Action> = g.pending.drain(..).collect();
            let mut out = std::mem::take(&mut g.dropped);
            out.extend(left.into_iter().map(|action| RobotReport::Skipped {
                action,
                reason: "not approved by the operator".into(),
            }));
            out
        };
        out.extend(lock(&self.inner).flush(timeout));
        out
    }

    fn link(&self) -> LinkState {
        lock(&self.inner).link()
    }
}

impl ApprovalHandle {
    /// Turn approve mode on or off; turning it off sends what waits, in order.
    pub fn set(&self, on: bool) {
        let mut g = lock(&self.gate);
        g.on = on;
        if !on {
            let mut inner = lock(&self.inner);
            for a in g.pending.drain(..) {
                inner.act(a);
            }
        }
    }

    pub fn is_on(&self) -> bool {
        lock(&self.gate).on
    }

    /// Labels of the actions waiting, oldest first.
    pub fn pending(&self) -> Vec<String> {
        lock(&self.gate).pending.iter().map(|a| a.label()).collect()
    }

    /// Send the oldest waiting action to the robot.
    pub fn approve(&self) -> Option<String> {
        let mut g = lock(&self.gate);
        let a = g.pending.pop_front()?;
        let label = a.label();
        lock(&self.inner).act(a);
        Some(label)
    }

    /// Drop the oldest waiting action; it is reported as skipped.
    pub fn reject(&self) -> Option<String> {
        let mut g = lock(&self.gate);
        let action = g.pending.pop_front()?;
        let label = action.label();
        g.dropped.push(RobotReport::Skipped {
            action,
            reason: "rejected by the operator".into(),
        });
        Some(label)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{Expression, SimRobot};

    fn face(e: Expression) -> Action {
        Action::Expression { expression: e }
    }

    #[test]
    fn actions_wait_for_approval_in_order() {
        let sim = SimRobot::new();
        let sim_handle = sim.handle();
        let (mut robot, op) = Approval::new(Box::new(sim));
        robot.act(face(Expression::Happy));
        assert_eq!(sim_handle.records().len(), 1, "passes through when off");
        op.set(true);
        robot.act(face(Expression::Sad));
        robot.act(face(Expression::Shy));
        robot.act(face(Expression::Angry));
        assert_eq!(sim_handle.records().len(), 1, "held while on");
        assert_eq!(
            op.pending(),
            vec!["expression sad", "expression shy", "expression ang"]
        );
        assert_eq!(op.approve().as_deref(), Some("expression sad"));
        assert_eq!(op.reject().as_deref(), Some("expression shy"));
        assert_eq!(sim_handle.records().len(), 2);
        let skipped = robot
            .poll()
            .into_iter()
            .filter(|r| matches!(r, RobotReport::Skipped { .. }))
            .count();
        assert_eq!(skipped, 1, "the rejected one is reported");
        op.set(false);
        assert_eq!(
            sim_handle.records().len(),
            3,
            "turning off releases the rest"
        );
        assert!(op.pending().is_empty());
    }

    #[test]
    fn unapproved_actions_are_skipped_at_the_end() {
        let sim = SimRobot::new();
        let sim_handle = sim.handle();
        let (mut robot, op) = Approval::new(Box::new(sim));
        op.set(true);
        robot.act(face(Expression::Happy));
        let reports = robot.flush(Duration::from_millis(100));
        assert!(reports.iter().any(
            |r| matches!(r, RobotReport::Skipped { reason, .. } if reason.contains("not approved"))
        ));
        assert!(sim_handle.records().is_empty());
    }
}
